"""ML-II search of the ratings-and-comparisons GP (:mod:`sarl_lib.pref_gp`) inside log-space bounds.

The same bounded searches as :func:`sarl_lib.gp_search.fit` (:data:`sarl_lib.gp_search.OPTIMISERS`: the
Newton trust region with cvxpy box steps, or L-BFGS-B), on f = -log q, the negative Laplace evidence of
:func:`sarl_lib.pref_gp.evidence`, and its exact gradient. The trust region's curvature is a BFGS matrix,
not an exact Hessian: the implicit terms make the evidence's Hessian need fourth derivatives of the
likelihood and one more solve per hyperparameter pair; BFGS updates from the gradients at the accepted
points (curvature pairs with s'y <= 1e-10 |s| |y| skipped; the identity at each start, scaled by y'y / s'y
at the first pair, Nocedal & Wright Eq. 6.20) keep one evaluation per point, as the trust region on the LML.

Start and box (:func:`start_and_bounds`) extend :func:`sarl_lib.gp_search.initial_log_params` and
:class:`sarl_lib.gp_search.Bounds` to the items of the comparisons: s_d is the std of feature d over all
items, s_y the std of the ratings (with :func:`sarl_lib.gp_search.initial_log_params`' fallback for
constant ratings), or 1 without ratings (comparisons alone fix no unit: the latent is then in units of its
prior std). With ratings only, start and box are gp_search's, plus sigma_p.
l_d in s_d [1e-2, 1e2], sigma_f in s_y [1e-3, 1e2], sigma_n and
sigma_p in s_y [1e-4, 2] (a comparison's noise bounded as a rating's); the start is l_d = s_d, sigma_f =
s_y, sigma_n = sigma_p = s_y / 10 (the rating rule's sigma_n, and for sigma_p the same guess, which
:mod:`sarl_lib.experts`' default comparison noise matches). With comparisons alone the evidence depends on
sigma_f / sigma_p only along one direction; the box bounds that direction.
"""

from __future__ import annotations

import warnings
from typing import Callable

import numpy as np

from sarl_lib import boxqp, gp_search, pref_gp

__all__ = ["fit", "start_and_bounds"]


def _latent_scale(data: pref_gp.PrefData) -> float:
    """s_y: the rating scale of :func:`sarl_lib.gp_search.initial_log_params`, or 1 without ratings."""
    rated = data.is_rating
    if not rated.any():
        return 1.0
    return gp_search._rating_scale(data.X[: int(rated.sum())], data.y[rated])


def start_and_bounds(data: pref_gp.PrefData) -> tuple[np.ndarray, gp_search.Bounds]:
    """The documented start ``(D + 3,)`` and box of the search (module docstring)."""
    sx = np.log(gp_search._feature_scales(data.X))
    sy = np.log(_latent_scale(data))
    ls_lo, ls_hi = (np.log(v) for v in gp_search.LENGTH_SCALE_RANGE)
    sf_lo, sf_hi = (np.log(v) for v in gp_search.SIGNAL_STD_RANGE)
    sn_lo, sn_hi = (np.log(v) for v in gp_search.NOISE_STD_RANGE)
    lo = np.r_[sx + ls_lo, sy + sf_lo, sy + sn_lo, sy + sn_lo]
    hi = np.r_[sx + ls_hi, sy + sf_hi, sy + sn_hi, sy + sn_hi]
    scale = _latent_scale(data)
    start = np.log(np.r_[gp_search._feature_scales(data.X), scale, scale / 10.0, scale / 10.0])
    return start, gp_search.Bounds(lo, hi)


class _Evidence(gp_search._Objective):
    """f = -log q and its gradient for the searches, with a BFGS curvature for the trust region.

    Counts evaluations and honours ``max_evals`` as :class:`sarl_lib.gp_search._Objective`; each evaluation
    starts Newton from the mode of the last one (the mode is found to NEWTON_TOL either way).
    """

    def __init__(self, data: pref_gp.PrefData, callback: Callable | None, max_evals: int | None):
        super().__init__(data.X, data.y, callback, max_evals)
        self.data, self._a, self._bfgs, self._first = data, None, None, True

    def new_start(self) -> None:
        super().new_start()
        self._bfgs, self._first = None, True

    def _evaluate(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        self._count(x)
        try:
            value, grad, st = pref_gp.evidence(np.asarray(x, float), self.data, self._a)
        except (np.linalg.LinAlgError, FloatingPointError):
            return np.inf, np.zeros(len(x))
        self._a = st.a
        return -value, -grad

    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        return self._evaluate(x)

    def with_terms(self, x: np.ndarray) -> tuple[float, np.ndarray, tuple | None]:
        f, g = self._evaluate(x)
        return f, g, (np.array(x, float), g) if np.isfinite(f) else None

    def hessian(self, x: np.ndarray, terms: tuple) -> np.ndarray:
        """The BFGS matrix at the accepted point ``x`` (updated from the previous accepted point)."""
        x, g = terms
        if self._bfgs is None:
            H = np.eye(len(x))
        else:
            x0, g0, H = self._bfgs
            s, y = x - x0, g - g0
            sy = float(s @ y)
            if sy > 1e-10 * np.linalg.norm(s) * np.linalg.norm(y):
                if self._first:  # scale the identity first (Nocedal & Wright Eq. 6.20)
                    H, self._first = np.eye(len(x)) * float(y @ y) / sy, False
                Hs = H @ s
                H = H - np.outer(Hs, Hs) / float(s @ Hs) + np.outer(y, y) / sy
        self._bfgs = (x, g, H)
        return H


def fit(
    data: pref_gp.PrefData,
    *,
    rng: np.random.Generator,
    method: gp_search.Method = "trust-region-cvxpy",
    n_restarts: int = 0,
    max_iter: int = 200,
    max_evals: int | None = None,
    callback: Callable[[np.ndarray], None] | None = None,
) -> gp_search.FitResult:
    """ML-II hyperparameters ``(D + 3,)`` of the ratings-and-comparisons GP: maximise log q in the box.

    As :func:`sarl_lib.gp_search.fit` (same searches, options, restarts drawn from ``rng``, evaluation
    count and stops), on :func:`sarl_lib.pref_gp.evidence` from :func:`start_and_bounds`'s start; the
    result's ``lml`` is the approximate log evidence at ``log_params``.
    """
    gp_search._check_options(method, n_restarts, max_iter, max_evals)
    start, bounds = start_and_bounds(data)
    starts = [start] + [bounds.sample(rng=rng) for _ in range(n_restarts)]
    fun = _Evidence(data, callback, max_evals)
    best, n_qp, n_steps = gp_search.multi_start(fun, starts, bounds, method, max_iter)
    x = bounds.clip(best.x)
    value, grad, _ = pref_gp.evidence(x, data)
    names = pref_gp.hyperparameter_names(data.X.shape[1])
    on = tuple(names[i] for i in np.flatnonzero(bounds.at_bounds(x)))
    if on:
        warnings.warn(
            f"hyperparameters on a bound of the search box: {', '.join(on)}",
            gp_search.HyperparameterBoundWarning,
            stacklevel=2,
        )
    return gp_search.FitResult(
        np.array(x),
        float(value),
        fun.n_evals,
        n_qp,
        on,
        method,
        boxqp.QP_SOLVER if method == "trust-region-cvxpy" else None,
        n_steps,
        best.stop,
        gp_search.projected_gradient(x, -grad, bounds),
    )
