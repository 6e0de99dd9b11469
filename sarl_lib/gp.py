"""Gaussian process reward model maths (thesis 4-3): kernel, posterior, marginal likelihood, ML-II search.

The GP is the one the original code used (facts §6.3): zero prior mean, squared-exponential ARD kernel
(thesis Eq. 4-1), Gaussian rating noise. Hyperparameters live in log space::

    log_params (D + 2,) = [log l_1, ..., log l_D, log sigma_f, log sigma_n]

* :func:`lml` -- log marginal likelihood (Eq. 4-6) and its analytic gradient w.r.t. ``log_params``.
* :func:`posterior`, :func:`predict`, :func:`cov` -- the posterior (Eqs. 4-3, 4-4) through a Cholesky
  factor; :func:`condition` adds one point with the hyperparameters fixed by a rank-one extension of the
  factor (O(n^2)); :func:`hypothetical_means` does the same for many candidates at once, in closed form.
* :func:`fit` -- ML-II (thesis 4-3-3) inside explicit log-space :class:`Bounds`, either by a trust-region
  quasi-Newton method whose every step is a box-constrained QP solved by cvxpy (compiled once per
  dimension), or by scipy's L-BFGS-B on the same objective, bounds and starts.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Callable, Literal

import numpy as np
import scipy.linalg
import scipy.optimize
from scipy.linalg import lapack

__all__ = [
    "Bounds", "FitResult", "HyperparameterBoundWarning", "Posterior", "condition", "cov", "fit",
    "hyperparameter_names", "hypothetical_means", "initial_log_params", "kernel", "lml", "posterior",
    "predict",
]

_LOG_2PI = float(np.log(2.0 * np.pi))


# ----------------------------------------------------------------------------------------------------------
# Kernel (thesis Eqs. 4-1, 4-2)
# ----------------------------------------------------------------------------------------------------------
def _split(log_params: np.ndarray) -> tuple[np.ndarray, float, float]:
    """``(length_scales (D,), sigma_f, sigma_n)`` of ``log_params (D + 2,)``."""
    p = np.exp(log_params)
    return p[:-2], float(p[-2]), float(p[-1])


def _sq_dist(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances ``(a, b)`` between the rows of ``A (a, D)`` and ``B (b, D)``.

    Expanded as |a|^2 + |b|^2 - 2 a'b after centring both on B's mean, so that a large common offset
    (relative to the spread) does not cancel the differences away.
    """
    c = B.mean(axis=0)
    A, B = A - c, B - c
    d2 = A @ B.T
    d2 *= -2.0
    d2 += np.einsum("ij,ij->i", A, A)[:, None]
    d2 += np.einsum("ij,ij->i", B, B)[None, :]
    return np.maximum(d2, 0.0, out=d2)


def _self_sq_dist(Z: np.ndarray) -> np.ndarray:
    """Squared distances ``(n, n)`` between the rows of ``Z (n, D)``, which the caller has centred."""
    d2 = Z @ Z.T
    sq = d2.diagonal().copy()
    d2 *= -2.0
    d2 += sq[:, None]
    d2 += sq[None, :]
    return np.maximum(d2, 0.0, out=d2)


def kernel(A: np.ndarray, B: np.ndarray, log_params: np.ndarray) -> np.ndarray:
    """Noise-free ARD squared-exponential covariance ``K(A, B) (a, b)`` (thesis Eqs. 4-1, 4-2).

    k(x, x') = sigma_f^2 exp(-1/2 sum_d (x_d - x'_d)^2 / l_d^2); ``A (a, D)``, ``B (b, D)``.
    """
    ls, sf, _ = _split(np.asarray(log_params, float))
    return sf * sf * np.exp(-0.5 * _sq_dist(A / ls, B / ls))


def _add_noise(K: np.ndarray, sigma_n: float) -> np.ndarray:
    """``K + sigma_n^2 I`` as a new array (K square)."""
    out = K.copy()
    out.flat[:: len(K) + 1] += sigma_n * sigma_n
    return out


def _cholesky(K: np.ndarray) -> np.ndarray | None:
    """Lower Cholesky factor of ``K (n, n)``, or None when K is not numerically positive definite."""
    L, info = lapack.dpotrf(K, lower=1, clean=1)
    return L if info == 0 else None


# ----------------------------------------------------------------------------------------------------------
# Log marginal likelihood (thesis Eq. 4-6) and its gradient
# ----------------------------------------------------------------------------------------------------------
def lml(log_params: np.ndarray, X: np.ndarray, y: np.ndarray) -> tuple[float, np.ndarray]:
    """Log marginal likelihood (thesis Eq. 4-6) and its gradient w.r.t. ``log_params``.

    log p(y | X) = -1/2 y' K_y^-1 y - 1/2 log|K_y| - n/2 log 2 pi, with K_y = K(X, X) + sigma_n^2 I.
    With alpha = K_y^-1 y and W = alpha alpha' - K_y^-1, d log p / d theta = 1/2 tr(W dK_y/d theta)
    (Rasmussen & Williams Eq. 5.9). For theta = log l_d, dK_y/d theta = K .* (x_id - x_jd)^2 / l_d^2, so
    with M = W .* K and z = x / l the derivative is rowsum(M) . z_d^2 - z_d' M z_d (no loop over pairs).

    Parameters
    ----------
    log_params : ndarray (D + 2,)
    X : ndarray (n, D)
    y : ndarray (n,)

    Returns
    -------
    value : float, ``-inf`` when K_y cannot be factorised (or a hyperparameter is not finite)
    grad : ndarray (D + 2,), zeros in that case
    """
    log_params, X, y = (np.asarray(a, dtype=float) for a in (log_params, X, y))
    grad = np.zeros(log_params.shape)
    if not np.all(np.isfinite(log_params)):
        return -np.inf, grad
    ls, sf, sn = _split(log_params)
    Z = (X - X.mean(axis=0)) / ls  # centred: the derivative's sum below is shift-invariant, cancellation-free
    Kf = sf * sf * np.exp(-0.5 * _self_sq_dist(Z))
    L = _cholesky(_add_noise(Kf, sn))
    if L is None:
        return -np.inf, grad
    alpha = _cho_solve(L, y)
    value = -0.5 * float(y @ alpha) - float(np.log(np.diag(L)).sum()) - 0.5 * len(y) * _LOG_2PI
    W = _inverse_from_cholesky(L)
    W *= -1.0
    W += np.outer(alpha, alpha)
    M = W * Kf
    grad[:-2] = M.sum(1) @ (Z * Z) - np.einsum("id,id->d", Z, M @ Z)
    grad[-2] = M.sum()
    grad[-1] = sn * sn * np.trace(W)
    return value, grad


def _cho_solve(L: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``K^-1 b`` from the lower Cholesky factor ``L`` of K (LAPACK potrs); ``b (n,)`` or ``(n, k)``."""
    x, info = lapack.dpotrs(L, b, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"potrs failed with info={info}")
    return x


def _inverse_from_cholesky(L: np.ndarray) -> np.ndarray:
    """``K^-1 (n, n)`` from the lower Cholesky factor ``L`` of K (LAPACK potri, symmetrised)."""
    inv, info = lapack.dpotri(L, lower=1)  # lower triangle of K^-1; the upper one keeps L's zeros
    if info != 0:
        raise np.linalg.LinAlgError(f"potri failed with info={info}")
    full = inv + inv.T
    full.flat[:: len(L) + 1] *= 0.5
    return full


# ----------------------------------------------------------------------------------------------------------
# Posterior (thesis Eqs. 4-3, 4-4)
# ----------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Posterior:
    """GP posterior at fixed hyperparameters (thesis Eqs. 4-3, 4-4); arrays are read-only.

    Attributes
    ----------
    X : ndarray (n, D)          rated inputs
    y : ndarray (n,)            ratings
    log_params : ndarray (D + 2,)
    chol : ndarray (n, n)       lower Cholesky factor L of K(X, X) + sigma_n^2 I
    alpha : ndarray (n,)        (K(X, X) + sigma_n^2 I)^-1 y
    """

    X: np.ndarray
    y: np.ndarray
    log_params: np.ndarray
    chol: np.ndarray
    alpha: np.ndarray

    def __post_init__(self) -> None:
        for name in ("X", "y", "log_params", "chol", "alpha"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    @property
    def noise_var(self) -> float:
        """sigma_n^2."""
        return float(np.exp(2.0 * self.log_params[-1]))

    @property
    def signal_var(self) -> float:
        """sigma_f^2 (the prior variance of the latent f)."""
        return float(np.exp(2.0 * self.log_params[-2]))


def posterior(X: np.ndarray, y: np.ndarray, log_params: np.ndarray) -> Posterior:
    """Posterior of the GP given ``X (n, D)``, ``y (n,)`` and ``log_params (D + 2,)``.

    Raises ``numpy.linalg.LinAlgError`` when K(X, X) + sigma_n^2 I is not numerically positive definite.
    """
    X, y, log_params = _as_data(X, y, log_params)
    L = _cholesky(_add_noise(kernel(X, X, log_params), _split(log_params)[2]))
    if L is None:
        raise np.linalg.LinAlgError(f"K + sigma_n^2 I is not positive definite at log_params={log_params}")
    return Posterior(X, y, log_params, L, _cho_solve(L, y))


def _as_data(X, y, log_params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validated float copies of ``X (n, D)``, ``y (n,)``, ``log_params (D + 2,)``."""
    X, y, log_params = (np.asarray(a, dtype=float) for a in (X, y, log_params))
    if X.ndim != 2 or y.shape != (len(X),) or log_params.shape != (X.shape[1] + 2,):
        raise ValueError(f"expected X (n, D), y (n,), log_params (D+2,); got {X.shape}, {y.shape}, "
                         f"{log_params.shape}")
    return X, y, log_params


def _half_solve(post: Posterior, A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``K(A, X) (a, n)`` and ``V = L^-1 K(X, A) (n, a)`` for test inputs ``A (a, D)``."""
    KA = kernel(np.asarray(A, float), post.X, post.log_params)
    V = scipy.linalg.solve_triangular(post.chol, KA.T, lower=True, check_finite=False)
    return KA, V


def predict(post: Posterior, Xs: np.ndarray, noise: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean and standard deviation at ``Xs (m, D)`` (thesis Eqs. 4-3, 4-4).

    mean = K(Xs, X) alpha; var = sigma_f^2 - diag(K(Xs, X) K_y^-1 K(X, Xs)) (+ sigma_n^2 if ``noise``:
    the predictive std of a rating, which is what the original's EPD used, facts §5.4).

    Returns
    -------
    mean : ndarray (m,)
    std : ndarray (m,)
    """
    KA, V = _half_solve(post, Xs)
    var = post.signal_var - np.einsum("ij,ij->j", V, V) + (post.noise_var if noise else 0.0)
    return KA @ post.alpha, np.sqrt(np.maximum(var, 0.0))


def cov(post: Posterior, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Posterior covariance ``(a, b)`` of the latent f between ``A (a, D)`` and ``B (b, D)`` (Eq. 4-4).

    Sigma(A, B) = K(A, B) - K(A, X) K_y^-1 K(X, B); no noise term, also when A and B share points.
    """
    _, VA = _half_solve(post, A)
    _, VB = _half_solve(post, B)
    return kernel(np.asarray(A, float), np.asarray(B, float), post.log_params) - VA.T @ VB


def condition(post: Posterior, x: np.ndarray, y: float) -> Posterior:
    """Posterior after one more rating ``y`` at ``x (D,)``, hyperparameters fixed, in O(n^2).

    The Cholesky factor is extended by one row (rank-one extension): with k = K(X, x),
    l = L^-1 k and lambda = sqrt(k(x, x) + sigma_n^2 - l'l),  L' = [[L, 0], [l', lambda]].
    alpha' follows from w' = L'^-1 y' = [w, (y - l'w) / lambda] (w = L^-1 y) and one back substitution
    alpha' = L'^-T w'. Both triangular solves are O(n^2).
    """
    x = np.asarray(x, dtype=float).reshape(1, -1)
    L, n = post.chol, len(post.y)
    _, V = _half_solve(post, x)
    l = V[:, 0]
    lam2 = post.signal_var + post.noise_var - float(l @ l)
    if not lam2 > 0.0:
        raise np.linalg.LinAlgError(f"rank-one extension lost positive definiteness (lambda^2={lam2})")
    lam = np.sqrt(lam2)
    L1 = np.zeros((n + 1, n + 1))
    L1[:n, :n] = L
    L1[n, :n] = l
    L1[n, n] = lam
    w = scipy.linalg.solve_triangular(L, post.y, lower=True, check_finite=False)
    w1 = np.append(w, (float(y) - l @ w) / lam)
    alpha1 = scipy.linalg.solve_triangular(L1, w1, lower=True, trans="T", check_finite=False)
    return Posterior(np.vstack([post.X, x]), np.append(post.y, float(y)), post.log_params, L1, alpha1)


def hypothetical_means(post: Posterior, C: np.ndarray, y_c: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Posterior means at ``B`` after adding one candidate of ``C`` with a hypothetical rating, for each.

    With the hyperparameters fixed, conditioning on one more rating y_c at c moves the mean at b by

        m'(b) = m(b) + Sigma(b, c) (y_c - m(c)) / (Sigma(c, c) + sigma_n^2),

    where m and Sigma are the current posterior mean and latent covariance (Eqs. 4-3, 4-4). This equals
    ``predict(condition(post, c, y_c), B)[0]`` without forming the new posterior (EPD, thesis 4-4-1).

    Parameters
    ----------
    post : Posterior
    C : ndarray (c, D)         candidates, each added on its own (not together)
    y_c : ndarray (c,) or (c, s)   hypothetical rating(s) of each candidate (e.g. s = 2 sigma points)
    B : ndarray (b, D)         evaluation points

    Returns
    -------
    ndarray (c, b), or (c, s, b) when ``y_c`` is (c, s)
    """
    C, B, y_c = (np.asarray(a, dtype=float) for a in (C, B, y_c))
    if y_c.shape[:1] != C.shape[:1] or y_c.ndim not in (1, 2):
        raise ValueError(f"y_c must be (c,) or (c, s) with c = len(C) = {len(C)}; got {y_c.shape}")
    KC, VC = _half_solve(post, C)
    KB, VB = _half_solve(post, B)
    m_c, m_b = KC @ post.alpha, KB @ post.alpha
    denom = post.signal_var - np.einsum("ij,ij->j", VC, VC) + post.noise_var  # (c,)
    sigma_cb = kernel(C, B, post.log_params) - VC.T @ VB  # (c, b)
    gain = (y_c.reshape(len(C), -1) - m_c[:, None]) / denom[:, None]  # (c, s)
    out = m_b[None, None, :] + gain[:, :, None] * sigma_cb[:, None, :]
    return out[:, 0, :] if y_c.ndim == 1 else out


# ----------------------------------------------------------------------------------------------------------
# Initial values (facts §6.3) and log-space bounds
# ----------------------------------------------------------------------------------------------------------
#: Bound rule (factors applied to the data scales, see :meth:`Bounds.from_data`).
LENGTH_SCALE_RANGE = (1e-2, 1e2)
SIGNAL_STD_RANGE = (1e-3, 1e2)
NOISE_STD_RANGE = (1e-4, 2.0)


def hyperparameter_names(dim: int) -> tuple[str, ...]:
    """Names of the entries of ``log_params (dim + 2,)``, as used in warnings and ``FitResult.at_bounds``."""
    return tuple(f"log_length_scale[{d}]" for d in range(dim)) + ("log_signal_std", "log_noise_std")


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
# The trust-region step: a box-constrained QP compiled once by cvxpy (DPP) and re-solved through its data
# ----------------------------------------------------------------------------------------------------------
QP_SOLVER = "CLARABEL"
#: Solver options. Clarabel: no presolve (nothing to remove; also what lets cvxpy update the solver's data
#: in place between steps) and no iterative refinement (a step needs only the ratio test's accuracy); its
#: default tolerances (1e-8) are kept. Only Clarabel is wired: its cvxpy interface passes all the data on
#: every warm call, while e.g. OSQP's compares against the previous data, which the in-place writes defeat.
_QP_OPTIONS = {"CLARABEL": {"presolve_enable": False, "iterative_refinement_enable": False}}


class _BoxQP:
    """The trust-region subproblem  min_d g'd + 1/2 |U d|^2  s.t.  lo <= d <= hi,  d (n,).

    Built once with cvxpy Parameters g (n,), U (n, n), lo (n,), hi (n,); ``sum_squares(U @ d)`` keeps it
    DPP (``quad_form`` with a parameter matrix would not be). cvxpy compiles it once, and its solver data
    (the arrays of ``Problem.get_problem_data``) are then an affine function of the parameter values
    p = [g, U (row-major), lo, hi]:  data = M [p; 1]. M is read off ``get_problem_data`` at p = 0 and at
    each unit vector (exact, since DPP makes the map affine; once per dimension, about 0.1-0.4 s). A
    re-solve only forms M [p; 1] (a gather: every data entry depends on at most one parameter here),
    writes it into the compiled data in place (fixed sparsity patterns) and calls the solver through
    cvxpy's ``SolvingChain.solve_via_data`` with ``warm_start=True``, which lets cvxpy's Clarabel
    interface update the solver's data instead of rebuilding the solver. d is read from the solver's
    primal vector at the offset cvxpy gave it (checked against ``Problem.unpack_results`` at compile
    time). This skips cvxpy's per-call parameter application, reduction passes and solution inversion.
    The compiled data are shared per dimension (module cache) and written in place: not thread-safe;
    run parallel fits in processes.
    """

    def __init__(self, n: int, solver: str = QP_SOLVER) -> None:
        import cvxpy as cp

        if solver not in _QP_OPTIONS:
            raise ValueError(f"QP solver must be one of {', '.join(map(repr, _QP_OPTIONS))}; got {solver!r}")
        self.n, self.solver, self.options = n, solver, _QP_OPTIONS[solver]
        self.d = cp.Variable(n, name="d")
        self.params = (cp.Parameter(n, name="g"), cp.Parameter((n, n), name="U"),
                       cp.Parameter(n, name="lo"), cp.Parameter(n, name="hi"))
        g, U, lo, hi = self.params
        self.problem = cp.Problem(cp.Minimize(g @ self.d + 0.5 * cp.sum_squares(U @ self.d)),
                                  [self.d >= lo, self.d <= hi])
        if not self.problem.is_dpp():
            raise RuntimeError("the trust-region QP is not DPP")
        self._compile()
        self._offset = self._locate_d()

    def _data_at(self, p: np.ndarray) -> tuple[dict, dict[str, np.ndarray]]:
        """cvxpy's solver data at parameter values ``p`` and its numeric blocks as dense arrays."""
        n = self.n
        for param, a, b in zip(self.params, (0, n, n + n * n, 2 * n + n * n),
                               (n, n + n * n, 2 * n + n * n, 3 * n + n * n)):
            param.value = p[a:b].reshape(param.shape)
        data, self.chain, self.inverse = self.problem.get_problem_data(self.solver,
                                                                       solver_opts=dict(self.options))
        blocks = {k: (v.toarray() if hasattr(v, "toarray") else np.asarray(v, float))
                  for k, v in data.items() if hasattr(v, "toarray") or isinstance(v, np.ndarray)}
        return data, blocks

    def _compile(self) -> None:
        """Compile once; read off, block by block, the affine map p -> solver data as a gather."""
        n_p = self.n * self.n + 3 * self.n
        template, base = self._data_at(np.zeros(n_p))
        probes = [self._data_at(e)[1] for e in np.eye(n_p)]
        self._data, self._gathers = dict(template), []
        for key, b0 in base.items():
            sparse = hasattr(template[key], "toarray")
            if not sparse and b0.ndim != 1:
                raise RuntimeError(f"unexpected dense 2-D QP data block {key!r}")
            M = np.column_stack([(pr[key] - b0).ravel(order="F") for pr in probes])
            const = b0.ravel(order="F")
            rows = np.flatnonzero(np.any(M != 0, axis=1) | (const != 0)) if sparse else np.arange(len(const))
            M, const = M[rows], const[rows]
            if np.any(np.count_nonzero(M, axis=1) > 1):
                raise RuntimeError(f"QP data block {key!r} mixes parameters; the gather does not apply")
            idx = np.abs(M).argmax(axis=1)
            coef = M[np.arange(len(rows)), idx]
            self._data[key] = _pattern(rows, b0.shape) if sparse else np.zeros(b0.shape)
            values = self._data[key].data if sparse else self._data[key]  # views written in place
            values[:] = const
            if np.any(coef != 0):
                self._gathers.append((values, idx, coef, const))

    def _locate_d(self) -> int | None:
        """Offset of d in the solver's primal vector, checked once against ``unpack_results``."""
        rng = np.random.default_rng(0)
        n = self.n
        U = np.triu(rng.standard_normal((n, n))) + 3 * np.eye(n)
        raw = self._raw_solve(np.concatenate([rng.standard_normal(n), U.ravel(), -0.1 * np.ones(n),
                                              0.1 * np.ones(n)]))
        self.problem.unpack_results(raw, self.chain, self.inverse)
        x = _primal(raw)
        for inv in self.inverse:
            offset = getattr(inv, "var_offsets", {}).get(self.d.id)
            if offset is not None and np.allclose(x[offset:offset + n], self.d.value, rtol=0, atol=1e-12):
                return int(offset)
        return None  # not found: fall back to unpack_results on every solve

    def _raw_solve(self, p: np.ndarray):
        """Write the parameter-dependent data for ``p`` and call the solver through cvxpy."""
        for values, idx, coef, const in self._gathers:
            values[:] = coef * p[idx] + const
        return self.chain.solve_via_data(self.problem, dict(self._data), warm_start=True, verbose=False,
                                         solver_opts=dict(self.options))

    def solve(self, g: np.ndarray, U: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """The minimiser d ``(n,)``; raises RuntimeError if the solver reports no solution.

        The objective is divided by c = max(|g|_inf, max_ij U_ij^2) first (same minimiser) so that the
        solver sees data of order one whatever the scale of the likelihood.
        """
        c = max(float(np.max(np.abs(g))), float(np.max(U * U)), 1e-300)
        raw = self._raw_solve(np.concatenate([g / c, U.ravel() / np.sqrt(c), lo, hi]))
        if self._offset is None:
            self.problem.unpack_results(raw, self.chain, self.inverse)
            d = np.full(self.n, np.nan) if self.d.value is None else np.array(self.d.value)
        else:
            d = _primal(raw)[self._offset:self._offset + self.n]
        if d.shape != (self.n,) or not np.all(np.isfinite(d)) or _status(raw) not in _SOLVED:
            raise RuntimeError(f"{self.solver} returned no solution to the trust-region QP "
                               f"(status {_status(raw)})")
        return d


_SOLVED = ("solved", "almostsolved")


def _pattern(rows: np.ndarray, shape: tuple):
    """Zero CSC matrix of ``shape`` whose pattern is ``rows`` (flat indices, column-major, sorted)."""
    import scipy.sparse as sp

    m, ncol = shape
    indptr = np.searchsorted(rows, np.arange(ncol + 1) * m).astype(np.int32)
    return sp.csc_array((np.zeros(len(rows)), (rows % m).astype(np.int32), indptr), shape=(m, ncol))


def _primal(raw) -> np.ndarray:
    """The solver's primal vector ``x`` (Clarabel's result)."""
    x = getattr(raw, "x", None)
    return np.full(0, np.nan) if x is None else np.asarray(x, dtype=float)


def _status(raw) -> str:
    """The solver's status in lower case (Clarabel's ``SolverStatus``)."""
    return str(getattr(raw, "status", "unknown")).lower()


_QP_CACHE: dict[tuple[int, str], _BoxQP] = {}


def _box_qp(n: int, solver: str = QP_SOLVER) -> _BoxQP:
    """The compiled QP for ``n`` hyperparameters (module-level cache: compiled once per process)."""
    key = (n, solver)
    if key not in _QP_CACHE:
        _QP_CACHE[key] = _BoxQP(n, solver)
    return _QP_CACHE[key]


# ----------------------------------------------------------------------------------------------------------
# ML-II search (thesis 4-3-3) inside the box
# ----------------------------------------------------------------------------------------------------------
Method = Literal["trust-region-cvxpy", "lbfgsb"]
METHODS: tuple[str, ...] = ("trust-region-cvxpy", "lbfgsb")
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


def _trust_region(fun: _Objective, x0: np.ndarray, bounds: Bounds, max_iter: int,
                  qp: _BoxQP) -> tuple[np.ndarray, float, int]:
    """Minimise ``fun`` in the box by a quasi-Newton trust-region method; returns (x, f, n_qp_solves).

    Each step d is the cvxpy QP  min g'd + 1/2 |U d|^2  s.t.  max(lb - x, -r) <= d <= min(ub - x, r),
    B = U'U the damped-BFGS model (N&W Alg. 4.1 with an inf-norm region intersected with the box).
    rho = actual / predicted decrease; the step is accepted if rho > eta. B starts as |g| / r0 I, so the
    first step is r0 along -g.
    """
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


def _lbfgsb(fun: _Objective, x0: np.ndarray, bounds: Bounds, max_iter: int) -> tuple[np.ndarray, float, int]:
    """scipy's L-BFGS-B on the same objective, box and stopping rules; returns (x, f, 0)."""
    res = scipy.optimize.minimize(fun, bounds.clip(np.asarray(x0, float)), jac=True, method="L-BFGS-B",
                                  bounds=list(zip(bounds.lower, bounds.upper)),
                                  options={"maxiter": max_iter, "ftol": FTOL, "gtol": GTOL})
    return bounds.clip(res.x), float(res.fun), 0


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
    """ML-II hyperparameters: maximise :func:`lml` (thesis Eq. 4-6, Section 4-3-3) inside a box.

    The first start is :func:`initial_log_params` (the original's rule, facts §6.3) clipped into the
    box; ``n_restarts`` more starts are drawn uniformly (log space) from the box with ``rng``. The best
    end point over the starts is returned. A :class:`HyperparameterBoundWarning` names every entry that
    ends within 1e-6 of a bound; the names are also in ``FitResult.at_bounds``.

    Parameters
    ----------
    X : ndarray (n, D);  y : ndarray (n,)
    rng : numpy Generator for the restarts (not drawn from when ``n_restarts == 0``)
    method : "trust-region-cvxpy" (quasi-Newton trust region whose every step is a cvxpy QP, see
        :func:`_trust_region`) or "lbfgsb" (scipy's L-BFGS-B: same objective, box, starts, tolerances)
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
    qp = _box_qp(X.shape[1] + 2) if method == "trust-region-cvxpy" else None
    best, n_qp = None, 0
    for x0 in starts:
        x, f, k = (_trust_region(fun, x0, bounds, max_iter, qp) if qp is not None
                   else _lbfgsb(fun, x0, bounds, max_iter))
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
                     QP_SOLVER if method == "trust-region-cvxpy" else None)
