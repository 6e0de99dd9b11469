"""Gaussian process maths (thesis 4-3): kernel, likelihood, posterior, conditioning.

The GP is the one the original code used (facts §6.3): zero prior mean, squared-exponential ARD kernel
(thesis Eq. 4-1), Gaussian rating noise. Hyperparameters live in log space::

    log_params (D + 2,) = [log l_1, ..., log l_D, log sigma_f, log sigma_n]

* :func:`lml` -- log marginal likelihood (Eq. 4-6) and its analytic gradient w.r.t. ``log_params``;
  :func:`lml_hessian` adds its exact Hessian (for the search's curvature model). A search that wants the
  Hessian only at some points calls :func:`lml_terms` (value, gradient and the factorisation's
  intermediates) and then :func:`hessian_from_terms` with the :func:`sq_diffs` of X, computed per fit.
* :func:`posterior`, :func:`predict`, :func:`cov` -- the posterior (Eqs. 4-3, 4-4) through a Cholesky
  factor; :func:`condition` adds one point with the hyperparameters fixed by a rank-one extension of the
  factor (O(n^2)); :func:`hypothetical_means` does the same for many candidates at once, in closed form.

The ML-II search over ``log_params`` (thesis 4-3-3) is :func:`sarl_lib.gp_search.fit`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.linalg
from scipy.linalg import lapack

__all__ = [
    "Posterior",
    "SqDiffs",
    "condition",
    "cov",
    "hessian_from_terms",
    "hyperparameter_names",
    "hypothetical_means",
    "kernel",
    "lml",
    "lml_hessian",
    "lml_terms",
    "posterior",
    "predict",
    "sq_diffs",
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
    """Squared Euclidean distances ``(a, b)`` between rows of A and B.

    ``A (a, D)``, ``B (b, D)``. Expanded as |a|^2 + |b|^2 - 2 a'b after centring both on B's mean, so that a
    large common offset (relative to the spread) does not cancel the differences away.
    """
    c = B.mean(axis=0)
    A, B = A - c, B - c
    d2 = A @ B.T
    d2 *= -2.0
    d2 += np.einsum("ij,ij->i", A, A)[:, None]
    d2 += np.einsum("ij,ij->i", B, B)[None, :]
    return np.maximum(d2, 0.0, out=d2)


def _self_sq_dist(Z: np.ndarray) -> np.ndarray:
    """Squared distances ``(n, n)`` between the rows of ``Z (n, D)``.

    The caller has centred Z.
    """
    d2 = Z @ Z.T
    sq = d2.diagonal().copy()
    d2 *= -2.0
    d2 += sq[:, None]
    d2 += sq[None, :]
    return np.maximum(d2, 0.0, out=d2)


def _pair_sq_dist(Z: np.ndarray) -> np.ndarray:
    """:func:`_self_sq_dist` summed from the rows' differences, feature by feature: each entry to a relative
    rounding error of (D + 2) u (u = 2^-53), however near-duplicate the rows, where the expansion errs by
    u |z|^2 (the fallback of :func:`_train_factor`)."""
    d2 = np.zeros((len(Z), len(Z)))
    for z in Z.T:
        diff = z[:, None] - z[None, :]
        d2 += diff * diff
    return d2


def kernel(A: np.ndarray, B: np.ndarray, log_params: np.ndarray) -> np.ndarray:
    """Noise-free ARD squared-exponential covariance ``K(A, B)`` (thesis Eqs. 4-1, 4-2).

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
    """Lower Cholesky factor of ``K (n, n)``, or None.

    None when K is not numerically positive definite.
    """
    L, info = lapack.dpotrf(K, lower=1, clean=1)
    return L if info == 0 else None


# ----------------------------------------------------------------------------------------------------------
# Log marginal likelihood (thesis Eq. 4-6) and its gradient
# ----------------------------------------------------------------------------------------------------------
def _train_cov(
    X: np.ndarray, log_params: np.ndarray, exact: bool = False
) -> tuple[np.ndarray, np.ndarray, float]:
    """The training covariance, one computation for likelihood and posterior.

    Returns ``Z (n, D)`` = (X - mean of X) / l (centred: the sums of :func:`lml` are shift-invariant and
    free of cancellation), ``Kf (n, n)`` = K(X, X) of Eq. 4-1 built from the distances of
    :func:`_self_sq_dist` (exact-zero diagonal; of :func:`_pair_sq_dist` if ``exact``), and sigma_n.
    :func:`lml` and :func:`posterior` factorise the same matrix Kf + sigma_n^2 I bit for bit
    (:func:`_train_factor`), so they agree on where it is positive definite.
    """
    ls, sf, sn = _split(log_params)
    Z = (X - X.mean(axis=0)) / ls
    return Z, sf * sf * np.exp(-0.5 * (_pair_sq_dist(Z) if exact else _self_sq_dist(Z))), sn


def _train_factor(
    X: np.ndarray, log_params: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float, np.ndarray | None]:
    """``(Z, Kf, sn, L)``: :func:`_train_cov` and the lower Cholesky factor L of Kf + sigma_n^2 I, or L None.

    Where that factorisation fails, Kf is built again from :func:`_pair_sq_dist` and factorised once more:
    near-duplicate rows far from the mean in units of l make the expansion's Kf indefinite by more than
    sigma_n^2, the differences' Kf only by rounding (see :class:`sarl_lib.gp_search.Bounds`); where the
    first factorisation succeeds, nothing changes.
    """
    Z, Kf, sn = _train_cov(X, log_params)
    L = _cholesky(_add_noise(Kf, sn))
    if L is None:
        Z, Kf, sn = _train_cov(X, log_params, exact=True)
        L = _cholesky(_add_noise(Kf, sn))
    return Z, Kf, sn, L


def lml_terms(log_params: np.ndarray, X: np.ndarray, y: np.ndarray):
    """LML value, gradient and the intermediates of its factorisation.

    ``log_params`` (D + 2,), ``X`` (n, D), ``y`` (n,), floats. None when K_y cannot be factorised (or a
    hyperparameter is not finite); otherwise :func:`hessian_from_terms` reuses the result. Returns
    ``(value, grad (D + 2,), Z (n, D), Kf (n, n), sn, Kinv (n, n), alpha (n,), M (n, n))`` with M = W .* Kf
    and W = alpha alpha' - K_y^-1 (see :func:`lml`).
    """
    if not np.all(np.isfinite(log_params)):
        return None
    Z, Kf, sn, L = _train_factor(X, log_params)
    if L is None:
        return None
    alpha = _cho_solve(L, y)
    value = -0.5 * float(y @ alpha) - float(np.log(np.diag(L)).sum()) - 0.5 * len(y) * _LOG_2PI
    Kinv = _inverse_from_cholesky(L)
    W = np.outer(alpha, alpha)
    W -= Kinv
    M = W * Kf
    grad = np.empty(log_params.shape)
    grad[:-2] = M.sum(1) @ (Z * Z) - np.einsum("id,id->d", Z, M @ Z)
    grad[-2] = M.sum()
    grad[-1] = sn * sn * np.trace(W)
    return value, grad, Z, Kf, sn, Kinv, alpha, M


def lml(log_params: np.ndarray, X: np.ndarray, y: np.ndarray) -> tuple[float, np.ndarray]:
    """Log marginal likelihood (thesis Eq. 4-6) and its gradient.

    The gradient is w.r.t. ``log_params``.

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
    value : float, ``-inf`` when K_y cannot be factorised (or a hyperparameter is not finite); finite at
        every point of the box of :meth:`sarl_lib.gp_search.Bounds.from_data` (within the n, D it states),
        since near-duplicate rows fall back on a K_y accurate to rounding (:func:`_train_factor`)
    grad : ndarray (D + 2,), zeros in that case
    """
    log_params, X, y = (np.asarray(a, dtype=float) for a in (log_params, X, y))
    terms = lml_terms(log_params, X, y)
    return (-np.inf, np.zeros(log_params.shape)) if terms is None else terms[:2]


class SqDiffs(NamedTuple):
    """Per-data-set arrays of :func:`hessian_from_terms`, with its scratch.

    What a search computes once per data set ``X (n, D)``:

    full : ndarray (D, n, n)   entry (d, i, j) = (x_id - x_jd)^2
    upper : ndarray (D, m)     the same for the m = n (n - 1) / 2 pairs i < j (the diagonal is 0)
    pairs : tuple of two ndarray (m,)   those pairs' (i, j)
    work : ndarray (2, D + 2, n, n)   scratch that every :func:`hessian_from_terms` call overwrites (so one
        SqDiffs serves one search at a time): allocating it per call costs more than the matrix products
        that fill it, as every new block is page-faulted in on first touch (docs/performance.md).
    """

    full: np.ndarray
    upper: np.ndarray
    pairs: tuple[np.ndarray, np.ndarray]
    work: np.ndarray


def sq_diffs(X: np.ndarray) -> SqDiffs:
    """The :class:`SqDiffs` of ``X (n, D)``."""
    Xt = np.asarray(X, float).T
    D, n = Xt.shape
    full = (Xt[:, :, None] - Xt[:, None, :]) ** 2
    pairs = np.triu_indices(n, 1)
    return SqDiffs(full, np.ascontiguousarray(full[:, pairs[0], pairs[1]]), pairs, np.empty((2, D + 2, n, n)))


def lml_hessian(
    log_params: np.ndarray, X: np.ndarray, y: np.ndarray, sq: SqDiffs | None = None
) -> tuple[float, np.ndarray, np.ndarray]:
    """:func:`lml`, its gradient and its exact Hessian.

    Derivatives w.r.t. ``log_params``; the Hessian is ``(D + 2, D + 2)``.

    ``sq`` are the :func:`sq_diffs` of X (computed here when not given). Returns
    ``(-inf, zeros, zeros)`` where :func:`lml` fails; see :func:`hessian_from_terms` for the formula.
    """
    log_params, X, y = (np.asarray(a, dtype=float) for a in (log_params, X, y))
    p = len(log_params)
    terms = lml_terms(log_params, X, y)
    if terms is None:
        return -np.inf, np.zeros(p), np.zeros((p, p))
    return terms[0], terms[1], hessian_from_terms(terms, log_params, sq_diffs(X) if sq is None else sq)


def hessian_from_terms(terms: tuple, log_params: np.ndarray, sq: SqDiffs) -> np.ndarray:
    """The exact LML Hessian ``(p, p)`` from one factorisation's terms.

    p = D + 2; ``terms`` are those of :func:`lml_terms`. Differentiating Eq. 5.9 of Rasmussen & Williams once
    more, with K_i = dK_y/d theta_i, A_i = K_y^-1 K_i and b_i = K_i alpha:

        d^2 log p / d theta_i d theta_j = 1/2 tr(W K_ij) - b_i' K_y^-1 b_j + 1/2 tr(A_i A_j),

    where K_ij = d^2 K_y / d theta_i d theta_j: for two log length scales Kf .* D_i .* D_j - 2 delta_ij
    Kf .* D_i (D_i = ``sq.full[i]`` / l_i^2, the squared scaled differences of feature i), 2 K_i with
    log sigma_f, 4 Kf for log sigma_f twice, 4 sigma_n^2 I for log sigma_n twice, 0 between log sigma_n
    and the others. The term 1/2 tr(A_i A_j) alone is the Fisher information of the hyperparameters
    (positive semidefinite). Every sum over pairs is one matrix product: A_i' = K_i K_y^-1 for all i at
    once, tr(A_i A_j) = <A_i', A_j>, and the K_ij sums are products of the D_i over the pairs i < j (all
    are symmetric with a zero diagonal); the factors 1 / l_i^2 of K_i and D_i are applied to the (p, p)
    results, so ``sq`` is used as it is.
    """
    _, grad, _, Kf, sn, Kinv, alpha, M = terms
    p, n = len(log_params), len(alpha)
    D = p - 2
    scale = np.ones(p)
    np.exp(-2.0 * log_params[:D], out=scale[:D])  # K_i = scale_i E_i, E_d = Kf .* sq[d]
    if sq.work.shape != (2, p, n, n):
        raise ValueError(
            f"sq is for D = {sq.work.shape[1] - 2}, n = {sq.work.shape[2]}; got D = {D}, n = {n}"
        )
    E, Et = sq.work  # each (p, n, n), overwritten
    np.multiply(Kf[None], sq.full, out=E[:D])
    np.multiply(Kf, 2.0, out=E[D])
    E[D + 1] = 0.0
    E[D + 1].flat[:: n + 1] = 2.0 * sn * sn
    np.matmul(E.reshape(p * n, n), Kinv, out=Et.reshape(p * n, n))  # A_i' / scale_i = E_i K_y^-1
    b = (E.reshape(p * n, n) @ alpha).reshape(p, n)  # b_i / scale_i
    np.copyto(E, Et.transpose(0, 2, 1))  # E is free again: it takes the transposes A_i / scale_i
    H = 0.5 * (Et.reshape(p, n * n) @ E.reshape(p, n * n).T) - (b @ Kinv) @ b.T
    H[:D, :D] += (sq.upper * M[sq.pairs][None, :]) @ sq.upper.T  # 1/2 sum over all pairs = sum over i < j
    H *= np.outer(scale, scale)
    H[:D, :D] -= 2.0 * np.diag(grad[:D])
    H[:D, D] += 2.0 * grad[:D]
    H[D, :D] += 2.0 * grad[:D]
    H[D, D] += 2.0 * grad[D]
    H[D + 1, D + 1] += 2.0 * grad[D + 1]
    return 0.5 * (H + H.T)


def _cho_solve(L: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``K^-1 b`` from the lower Cholesky factor ``L`` of K.

    LAPACK potrs; ``b`` is ``(n,)`` or ``(n, k)``.
    """
    x, info = lapack.dpotrs(L, b, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"potrs failed with info={info}")
    return x


def _inverse_from_cholesky(L: np.ndarray) -> np.ndarray:
    """``K^-1 (n, n)`` from the lower Cholesky factor ``L`` of K.

    LAPACK potri, symmetrised.
    """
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
        """The noise variance sigma_n^2 of a rating."""
        return float(np.exp(2.0 * self.log_params[-1]))

    @property
    def signal_var(self) -> float:
        """The prior variance sigma_f^2 of the latent f."""
        return float(np.exp(2.0 * self.log_params[-2]))


def posterior(X: np.ndarray, y: np.ndarray, log_params: np.ndarray) -> Posterior:
    """Posterior of the GP given data and hyperparameters.

    ``X (n, D)``, ``y (n,)``, ``log_params (D + 2,)``. Raises ``numpy.linalg.LinAlgError`` when K(X, X) +
    sigma_n^2 I is not numerically positive definite.
    """
    X, y, log_params = _as_data(X, y, log_params)
    _, _, _, L = _train_factor(X, log_params)
    if L is None:
        raise np.linalg.LinAlgError(f"K + sigma_n^2 I is not positive definite at log_params={log_params}")
    return Posterior(X, y, log_params, L, _cho_solve(L, y))


def _as_data(X, y, log_params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validated float copies of the data and hyperparameters.

    ``X (n, D)``, ``y (n,)``, ``log_params (D + 2,)``; ValueError on other shapes.
    """
    X, y, log_params = (np.asarray(a, dtype=float) for a in (X, y, log_params))
    if X.ndim != 2 or y.shape != (len(X),) or log_params.shape != (X.shape[1] + 2,):
        raise ValueError(
            f"expected X (n, D), y (n,), log_params (D+2,); got {X.shape}, {y.shape}, {log_params.shape}"
        )
    return X, y, log_params


def _half_solve(post: Posterior, A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``K(A, X)`` and ``V = L^-1 K(X, A)`` for test inputs A.

    ``A (a, D)``; returns ``(a, n)`` and ``(n, a)`` arrays.
    """
    KA = kernel(np.asarray(A, float), post.X, post.log_params)
    V = scipy.linalg.solve_triangular(post.chol, KA.T, lower=True, check_finite=False)
    return KA, V


def predict(post: Posterior, Xs: np.ndarray, noise: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean and standard deviation at ``Xs (m, D)``.

    Thesis Eqs. 4-3, 4-4.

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
    """Posterior covariance of the latent f between A and B (Eq. 4-4).

    ``A (a, D)``, ``B (b, D)``; returns ``(a, b)``.

    Sigma(A, B) = K(A, B) - K(A, X) K_y^-1 K(X, B); no noise term, also when A and B share points.
    """
    _, VA = _half_solve(post, A)
    _, VB = _half_solve(post, B)
    return kernel(np.asarray(A, float), np.asarray(B, float), post.log_params) - VA.T @ VB


def condition(post: Posterior, x: np.ndarray, y: float) -> Posterior:
    """Posterior after one more rating ``y`` at ``x (D,)``.

    Hyperparameters fixed, in O(n^2).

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
    """Posterior means at B after one hypothetical rating per candidate.

    Each candidate of C is added on its own, with its hypothetical rating(s).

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


def hyperparameter_names(dim: int) -> tuple[str, ...]:
    """Names of the entries of ``log_params (dim + 2,)``.

    As used in warnings and ``FitResult.at_bounds``.
    """
    return tuple(f"log_length_scale[{d}]" for d in range(dim)) + ("log_signal_std", "log_noise_std")
