"""ML-II hyperparameter search of the GP (thesis 4-3-3) inside explicit log-space bounds.

* :func:`initial_log_params` -- the original's data-driven start (facts §6.3); :class:`Bounds` -- the
  documented data-scaled box.
* :func:`fit` -- maximise :func:`sarl_lib.gp.lml` in the box with one of the searches of
  :data:`OPTIMISERS` (method name -> function): a trust-region quasi-Newton method whose every step is a
  box-constrained QP solved by cvxpy (:mod:`sarl_lib.boxqp`), or scipy's L-BFGS-B on the same objective,
  bounds and starts.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Callable, Literal

import numpy as np
import scipy.optimize

from sarl_lib import boxqp
from sarl_lib.gp import _as_data, hyperparameter_names, lml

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
    * sigma_n  in s_y * [1e-4, 2]     (the floor keeps K + sigma_n^2 I factorisable: its condition number
      stays below about n * (1e2 / 1e-4)^2; the noise cannot exceed the spread of the ratings).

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
#: Stopping rules shared by both methods (scipy's L-BFGS-B defaults): relative decrease of -lml on an
#: accepted step <= FTOL, or projected-gradient inf-norm <= GTOL.
FTOL = 2.220446049250313e-09
GTOL = 1e-5
#: Trust-region constants (Nocedal & Wright Alg. 4.1): initial, largest and smallest radius (inf-norm, in
#: log units) and the acceptance threshold eta.
TR_RADIUS0, TR_RADIUS_MAX, TR_RADIUS_MIN, TR_ETA = 1.0, 10.0, 1e-9, 1e-4
#: Curvature pairs kept by the quasi-Newton model (as L-BFGS-B's default m = 10).
BFGS_MEMORY = 10


class HyperparameterBoundWarning(UserWarning):
    """A fitted hyperparameter ended on a bound of the search box."""


@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit`.

    Attributes
    ----------
    log_params : ndarray (D + 2,)   best point found (over all starts)
    lml : float                     its log marginal likelihood (Eq. 4-6)
    n_evals : int                   lml evaluations, all starts
    n_qp_solves : int               cvxpy QP solves (= trust-region steps), all starts; 0 for L-BFGS-B
    at_bounds : tuple of str        names (:func:`hyperparameter_names`) of the entries on a bound
    method : str
    solver : str or None            QP solver of the trust-region steps (None for L-BFGS-B)
    """

    log_params: np.ndarray
    lml: float
    n_evals: int
    n_qp_solves: int
    at_bounds: tuple[str, ...]
    method: str
    solver: str | None


class _Objective:
    """f(x) = -lml(x) and its gradient, for the minimisers; counts evaluations and reports each point."""

    def __init__(self, X: np.ndarray, y: np.ndarray, callback: Callable[[np.ndarray], None] | None):
        self.X, self.y, self.callback, self.n_evals = X, y, callback, 0

    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        self.n_evals += 1
        if self.callback is not None:
            self.callback(np.array(x, dtype=float))
        value, grad = lml(x, self.X, self.y)
        return -value, -grad


class _DampedBFGS:
    """Limited-memory damped BFGS model ``B (p, p)`` of the Hessian of f = -lml, kept positive definite.

    B is rebuilt after every step from the last ``memory`` pairs (s, y) (step, gradient change): start
    from B0 = (s'y / s's) I of the newest pair with s'y > 0 (the curvature along that step; ``scale`` I
    before there is one) and apply, oldest first, the BFGS update with Powell's damping (Nocedal &
    Wright Procedure 18.2): y is replaced by r = theta y + (1 - theta) B s, theta = 1 if s'y >= 0.2 s'Bs
    else 0.8 s'Bs / (s'Bs - s'y), so that s'r >= 0.2 s'Bs > 0 and B stays positive definite.
    Forgetting old pairs (as L-BFGS-B does) matters here: curvature met far from x misleads the steps
    (with the full history the search took 4-5 times as many steps at D = 16 in our trials).
    """

    def __init__(self, p: int, scale: float, memory: int = BFGS_MEMORY):
        self.memory, self.scale, self.pairs = memory, scale, []
        self.B = np.eye(p) * scale

    def update(self, s: np.ndarray, yv: np.ndarray) -> None:
        """Add the pair (step ``s``, gradient change ``yv``) and rebuild B."""
        self.pairs = (self.pairs + [(s, yv, float(s @ yv))])[-self.memory:]
        curved = [(a, sy) for a, _, sy in self.pairs if sy > 0]
        sigma = curved[-1][1] / float(curved[-1][0] @ curved[-1][0]) if curved else self.scale
        B = np.eye(len(s)) * sigma
        for a, b, sy in self.pairs:
            B = _damped_bfgs_update(B, a, b, sy)
        self.B = B

    def factor(self) -> tuple[np.ndarray, np.ndarray]:
        """``(B, U)`` with B = U'U; if rounding has made B indefinite, the pairs are dropped and B is reset
        to its mean eigenvalue times I."""
        try:
            return self.B, np.linalg.cholesky(self.B).T
        except np.linalg.LinAlgError:
            mean_eig = float(np.trace(self.B)) / len(self.B)
            self.pairs, self.B = [], np.eye(len(self.B)) * (mean_eig if mean_eig > 0 else self.scale)
            return self.B, np.linalg.cholesky(self.B).T


def _damped_bfgs_update(B: np.ndarray, s: np.ndarray, yv: np.ndarray, sy: float) -> np.ndarray:
    """One Powell-damped BFGS update of ``B (p, p)`` with ``sy = s'y`` (N&W Procedure 18.2):
    B + r r' / s'r - B s s'B / s'Bs; B is returned unchanged if s'Bs ~ 0."""
    Bs = B @ s
    sBs = float(s @ Bs)
    if not sBs > 1e-300:
        return B
    theta = 1.0 if sy >= 0.2 * sBs else 0.8 * sBs / (sBs - sy)
    r = yv if theta == 1.0 else theta * yv + (1.0 - theta) * Bs
    V = np.array([r, Bs])
    return B + (V.T * np.array([1.0 / (theta * sy + (1.0 - theta) * sBs), -1.0 / sBs])) @ V


def _projected_gradient(x: np.ndarray, g: np.ndarray, bounds: Bounds) -> float:
    """inf-norm of P(x - g) - x, P the projection onto the box (first-order optimality measure)."""
    return float(np.max(np.abs(bounds.clip(x - g) - x)))


def _new_radius(r: float, rho: float, step: float) -> float:
    """Trust-region radius update (N&W Alg. 4.1): shrink to step/4 if rho < 1/4; double (up to the
    maximum) if rho > 3/4 and the step reached the region's edge; else keep."""
    if rho < 0.25:
        return 0.25 * step
    if rho > 0.75 and step >= 0.99 * r:
        return min(2.0 * r, TR_RADIUS_MAX)
    return r


def trust_region(fun: _Objective, x0: np.ndarray, bounds: Bounds, max_iter: int) -> tuple[np.ndarray, float, int]:
    """Minimise ``fun`` in the box by a quasi-Newton trust-region method; returns (x, f, n_qp_solves).

    Each step d is the cvxpy QP  min g'd + 1/2 |U d|^2  s.t.  max(lb - x, -r) <= d <= min(ub - x, r),
    B = U'U the damped-BFGS model (N&W Alg. 4.1 with an inf-norm region intersected with the box).
    rho = actual / predicted decrease; the step is accepted if rho > eta. B starts as |g| / r0 I, so the
    first step is r0 along -g.
    """
    qp = boxqp.box_qp(len(x0))
    x = bounds.clip(np.asarray(x0, float))
    f, g = fun(x)
    model = _DampedBFGS(len(x), max(float(np.linalg.norm(g)), 1e-12) / TR_RADIUS0)
    r, n_qp = TR_RADIUS0, 0
    while np.isfinite(f) and np.all(np.isfinite(g)) and n_qp < max_iter and r >= TR_RADIUS_MIN:
        if _projected_gradient(x, g, bounds) <= GTOL:
            break
        B, U = model.factor()
        try:
            d = qp.solve(g, U, np.maximum(bounds.lower - x, -r), np.minimum(bounds.upper - x, r))
        except RuntimeError as err:
            warnings.warn(f"trust-region search stopped early: {err}", RuntimeWarning, stacklevel=4)
            break
        n_qp += 1
        trial = bounds.clip(x + d)  # the QP meets the box to its tolerance only
        s = trial - x
        pred = -float(g @ s + 0.5 * s @ B @ s)
        if not pred > 0.0:  # no decrease of the model left: stationary to the QP's accuracy
            break
        f_new, g_new = fun(trial)
        rho = (f - f_new) / pred if np.isfinite(f_new) else -np.inf
        if np.isfinite(f_new):
            model.update(s, g_new - g)
        r = _new_radius(r, rho, float(np.max(np.abs(s))))
        if rho > TR_ETA:
            small = f - f_new <= FTOL * max(abs(f), abs(f_new), 1.0)
            x, f, g = trial, f_new, g_new
            if small:
                break
    return x, f, n_qp


def lbfgsb(fun: _Objective, x0: np.ndarray, bounds: Bounds, max_iter: int) -> tuple[np.ndarray, float, int]:
    """scipy's L-BFGS-B on the same objective, box and stopping rules; returns (x, f, 0)."""
    res = scipy.optimize.minimize(fun, bounds.clip(np.asarray(x0, float)), jac=True, method="L-BFGS-B",
                                  bounds=list(zip(bounds.lower, bounds.upper)),
                                  options={"maxiter": max_iter, "ftol": FTOL, "gtol": GTOL})
    return bounds.clip(res.x), float(res.fun), 0


#: The bounded searches, by method name: ``search(fun, x0 (D + 2,), bounds, max_iter) -> (x, f, n_qp_solves)``
#: minimising ``fun(x) -> (-lml, -grad)`` inside ``bounds`` from ``x0``.
OPTIMISERS: dict[str, Callable[..., tuple[np.ndarray, float, int]]] = {
    "trust-region-cvxpy": trust_region,
    "lbfgsb": lbfgsb,
}
METHODS: tuple[str, ...] = tuple(OPTIMISERS)


def _check_options(method: str, n_restarts: int, max_iter: int) -> None:
    """ValueError quoting a bad option and the allowed values."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(map(repr, METHODS))}; got {method!r}")
    if isinstance(n_restarts, bool) or not isinstance(n_restarts, (int, np.integer)) or n_restarts < 0:
        raise ValueError(f"n_restarts must be an integer >= 0; got {n_restarts!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"max_iter must be an integer >= 1; got {max_iter!r}")


def fit(X: np.ndarray, y: np.ndarray, *, rng: np.random.Generator, method: Method = "trust-region-cvxpy",
        n_restarts: int = 0, bounds: Bounds | None = None, max_iter: int = 200,
        callback: Callable[[np.ndarray], None] | None = None) -> FitResult:
    """ML-II hyperparameters: maximise :func:`sarl_lib.gp.lml` (thesis Eq. 4-6, Section 4-3-3) inside a box.

    The first start is :func:`initial_log_params` (the original's rule, facts §6.3) clipped into the
    box; ``n_restarts`` more starts are drawn uniformly (log space) from the box with ``rng``. The best
    end point over the starts is returned. A :class:`HyperparameterBoundWarning` names every entry that
    ends within 1e-6 of a bound; the names are also in ``FitResult.at_bounds``.

    Parameters
    ----------
    X : ndarray (n, D);  y : ndarray (n,)
    rng : numpy Generator for the restarts (not drawn from when ``n_restarts == 0``)
    method : "trust-region-cvxpy" (quasi-Newton trust region whose every step is a cvxpy QP, see
        :func:`trust_region`) or "lbfgsb" (scipy's L-BFGS-B: same objective, box, starts, tolerances)
    n_restarts : int >= 0
    bounds : Bounds, default :meth:`Bounds.from_data`
    max_iter : int >= 1, iterations per start (trust region: QP solves; L-BFGS-B: its iterations)
    callback : called with a copy ``(D + 2,)`` of every point at which the likelihood is evaluated
    """
    _check_options(method, n_restarts, max_iter)
    X, y, _ = _as_data(X, y, np.zeros(np.shape(X)[-1] + 2))
    if len(y) == 0:
        raise ValueError("fit needs at least one rating; got X of shape (0, D)")
    bounds = Bounds.from_data(X, y) if bounds is None else bounds
    if bounds.lower.shape != (X.shape[1] + 2,):
        raise ValueError(f"bounds must have shape ({X.shape[1] + 2},); got {bounds.lower.shape}")
    starts = [initial_log_params(X, y)] + [bounds.sample(rng=rng) for _ in range(n_restarts)]
    fun = _Objective(X, y, callback)
    search = OPTIMISERS[method]
    best, n_qp = None, 0
    for x0 in starts:
        x, f, k = search(fun, x0, bounds, max_iter)
        n_qp += k
        if best is None or f < best[1]:
            best = (x, f)
    return _result(best[0], X, y, bounds, fun.n_evals, n_qp, method)


def _result(x: np.ndarray, X: np.ndarray, y: np.ndarray, bounds: Bounds, n_evals: int, n_qp: int,
            method: str) -> FitResult:
    """FitResult at ``x``; warns about the hyperparameters on a bound."""
    names = hyperparameter_names(X.shape[1])
    on = tuple(names[i] for i in np.flatnonzero(bounds.at_bounds(x)))
    if on:
        warnings.warn(f"hyperparameters on a bound of the search box: {', '.join(on)} (log_params="
                      f"{np.round(x, 4).tolist()})", HyperparameterBoundWarning, stacklevel=3)
    return FitResult(np.array(x), float(lml(x, X, y)[0]), n_evals, n_qp, on, method,
                     boxqp.QP_SOLVER if method == "trust-region-cvxpy" else None)
