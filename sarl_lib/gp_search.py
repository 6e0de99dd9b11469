"""ML-II hyperparameter search of the GP (thesis 4-3-3) inside explicit log-space bounds.

* :func:`initial_log_params` -- the original's data-driven start (facts §6.3); :class:`Bounds` -- the
  documented data-scaled box.
* :func:`fit` -- maximise :func:`sarl_lib.gp.lml` in the box with one of the searches of
  :data:`OPTIMISERS` (method name -> function): a Newton trust-region method on the exact Hessian of the
  LML (:func:`sarl_lib.gp.lml_hessian`) whose steps are box-constrained QPs, solved by cvxpy
  (:mod:`sarl_lib.boxqp`) only where the box or the region decides them, or scipy's L-BFGS-B on the same
  objective, bounds and starts. Both stop on the projected gradient (:data:`GTOL`); see :data:`STOPS`.

Hyperparameters are ``log_params (D + 2,)`` = [log l_1..l_D, log sigma_f, log sigma_n] (:mod:`sarl_lib.gp`).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Callable, Literal, NamedTuple

import numpy as np
import scipy.linalg
import scipy.optimize

from sarl_lib import boxqp
from sarl_lib.gp import _as_data, hyperparameter_names, lml, lml_hessian

__all__ = [
    "METHODS", "OPTIMISERS", "Bounds", "FitResult", "HyperparameterBoundWarning", "fit", "initial_log_params",
]


# ----------------------------------------------------------------------------------------------------------
# Initial values (facts §6.3) and log-space bounds
# ----------------------------------------------------------------------------------------------------------
#: Bound rule (factors applied to the data scales, see :meth:`Bounds.from_data`).
LENGTH_SCALE_RANGE = (1e-2, 1e2)
SIGNAL_STD_RANGE = (1e-3, 1e2)
NOISE_STD_RANGE = (1e-4, 2.0)


def _std(a: np.ndarray) -> np.ndarray:
    """Sample std along axis 0 with N-1 normalisation (MATLAB ``std``); exactly 0 for fewer than 2 rows
    and for columns whose spread is at rounding level (below 1e-12 of their largest magnitude)."""
    a = np.asarray(a, float)
    if len(a) < 2:
        return np.zeros(a.shape[1:])
    s = np.std(a, axis=0, ddof=1)
    return np.where(s > 1e-12 * np.max(np.abs(a), axis=0), s, 0.0)


def _feature_scales(X: np.ndarray) -> np.ndarray:
    """Per-feature std ``(D,)``; a constant feature gets the mean of the other stds (or 1 if all vanish)."""
    s = _std(X)
    fallback = float(s[s > 0].mean()) if np.any(s > 0) else 1.0
    return np.where(s > 0, s, fallback)


def _rating_scale(X: np.ndarray, y: np.ndarray) -> float:
    """std(y) (N-1), or the mean feature scale when the ratings are constant (facts §6.3's fallback)."""
    sy = float(_std(y[:, None])[0])
    return sy if sy > 0 else float(_feature_scales(X).mean())


def initial_log_params(X: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The original's data-driven start ``(D + 2,)`` (facts §6.3, ``init_hypers``).

    l_d = std of feature d over the rated points (N-1), sigma_f = std(y), or the mean of the l_d when
    std(y) = 0 (segments without an objective, whose ratings are all 0), sigma_n = sigma_f / 10.
    A constant feature (std 0, where the original's log would be -inf) gets the mean of the other stds.
    """
    X, y = np.asarray(X, float), np.asarray(y, float)
    sf = _rating_scale(X, y)
    return np.log(np.r_[_feature_scales(X), sf, sf / 10.0])


@dataclass(frozen=True)
class Bounds:
    """Box ``lower <= log_params <= upper`` (both ``(D + 2,)``) for the ML-II search.

    :meth:`from_data` scales the box to the data: with s_d the std of feature d and s_y the std of the
    ratings (both N-1; the fallbacks of :func:`initial_log_params` when they vanish),

    * l_d      in s_d * [1e-2, 1e2]   (shorter: white noise between neighbours; longer: the feature is
      irrelevant, the kernel varies by < 0.1 % across the data),
    * sigma_f  in s_y * [1e-3, 1e2]   (room for a zero-mean prior far from the ratings' mean),
    * sigma_n  in s_y * [1e-4, 2]     (the floor keeps K + sigma_n^2 I factorisable -- for the likelihood
      and the posterior alike, which factorise the same matrix: its condition number stays below about
      n * (1e2 / 1e-4)^2; the noise cannot exceed the spread of the ratings).

    The degenerate all-zero ratings (std(y) = 0) get s_y = mean feature std, as the original's start. The
    original had no box, only a lower clamp at -10 applied after optimising (facts §6.3).
    """

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        lo, hi = (np.array(getattr(self, k), dtype=float) for k in ("lower", "upper"))
        if lo.ndim != 1 or lo.shape != hi.shape or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ValueError(f"Bounds need finite 1-D lower and upper of one shape; got {lo} and {hi}")
        if not np.all(lo < hi):
            raise ValueError(f"Bounds need lower < upper everywhere; got lower={lo}, upper={hi}")
        for name, arr in (("lower", lo), ("upper", hi)):
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    @staticmethod
    def from_data(X: np.ndarray, y: np.ndarray) -> "Bounds":
        """The documented data-scaled box (see the class docstring) for ``X (n, D)``, ``y (n,)``."""
        X, y = np.asarray(X, float), np.asarray(y, float)
        sx, sy = np.log(_feature_scales(X)), np.log(_rating_scale(X, y))
        lo = np.r_[sx + np.log(LENGTH_SCALE_RANGE[0]), sy + np.log(SIGNAL_STD_RANGE[0]),
                   sy + np.log(NOISE_STD_RANGE[0])]
        hi = np.r_[sx + np.log(LENGTH_SCALE_RANGE[1]), sy + np.log(SIGNAL_STD_RANGE[1]),
                   sy + np.log(NOISE_STD_RANGE[1])]
        return Bounds(lo, hi)

    def clip(self, log_params: np.ndarray) -> np.ndarray:
        """``log_params`` clipped into the box."""
        return np.clip(log_params, self.lower, self.upper)

    def sample(self, *, rng: np.random.Generator) -> np.ndarray:
        """A point drawn uniformly (in log space) from the box."""
        return rng.uniform(self.lower, self.upper)

    def at_bounds(self, log_params: np.ndarray, tol: float = 1e-6) -> np.ndarray:
        """Boolean mask ``(D + 2,)`` of the entries within ``tol`` of a bound."""
        return (log_params - self.lower <= tol) | (self.upper - log_params <= tol)


# ----------------------------------------------------------------------------------------------------------
# ML-II search (thesis 4-3-3) inside the box
# ----------------------------------------------------------------------------------------------------------
Method = Literal["trust-region-cvxpy", "lbfgsb"]
#: Stationarity: both searches stop when the projected gradient (inf-norm of P(x - g) - x, P the projection
#: onto the box, g the gradient of -lml in log space) is <= GTOL (scipy's L-BFGS-B default pgtol). L-BFGS-B
#: also stops on a relative decrease of -lml <= FTOL in one iteration (its default factr * eps); the trust
#: region does not (a flat region is not an optimum) and otherwise stops only when no step can decrease
#: -lml at working precision (radius below TR_RADIUS_MIN), at the step cap or at the evaluation budget.
FTOL = 2.220446049250313e-09
GTOL = 1e-5
#: Trust-region constants (Nocedal & Wright Alg. 4.1): initial, largest and smallest radius (inf-norm, in
#: log units) and the acceptance threshold eta.
TR_RADIUS0, TR_RADIUS_MAX, TR_RADIUS_MIN, TR_ETA = 1.0, 10.0, 1e-9, 1e-4
#: Smallest curvature the model keeps, relative to the largest |eigenvalue| of the Hessian.
EIG_FLOOR = 1e-8
#: Why a search stopped (``FitResult.stop``): "gradient" (projected gradient <= GTOL), "decrease" (L-BFGS-B's
#: relative-decrease rule), "step" (no decrease possible at working precision), "cap" (``max_iter`` steps),
#: "max_evals" (evaluation budget spent), "failed" (lml not finite at the start, or a solver failure).
STOPS = ("gradient", "decrease", "step", "cap", "max_evals", "failed")


class HyperparameterBoundWarning(UserWarning):
    """A fitted hyperparameter ended on a bound of the search box."""


@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit`.

    Attributes
    ----------
    log_params : ndarray (D + 2,)   best point found (over all starts)
    lml : float                     its log marginal likelihood (Eq. 4-6)
    n_evals : int                   likelihood evaluations, all starts (see :func:`fit` for the count)
    n_qp_solves : int               cvxpy QP solves, all starts; 0 for L-BFGS-B
    at_bounds : tuple of str        names (:func:`hyperparameter_names`) of the entries on a bound
    method : str
    solver : str or None            QP solver of the trust-region steps (None for L-BFGS-B)
    n_steps : int                   iterations, all starts (trust-region steps tried; L-BFGS-B iterations)
    stop : str                      why the search from the best start stopped (one of :data:`STOPS`)
    projected_gradient : float      inf-norm of the projected gradient of -lml at ``log_params``
    """

    log_params: np.ndarray
    lml: float
    n_evals: int
    n_qp_solves: int
    at_bounds: tuple[str, ...]
    method: str
    solver: str | None
    n_steps: int = 0
    stop: str = ""
    projected_gradient: float = float("nan")


class _BudgetSpent(Exception):
    """Raised by :class:`_Objective` when a search asks for an evaluation past ``max_evals``."""


class _Objective:
    """f(x) = -lml(x), its gradient (and Hessian), for the minimisers.

    Counts evaluations (one per point: one factorisation of K_y), reports each point to ``callback`` and
    raises :class:`_BudgetSpent` instead of evaluating past ``max_evals`` evaluations of one start.
    """

    def __init__(self, X: np.ndarray, y: np.ndarray, callback: Callable[[np.ndarray], None] | None,
                 max_evals: int | None = None):
        self.X, self.y, self.callback, self.max_evals = X, y, callback, max_evals
        self.n_evals, self.start_evals = 0, 0

    def new_start(self) -> None:
        self.start_evals = 0

    def _count(self, x: np.ndarray) -> None:
        if self.max_evals is not None and self.start_evals >= self.max_evals:
            raise _BudgetSpent
        self.n_evals += 1
        self.start_evals += 1
        if self.callback is not None:
            self.callback(np.array(x, dtype=float))

    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        self._count(x)
        value, grad = lml(x, self.X, self.y)
        return -value, -grad

    def with_hessian(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        self._count(x)
        value, grad, hess = lml_hessian(x, self.X, self.y)
        return -value, -grad, -hess


class _Outcome(NamedTuple):
    """What one search from one start returns."""

    x: np.ndarray
    f: float
    n_qp: int
    n_steps: int
    stop: str


def projected_gradient(x: np.ndarray, g: np.ndarray, bounds: Bounds) -> float:
    """inf-norm of P(x - g) - x, P the projection onto the box (first-order optimality measure; 0 exactly
    at a stationary point of the box-constrained problem)."""
    return float(np.max(np.abs(bounds.clip(x - g) - x)))


def curvature_model(H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(B, U)``: the positive definite model B = U'U of the Hessian ``H (p, p)`` of f = -lml.

    B = H where H is positive definite (Newton's model, exact near a maximum of the likelihood); otherwise
    every eigenvalue lambda of H is replaced by max(|lambda|, EIG_FLOOR max |lambda|), so the model keeps the
    size of the curvature in every direction and climbs out along the negative ones (the trust region
    bounds the step). U is upper triangular.
    """
    try:
        return H, np.linalg.cholesky(H).T
    except np.linalg.LinAlgError:
        lam, V = np.linalg.eigh(H)
        top = float(np.max(np.abs(lam))) if np.all(np.isfinite(lam)) else 0.0
        lam = np.maximum(np.abs(lam), max(EIG_FLOOR * top, 1e-300))
        B = (V * lam) @ V.T
        return B, np.linalg.qr(np.sqrt(lam)[:, None] * V.T, mode="r")


def face_newton_step(g: np.ndarray, B: np.ndarray, lo: np.ndarray, hi: np.ndarray, eps: float) -> np.ndarray | None:
    """The minimiser of g'd + 1/2 d'Bd over lo <= d <= hi (lo <= 0 <= hi) when the face the box is about to
    hold decides it, else None (the caller then solves the QP).

    The binding entries are those within ``eps`` of a bound (hi_i <= eps or lo_i >= -eps) that the gradient
    pushes onto it (g_i < 0, resp. g_i > 0): they move onto the bound (the eps-active set of Bertsekas'
    projected Newton method; ``eps`` must be below the region's radius so that the bound is the box's). The
    rest take the Newton step d_F = -B_FF^-1 (g_F + B_FA d_A). The result is the exact minimiser of the
    (convex) QP if it is feasible and the binding entries' multipliers (g + B d)_i still push outwards
    (KKT conditions, sufficient for a convex QP).
    """
    up = (hi <= eps) & (g < 0.0)
    down = (lo >= -eps) & (g > 0.0) & ~up
    bind = up | down
    d = np.where(up, hi, np.where(down, lo, 0.0))
    free = ~bind
    if np.any(free):
        rhs = g[free] + B[np.ix_(free, bind)] @ d[bind]
        try:
            c = np.linalg.cholesky(B[np.ix_(free, free)])
        except np.linalg.LinAlgError:
            return None
        d[free] = -scipy.linalg.cho_solve((c, True), rhs, check_finite=False)
    if np.any(d < lo) or np.any(d > hi):
        return None
    mult = (g + B @ d)[bind]
    return d if np.all(np.where(up[bind], mult <= 0.0, mult >= 0.0)) else None


#: Largest distance to a bound at which an entry pushed onto it is moved onto it (see face_newton_step).
ACTIVE_EPS = 1e-3


def cauchy_step(g: np.ndarray, B: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """A step along the projected steepest descent path, clip(-t g, lo, hi), with t the model's minimiser
    along -g (g'g / g'Bg), halved until the model decreases: the fallback when the QP's step does not
    decrease the model (its solution is only as accurate as the solver's tolerances)."""
    t = float(g @ g) / max(float(g @ B @ g), 1e-300)
    for _ in range(60):
        d = np.clip(-t * g, lo, hi)
        if -float(g @ d + 0.5 * d @ B @ d) > 0.0:
            break
        t *= 0.5
    return d


def _new_radius(r: float, rho: float, step: float) -> float:
    """Trust-region radius update (N&W Alg. 4.1): shrink to step/4 if rho < 1/4; double (up to the
    maximum) if rho > 3/4 and the step reached the region's edge; else keep."""
    if rho < 0.25:
        return 0.25 * step
    if rho > 0.75 and step >= 0.99 * r:
        return min(2.0 * r, TR_RADIUS_MAX)
    return r


def trust_region(fun: _Objective, x0: np.ndarray, bounds: Bounds, max_iter: int) -> _Outcome:
    """Minimise ``fun`` in the box by a Newton trust-region method (N&W Alg. 4.1, inf-norm region).

    Each step d minimises the model g'd + 1/2 d'Bd over max(lb - x, -r) <= d <= min(ub - x, r), B the
    positive definite :func:`curvature_model` of the exact Hessian. The step is first tried on the face
    the box holds (:func:`face_newton_step`, no QP); only when the box or the region decides it is the
    box-constrained QP solved by cvxpy (:func:`sarl_lib.boxqp.box_qp`, compiled once per dimension and
    process). rho = actual / predicted decrease; the step is accepted if rho > eta. Stops when the
    projected gradient is <= GTOL, when the radius falls below TR_RADIUS_MIN or the model predicts no
    decrease (nothing left to gain at working precision), or after ``max_iter`` steps.
    """
    x = bounds.clip(np.asarray(x0, float))
    f, g, H = fun.with_hessian(x)
    r, n_qp = TR_RADIUS0, 0
    for k in range(max_iter):
        if not (np.isfinite(f) and np.all(np.isfinite(g))):
            return _Outcome(x, f, n_qp, k, "failed")
        if projected_gradient(x, g, bounds) <= GTOL:
            return _Outcome(x, f, n_qp, k, "gradient")
        B, U = curvature_model(H)
        lo, hi = np.maximum(bounds.lower - x, -r), np.minimum(bounds.upper - x, r)
        pg = projected_gradient(x, g, bounds)
        d = face_newton_step(g, B, lo, hi, min(ACTIVE_EPS, pg, 0.5 * r))
        if d is None:
            try:
                d = boxqp.box_qp(len(x)).solve(g, U, lo, hi)
            except RuntimeError as err:
                warnings.warn(f"trust-region search stopped early: {err}", RuntimeWarning, stacklevel=4)
                return _Outcome(x, f, n_qp, k, "failed")
            n_qp += 1
        s = bounds.clip(x + d) - x  # the QP meets the box to its tolerance only
        pred = -float(g @ s + 0.5 * s @ B @ s)
        if not pred > 0.0:
            s = bounds.clip(x + cauchy_step(g, B, lo, hi)) - x
            pred = -float(g @ s + 0.5 * s @ B @ s)
        if not pred > 0.0:
            return _Outcome(x, f, n_qp, k + 1, "step")
        try:
            f_new, g_new, H_new = fun.with_hessian(x + s)
        except _BudgetSpent:
            return _Outcome(x, f, n_qp, k + 1, "max_evals")
        rho = (f - f_new) / pred if np.isfinite(f_new) else -np.inf
        r = _new_radius(r, rho, float(np.max(np.abs(s))))
        if rho > TR_ETA:
            x, f, g, H = x + s, f_new, g_new, H_new
        if r < TR_RADIUS_MIN:
            return _Outcome(x, f, n_qp, k + 1, "step")
    done = projected_gradient(x, g, bounds) <= GTOL
    return _Outcome(x, f, n_qp, max_iter, "gradient" if done else "cap")


def lbfgsb(fun: _Objective, x0: np.ndarray, bounds: Bounds, max_iter: int) -> _Outcome:
    """scipy's L-BFGS-B on the same objective and box, with its default tolerances (GTOL, FTOL).

    With an evaluation budget the search ends at the best point evaluated when the budget is spent.
    """
    best = [np.inf, None]

    def tracked(x):
        f, g = fun(x)
        if f < best[0]:
            best[:] = [f, np.array(x)]
        return f, g

    try:
        res = scipy.optimize.minimize(tracked, bounds.clip(np.asarray(x0, float)), jac=True, method="L-BFGS-B",
                                      bounds=list(zip(bounds.lower, bounds.upper)),
                                      options={"maxiter": max_iter, "ftol": FTOL, "gtol": GTOL})
    except _BudgetSpent:
        return _Outcome(bounds.clip(best[1]), float(best[0]), 0, 0, "max_evals")
    return _Outcome(bounds.clip(res.x), float(res.fun), 0, int(res.nit), _lbfgsb_stop(res))


def _lbfgsb_stop(res) -> str:
    """:data:`STOPS` entry for scipy's L-BFGS-B result."""
    msg = str(res.message).upper().replace("_", " ")
    if "PROJECTED GRADIENT" in msg:
        return "gradient"
    if "REL REDUCTION" in msg or "RELATIVE REDUCTION" in msg:
        return "decrease"
    return "cap" if res.status == 1 else "failed"


#: The bounded searches, by method name: ``search(fun, x0 (D + 2,), bounds, max_iter) -> _Outcome`` minimising
#: ``fun(x) -> (-lml, -grad)`` (``fun.with_hessian`` adds -Hessian) inside ``bounds`` from ``x0``.
OPTIMISERS: dict[str, Callable[..., _Outcome]] = {
    "trust-region-cvxpy": trust_region,
    "lbfgsb": lbfgsb,
}
METHODS: tuple[str, ...] = tuple(OPTIMISERS)


def _check_options(method: str, n_restarts: int, max_iter: int, max_evals: int | None) -> None:
    """ValueError quoting a bad option and the allowed values."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(map(repr, METHODS))}; got {method!r}")
    for name, value in (("n_restarts", n_restarts), ("max_iter", max_iter), ("max_evals", max_evals)):
        if name == "max_evals" and value is None:
            continue
        low = 0 if name == "n_restarts" else 1
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}{' or None' if name == 'max_evals' else ''}; "
                             f"got {value!r}")


def fit(X: np.ndarray, y: np.ndarray, *, rng: np.random.Generator, method: Method = "trust-region-cvxpy",
        n_restarts: int = 0, bounds: Bounds | None = None, max_iter: int = 200, max_evals: int | None = None,
        callback: Callable[[np.ndarray], None] | None = None) -> FitResult:
    """ML-II hyperparameters: maximise :func:`sarl_lib.gp.lml` (thesis Eq. 4-6, Section 4-3-3) inside a box.

    The first start is :func:`initial_log_params` (the original's rule, facts §6.3) clipped into the
    box; ``n_restarts`` more starts are drawn uniformly (log space) from the box with ``rng``. The best
    end point over the starts is returned. A :class:`HyperparameterBoundWarning` names every entry that
    ends within 1e-6 of a bound; the names are also in ``FitResult.at_bounds``.

    An *evaluation* is one computation of the likelihood at one point (one Cholesky factorisation of
    K_y; with its gradient, and for the trust region also its Hessian): every point ``callback`` sees,
    the start included. ``max_evals`` caps them per start, as the original's ``minimize(..., -100)`` capped
    its function evaluations at 100 (facts §6.3): the search then ends at its best point so far.

    Parameters
    ----------
    X : ndarray (n, D);  y : ndarray (n,)
    rng : numpy Generator for the restarts (not drawn from when ``n_restarts == 0``)
    method : "trust-region-cvxpy" (Newton trust region whose box-decided steps are cvxpy QPs, see
        :func:`trust_region`) or "lbfgsb" (scipy's L-BFGS-B: same objective, box, starts)
    n_restarts : int >= 0
    bounds : Bounds, default :meth:`Bounds.from_data`
    max_iter : int >= 1, iterations per start (trust region: steps tried; L-BFGS-B: its iterations)
    max_evals : int >= 1 or None (no budget), likelihood evaluations per start
    callback : called with a copy ``(D + 2,)`` of every point at which the likelihood is evaluated
    """
    _check_options(method, n_restarts, max_iter, max_evals)
    X, y, _ = _as_data(X, y, np.zeros(np.shape(X)[-1] + 2))
    if len(y) == 0:
        raise ValueError("fit needs at least one rating; got X of shape (0, D)")
    bounds = Bounds.from_data(X, y) if bounds is None else bounds
    if bounds.lower.shape != (X.shape[1] + 2,):
        raise ValueError(f"bounds must have shape ({X.shape[1] + 2},); got {bounds.lower.shape}")
    starts = [initial_log_params(X, y)] + [bounds.sample(rng=rng) for _ in range(n_restarts)]
    fun = _Objective(X, y, callback, max_evals)
    search = OPTIMISERS[method]
    best, n_qp, n_steps = None, 0, 0
    for x0 in starts:
        fun.new_start()
        out = search(fun, x0, bounds, max_iter)
        n_qp, n_steps = n_qp + out.n_qp, n_steps + out.n_steps
        if best is None or out.f < best.f:
            best = out
    return _result(best, X, y, bounds, fun.n_evals, n_qp, n_steps, method)


def _result(best: _Outcome, X: np.ndarray, y: np.ndarray, bounds: Bounds, n_evals: int, n_qp: int,
            n_steps: int, method: str) -> FitResult:
    """FitResult at ``best.x``; warns about the hyperparameters on a bound."""
    x = best.x
    names = hyperparameter_names(X.shape[1])
    on = tuple(names[i] for i in np.flatnonzero(bounds.at_bounds(x)))
    if on:
        warnings.warn(f"hyperparameters on a bound of the search box: {', '.join(on)} (log_params="
                      f"{np.round(x, 4).tolist()})", HyperparameterBoundWarning, stacklevel=3)
    value, grad = lml(x, X, y)
    return FitResult(np.array(x), float(value), n_evals, n_qp, on, method,
                     boxqp.QP_SOLVER if method == "trust-region-cvxpy" else None, n_steps, best.stop,
                     projected_gradient(x, -grad, bounds))
