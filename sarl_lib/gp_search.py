"""ML-II hyperparameter search of the GP inside log-space bounds (thesis 4-3-3).

* :func:`initial_log_params` -- the original's data-driven start (facts §6.3); :class:`Bounds` -- the
  documented data-scaled box.
* :func:`fit` -- maximise :func:`sarl_lib.gp.lml` in the box with one of the searches of
  :data:`OPTIMISERS` (method name -> function): a Newton trust-region method on the exact Hessian of the
  LML (:func:`sarl_lib.gp.hessian_from_terms`, from the factorisation that gave the value) whose steps
  minimise its model in the box and the region, in numpy (:mod:`sarl_lib.tr_step`) where the face the box
  holds decides them and as box-constrained QPs solved by cvxpy (:mod:`sarl_lib.boxqp`) where the box
  does, or scipy's L-BFGS-B on the same objective, bounds and starts. Both stop on the projected gradient
  (:data:`GTOL`); see :data:`STOPS`.

Hyperparameters are ``log_params (D + 2,)`` = [log l_1..l_D, log sigma_f, log sigma_n] (:mod:`sarl_lib.gp`).
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from typing import Callable, Literal, NamedTuple

import numpy as np
import scipy.optimize

from sarl_lib import boxqp, cg_minimize
from sarl_lib.gp import _as_data, hessian_from_terms, hyperparameter_names, lml, lml_terms, sq_diffs
from sarl_lib.tr_step import cauchy_step, curvature_model, region_step, tail_step

__all__ = [
    "METHODS",
    "OPTIMISERS",
    "Bounds",
    "FitResult",
    "HyperparameterBoundWarning",
    "fit",
    "initial_log_params",
]


# ----------------------------------------------------------------------------------------------------------
# Initial values (facts §6.3) and log-space bounds
# ----------------------------------------------------------------------------------------------------------
#: Bound rule (factors applied to the data scales, see :meth:`Bounds.from_data`).
LENGTH_SCALE_RANGE = (1e-2, 1e2)
SIGNAL_STD_RANGE = (1e-3, 1e2)
NOISE_STD_RANGE = (1e-4, 2.0)


def _std(a: np.ndarray) -> np.ndarray:
    """Sample std along axis 0, N-1 normalised (MATLAB ``std``).

    Exactly 0 for fewer than 2 rows and for columns whose spread is at rounding level (below 1e-12 of
    their largest magnitude).
    """
    a = np.asarray(a, float)
    if len(a) < 2:
        return np.zeros(a.shape[1:])
    s = np.std(a, axis=0, ddof=1)
    return np.where(s > 1e-12 * np.max(np.abs(a), axis=0), s, 0.0)


def _feature_scales(X: np.ndarray) -> np.ndarray:
    """Per-feature std ``(D,)``, with a fallback for constant features.

    A constant feature gets the mean of the other stds (or 1 if all vanish).
    """
    s = _std(X)
    fallback = float(s[s > 0].mean()) if np.any(s > 0) else 1.0
    return np.where(s > 0, s, fallback)


def _rating_scale(X: np.ndarray, y: np.ndarray) -> float:
    """std(y) (N-1), or the mean feature scale for constant ratings.

    The fallback is facts §6.3's.
    """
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
    """Box ``lower <= log_params <= upper`` for the ML-II search.

    Both bounds are ``(D + 2,)``.

    :meth:`from_data` scales the box to the data: with s_d the std of feature d and s_y the std of the
    ratings (both N-1; the fallbacks of :func:`initial_log_params` when they vanish),

    * l_d      in s_d * [1e-2, 1e2]   (shorter: white noise between neighbours; longer: the feature is
      irrelevant, the kernel varies by < 0.1 % across the data),
    * sigma_f  in s_y * [1e-3, 1e2]   (room for a zero-mean prior far from the ratings' mean),
    * sigma_n  in s_y * [1e-4, 2]     (the floor keeps K + sigma_n^2 I factorisable -- for the likelihood
      and the posterior alike, which factorise the same matrix: scaled to a unit diagonal, its smallest
      eigenvalue is at least (1e-4 / 1e2)^2 = 1e-12 less the rounding of K, at most (n - 1)((D + 2) / e
      + 3) u (u = 2^-53) with K built from the rows' differences -- the fallback of
      :func:`sarl_lib.gp._train_factor`, as the fast expansion errs by u |x / l|^2 on near-duplicate rows
      -- and Cholesky completes while that exceeds n (n + 1) u (Demmel's condition): for n (n + D + 5) <
      9000 (n <= 84 at D = 16) and data scales whose squares are normal floats; the noise cannot exceed the
      spread of the ratings).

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
        """The documented data-scaled box for ``X (n, D)``, ``y (n,)`` (the rule: the class docstring)."""
        X, y = np.asarray(X, float), np.asarray(y, float)
        sx, sy = np.log(_feature_scales(X)), np.log(_rating_scale(X, y))
        lo = np.r_[
            sx + np.log(LENGTH_SCALE_RANGE[0]),
            sy + np.log(SIGNAL_STD_RANGE[0]),
            sy + np.log(NOISE_STD_RANGE[0]),
        ]
        hi = np.r_[
            sx + np.log(LENGTH_SCALE_RANGE[1]),
            sy + np.log(SIGNAL_STD_RANGE[1]),
            sy + np.log(NOISE_STD_RANGE[1]),
        ]
        return Bounds(lo, hi)

    def clip(self, log_params: np.ndarray) -> np.ndarray:
        """``log_params`` clipped into the box."""
        return np.clip(log_params, self.lower, self.upper)

    def sample(self, *, rng: np.random.Generator) -> np.ndarray:
        """A point drawn uniformly (in log space) from the box."""
        return rng.uniform(self.lower, self.upper)

    def at_bounds(self, log_params: np.ndarray, tol: float = 1e-6) -> np.ndarray:
        """Boolean mask ``(D + 2,)``: the entries within ``tol`` of a bound."""
        return (log_params - self.lower <= tol) | (self.upper - log_params <= tol)


# ----------------------------------------------------------------------------------------------------------
# ML-II search (thesis 4-3-3) inside the box
# ----------------------------------------------------------------------------------------------------------
Method = Literal["trust-region-cvxpy", "lbfgsb", "trust-region-ftol", "trust-region-open", "cg-gpml"]
#: Stationarity: both searches stop when the projected gradient (inf-norm of P(x - g) - x, P the projection
#: onto the box, g the gradient of -lml in log space) is <= GTOL (scipy's L-BFGS-B default pgtol). L-BFGS-B
#: also stops on a relative decrease of -lml <= FTOL in one iteration (its default factr * eps); the trust
#: region does not (a flat region is not an optimum) and otherwise stops only when no step can decrease
#: -lml at working precision (radius below TR_RADIUS_MIN), at the step cap or at the evaluation budget.
FTOL = 2.220446049250313e-09
GTOL = 1e-5
#: Trust-region constants (Nocedal & Wright Alg. 4.1): initial, largest and smallest radius (l2 norm, in
#: log units) and the acceptance threshold eta.
TR_RADIUS0, TR_RADIUS_MAX, TR_RADIUS_MIN, TR_ETA = 1.0, 10.0, 1e-9, 1e-4
#: Largest distance to a bound at which an entry pushed onto it is held there (tr_step.region_step).
ACTIVE_EPS = 1e-3
#: Relative size of a predicted decrease below which f's difference is taken from its gradients (_ratio).
DECREASE_NOISE = 1e-8
#: Why a search stopped (``FitResult.stop``): "gradient" (projected gradient <= GTOL), "decrease" (L-BFGS-B's
#: relative-decrease rule), "step" (no decrease possible at working precision), "cap" (``max_iter`` steps),
#: "max_evals" (evaluation budget spent), "failed" (lml not finite at the start, or a solver failure).
STOPS = ("gradient", "decrease", "step", "cap", "max_evals", "failed")


class HyperparameterBoundWarning(UserWarning):
    """A fitted hyperparameter ended on a bound of the search box."""


@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit`: the best point and how it was found.

    Attributes
    ----------
    log_params : ndarray (D + 2,)   best point found (over all starts), inside the box exactly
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
    """A search asked :class:`_Objective` for an evaluation past ``max_evals``."""


class _Objective:
    """f(x) = -lml(x), its gradient (and Hessian), for the minimisers.

    Counts evaluations (one per point: one factorisation of K_y), reports each point to ``callback`` and
    raises :class:`_BudgetSpent` instead of evaluating past ``max_evals`` evaluations of one start.
    """

    def __init__(
        self,
        X: np.ndarray,
        y: np.ndarray,
        callback: Callable[[np.ndarray], None] | None,
        max_evals: int | None = None,
    ):
        self.X, self.y, self.callback, self.max_evals = X, y, callback, max_evals
        self.n_evals, self.start_evals, self._sq = 0, 0, None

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

    def with_terms(self, x: np.ndarray) -> tuple[float, np.ndarray, tuple | None]:
        """f, its gradient and the factorisation's intermediates.

        The intermediates are for :meth:`hessian`; None where lml fails.
        """
        self._count(x)
        terms = lml_terms(np.asarray(x, float), self.X, self.y)
        if terms is None:
            return np.inf, np.zeros(len(x)), None
        return -terms[0], -terms[1], terms

    def hessian(self, x: np.ndarray, terms: tuple) -> np.ndarray:
        """The Hessian ``(p, p)`` of f at ``x`` from its intermediates.

        From :meth:`with_terms`' intermediates there (no new factorisation, not counted); the squared
        differences of X are computed once per fit.
        """
        if self._sq is None:
            self._sq = sq_diffs(self.X)
        return -hessian_from_terms(terms, np.asarray(x, float), self._sq)


class _Outcome(NamedTuple):
    """What one search from one start returns."""

    x: np.ndarray
    f: float
    n_qp: int
    n_steps: int
    stop: str
    g: np.ndarray | None = None  #: gradient of f at x when the search has it (else _result evaluates it)


def projected_gradient(x: np.ndarray, g: np.ndarray, bounds: Bounds) -> float:
    """inf-norm of the projected gradient at ``x`` in the box.

    |P(x - g) - x|_inf, P the projection onto the box: the first-order optimality measure, 0 exactly at a
    stationary point of the box-constrained problem.
    """
    return float(np.max(np.abs(bounds.clip(x - g) - x)))


def _new_radius(r: float, rho: float, step: float) -> float:
    """Trust-region radius update (N&W Alg. 4.1): shrink to a quarter of the step (l2 length, at most r)
    if rho < 1/4; double (up to the maximum) if rho > 3/4 and the step reached the region's edge; else keep.
    """
    if rho < 0.25:
        return 0.25 * min(step, r)
    if rho > 0.75 and step >= 0.99 * r:
        return min(2.0 * r, TR_RADIUS_MAX)
    return r


def _ratio(f: float, f_new: float, g: np.ndarray, g_new: np.ndarray, s: np.ndarray, pred: float) -> float:
    """rho = actual / predicted decrease of f over the step ``s``.

    Where the predicted decrease is below the rounding noise of f (DECREASE_NOISE max(1, |f|)), the actual one
    is -1/2 (g + g_new)'s, the trapezoidal rule on the gradients at both ends (exact for a quadratic; the
    approximate Armijo test of Hager & Zhang 2005): the difference of two values of f there is rounding
    noise.
    """
    if not np.isfinite(f_new):
        return -np.inf
    if abs(pred) <= DECREASE_NOISE * max(1.0, abs(f)):
        return -0.5 * float((g + g_new) @ s) / pred
    return (f - f_new) / pred


def _step(
    g: np.ndarray, H: np.ndarray, x: np.ndarray, bounds: Bounds, r: float, pg: float
) -> tuple[np.ndarray, float, int]:
    """The trust-region step from ``x``: ``(s, pred, n_qp)``.

    The step ``s (p,)`` from ``x`` with gradient ``g``, Hessian ``H`` and projected gradient ``pg``
    (:func:`projected_gradient`), the decrease its model predicts and whether it took a QP (0 or 1).

    :func:`sarl_lib.tr_step.region_step` (numpy, model H, l2 region) decides most steps; where the box
    decides it, the box QP with the positive definite :func:`sarl_lib.tr_step.curvature_model` B over the
    box and the inf-norm region of radius r is solved by cvxpy; a QP step that does not decrease its model
    (solver tolerance) is replaced by :func:`sarl_lib.tr_step.cauchy_step`. Raises RuntimeError when the
    QP solver fails.
    """
    lo_box, hi_box = bounds.lower - x, bounds.upper - x
    eps = min(ACTIVE_EPS, pg, 0.5 * r)
    d = region_step(g, H, lo_box, hi_box, r, eps)
    if d is not None:
        s = bounds.clip(x + d) - x
        pred = -float(g @ s + 0.5 * s @ H @ s)
        if pred > 0.0:
            return s, pred, 0
    B, U = curvature_model(H)
    lo, hi = np.maximum(lo_box, -r), np.minimum(hi_box, r)
    s = bounds.clip(x + boxqp.box_qp(len(x)).solve(g, U, lo, hi)) - x  # the QP meets the box to its tolerance
    pred = -float(g @ s + 0.5 * s @ B @ s)
    if not pred > 0.0:
        s = bounds.clip(x + cauchy_step(g, B, lo, hi)) - x
        pred = -float(g @ s + 0.5 * s @ B @ s)
    return s, pred, 1


def trust_region(
    fun: _Objective, x0: np.ndarray, bounds: Bounds, max_iter: int, ftol: float | None = None
) -> _Outcome:
    """Minimise ``fun`` in the box by a Newton trust-region method.

    N&W Alg. 4.1 on the exact Hessian.

    Each step (:func:`_step`) minimises a quadratic model of f within the box and the region: in numpy
    where the face the box holds decides it, else by the cvxpy box QP (:func:`sarl_lib.boxqp.box_qp`,
    compiled once per dimension and process). rho = actual / predicted decrease; the step is accepted if
    rho > eta, and the Hessian is computed only at accepted points (from the same factorisation). Stops
    when the projected gradient is <= GTOL, when the radius falls below TR_RADIUS_MIN or the model
    predicts no decrease (nothing left to gain at working precision), or after ``max_iter`` steps. The
    first time the projected gradient is <= GTOL, the entries still heading for a bound are tried on it
    (:func:`sarl_lib.tr_step.tail_step`, one step, kept if f decreases; the search goes on from there if
    the gradient rule no longer holds). With ``ftol`` it also stops, as the previous round's search did,
    when an accepted step decreases f by <= ftol max(|f|, |f_new|, 1) ("decrease").
    """
    x = bounds.clip(np.asarray(x0, float))
    f, g, at_x = fun.with_terms(x)
    H, r, n_qp, tail_tried = None, TR_RADIUS0, 0, False
    for k in range(max_iter):
        if not (np.isfinite(f) and np.all(np.isfinite(g))):
            return _Outcome(x, f, n_qp, k, "failed", g)
        pg = projected_gradient(x, g, bounds)
        stationary = pg <= GTOL
        if stationary and tail_tried:
            return _Outcome(x, f, n_qp, k, "gradient", g)
        H = fun.hessian(x, at_x) if H is None else H  # only at accepted points, when a step needs it
        if stationary:
            s, tail_tried = tail_step(g, H, bounds.lower - x, bounds.upper - x, ACTIVE_EPS), True
            if s is None:
                return _Outcome(x, f, n_qp, k, "gradient", g)
            try:
                f_new, g_new, terms = fun.with_terms(bounds.clip(x + s))
            except _BudgetSpent:
                return _Outcome(x, f, n_qp, k + 1, "gradient", g)  # x met the gradient rule
            if f_new < f:  # kept only if f decreases; the gradient rule is checked again
                x, f, g, at_x, H = bounds.clip(x + s), f_new, g_new, terms, None
            continue
        try:
            s, pred, used = _step(g, H, x, bounds, r, pg)
        except RuntimeError as err:
            warnings.warn(f"trust-region search stopped early: {err}", RuntimeWarning, stacklevel=4)
            return _Outcome(x, f, n_qp, k, "failed", g)
        n_qp += used
        if not pred > 0.0:
            return _Outcome(x, f, n_qp, k + 1, "step", g)
        try:
            f_new, g_new, terms = fun.with_terms(x + s)
        except _BudgetSpent:
            return _Outcome(x, f, n_qp, k + 1, "max_evals", g)
        rho = _ratio(f, f_new, g, g_new, s, pred)
        r = _new_radius(r, rho, float(np.sqrt(s @ s)))
        if rho > TR_ETA:
            small = ftol is not None and f - f_new <= ftol * max(abs(f), abs(f_new), 1.0)
            x, f, g, at_x, H = x + s, f_new, g_new, terms, None
            if small:
                return _Outcome(x, f, n_qp, k + 1, "decrease", g)
        if r < TR_RADIUS_MIN:
            return _Outcome(x, f, n_qp, k + 1, "step", g)
    done = projected_gradient(x, g, bounds) <= GTOL
    return _Outcome(x, f, n_qp, max_iter, "gradient" if done else "cap", g)


def lbfgsb(fun: _Objective, x0: np.ndarray, bounds: Bounds, max_iter: int) -> _Outcome:
    """scipy's L-BFGS-B on the same objective and box, with its default tolerances (GTOL, FTOL).

    With an evaluation budget the search ends at the best point evaluated when the budget is spent.
    """
    best = [np.inf, None, None]  # f, x, g of the best point evaluated

    def tracked(x):
        f, g = fun(x)
        if f < best[0]:
            best[:] = [f, np.array(x), g]
        return f, g

    def outcome(x, f, n_steps, stop):  # with the gradient the search saw at x when x is its best point
        known = best[1] is not None and np.array_equal(x, best[1]) and f == best[0]
        return _Outcome(x, f, 0, n_steps, stop, best[2] if known else None)

    try:
        res = scipy.optimize.minimize(
            tracked,
            bounds.clip(np.asarray(x0, float)),
            jac=True,
            method="L-BFGS-B",
            bounds=list(zip(bounds.lower, bounds.upper)),
            options={"maxiter": max_iter, "ftol": FTOL, "gtol": GTOL},
        )
    except _BudgetSpent:
        return outcome(bounds.clip(best[1]), float(best[0]), 0, "max_evals")
    return outcome(bounds.clip(res.x), float(res.fun), int(res.nit), _lbfgsb_stop(res))


def _lbfgsb_stop(res) -> str:
    """:data:`STOPS` entry for scipy's L-BFGS-B result."""
    msg = str(res.message).upper().replace("_", " ")
    if "PROJECTED GRADIENT" in msg:
        return "gradient"
    if "REL REDUCTION" in msg or "RELATIVE REDUCTION" in msg:
        return "decrease"
    return "cap" if res.status == 1 else "failed"


#: The original's lower clamp of every log hyperparameter (facts §6.3); OPEN_UPPER (e^30 ~ 1e13) stands in
#: for its missing upper limit.
ORIGINAL_CLAMP, OPEN_UPPER = -10.0, 30.0


def open_bounds(X: np.ndarray, y: np.ndarray) -> Bounds:
    """The original's box ``(D + 2,)``: log hyperparameters >= ORIGINAL_CLAMP, <= OPEN_UPPER."""
    return Bounds(np.full(np.shape(X)[1] + 2, ORIGINAL_CLAMP), np.full(np.shape(X)[1] + 2, OPEN_UPPER))


#: The box of the methods that do not use :meth:`Bounds.from_data` (chapter 10's ablations).
BOUND_RULES = {"trust-region-open": open_bounds, "cg-gpml": open_bounds}


#: The bounded searches, by method name: ``search(fun, x0 (D + 2,), bounds, max_iter) -> _Outcome`` minimising
#: ``fun(x) -> (-lml, -grad)`` (``fun.with_terms`` and ``fun.hessian`` add the Hessian) inside ``bounds`` from
#: ``x0``.
OPTIMISERS: dict[str, Callable[..., _Outcome]] = {
    "trust-region-cvxpy": trust_region,
    "lbfgsb": lbfgsb,
    "trust-region-ftol": functools.partial(trust_region, ftol=FTOL),
    "trust-region-open": cg_minimize.quietly(trust_region),
    "cg-gpml": cg_minimize.gp_search_method,
}
#: The searches in the data-scaled box (chapter 4 compares them); the others are chapter 10's ablations.
METHODS: tuple[str, ...] = ("trust-region-cvxpy", "lbfgsb")


def _check_options(method: str, n_restarts: int, max_iter: int, max_evals: int | None) -> None:
    """ValueError quoting a bad option and the allowed values."""
    if method not in OPTIMISERS:
        raise ValueError(f"method must be one of {', '.join(map(repr, OPTIMISERS))}; got {method!r}")
    for name, value in (("n_restarts", n_restarts), ("max_iter", max_iter), ("max_evals", max_evals)):
        if name == "max_evals" and value is None:
            continue
        low = 0 if name == "n_restarts" else 1
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(
                f"{name} must be an integer >= {low}{' or None' if name == 'max_evals' else ''}; "
                f"got {value!r}"
            )


def fit(
    X: np.ndarray,
    y: np.ndarray,
    *,
    rng: np.random.Generator,
    method: Method = "trust-region-cvxpy",
    n_restarts: int = 0,
    bounds: Bounds | None = None,
    max_iter: int = 200,
    max_evals: int | None = None,
    callback: Callable[[np.ndarray], None] | None = None,
) -> FitResult:
    """ML-II hyperparameters: maximise the likelihood inside a box.

    Maximises :func:`sarl_lib.gp.lml` (thesis Eq. 4-6, Section 4-3-3).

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
    bounds : Bounds, default :meth:`Bounds.from_data` (:data:`BOUND_RULES` for the methods with another)
    max_iter : int >= 1, iterations per start (trust region: steps tried; L-BFGS-B: its iterations)
    max_evals : int >= 1 or None (no budget), likelihood evaluations per start
    callback : called with a copy ``(D + 2,)`` of every point at which the likelihood is evaluated
    """
    _check_options(method, n_restarts, max_iter, max_evals)
    X, y, _ = _as_data(X, y, np.zeros(np.shape(X)[-1] + 2))
    if len(y) == 0:
        raise ValueError("fit needs at least one rating; got X of shape (0, D)")
    bounds = BOUND_RULES.get(method, Bounds.from_data)(X, y) if bounds is None else bounds
    if bounds.lower.shape != (X.shape[1] + 2,):
        raise ValueError(f"bounds must have shape ({X.shape[1] + 2},); got {bounds.lower.shape}")
    starts = [initial_log_params(X, y)] + [bounds.sample(rng=rng) for _ in range(n_restarts)]
    fun = _Objective(X, y, callback, max_evals)
    best, n_qp, n_steps = multi_start(fun, starts, bounds, method, max_iter)
    return _result(best, X, y, bounds, fun.n_evals, n_qp, n_steps, method)


def multi_start(fun, starts, bounds: Bounds, method: str, max_iter: int) -> tuple[_Outcome, int, int]:
    """The best end point of ``OPTIMISERS[method]`` from each of ``starts`` (the first of equal ``f``) and
    the QP solves and steps of all starts; ``fun`` (an objective with ``new_start()``, called before each
    start) counts the evaluations and spends each start's budget. :func:`fit` and the ratings-and-comparisons
    search (:func:`sarl_lib.pref_search.fit`) share it."""
    search, best, n_qp, n_steps = OPTIMISERS[method], None, 0, 0
    for x0 in starts:
        fun.new_start()
        out = search(fun, x0, bounds, max_iter)
        n_qp, n_steps = n_qp + out.n_qp, n_steps + out.n_steps
        best = out if best is None or out.f < best.f else best
    return best, n_qp, n_steps


def _result(
    best: _Outcome,
    X: np.ndarray,
    y: np.ndarray,
    bounds: Bounds,
    n_evals: int,
    n_qp: int,
    n_steps: int,
    method: str,
) -> FitResult:
    """FitResult at ``best.x`` clipped into the box (a trust-region iterate x + s can overshoot a bound by
    rounding; the likelihood is then evaluated afresh there); warns about the hyperparameters on a bound."""
    x = bounds.clip(best.x)
    if not np.array_equal(x, best.x):
        best = best._replace(g=None)
    names = hyperparameter_names(X.shape[1])
    on = tuple(names[i] for i in np.flatnonzero(bounds.at_bounds(x)))
    if on:
        warnings.warn(
            f"hyperparameters on a bound of the search box: {', '.join(on)} (log_params="
            f"{np.round(x, 4).tolist()})",
            HyperparameterBoundWarning,
            stacklevel=3,
        )
    value, grad = lml(x, X, y) if best.g is None else (-best.f, -best.g)  # the search's own figures at x
    solver = boxqp.QP_SOLVER if method.startswith("trust-region") else None
    pg = projected_gradient(x, -grad, bounds)
    return FitResult(np.array(x), float(value), n_evals, n_qp, on, method, solver, n_steps, best.stop, pg)
