"""A GP over ratings and comparisons: the Laplace posterior, its evidence and the evidence's gradient.

One latent f over the feature vectors (zero mean, the ARD squared-exponential kernel of :mod:`sarl_lib.gp`,
thesis Eq. 4-1) and two kinds of answers (Chu & Ghahramani 2005, "Preference learning with Gaussian
processes"):

* a rating y of x: Gaussian, y ~ N(f(x), sigma_n^2), as :mod:`sarl_lib.gp`;
* a comparison of a and b with d = f(a) - f(b) and s = sqrt(2) sigma_p (each item's judgement carries noise
  sigma_p), answered from d + s z, z ~ N(0, 1), with an "about equal" band of half width eps = kappa s:
  P(a) = Phi(d / s - kappa), P(b) = Phi(-d / s - kappa), P(tie) = Phi(kappa - d / s) - Phi(-kappa - d / s).
  With kappa = 0 (no tie was ever answered) this is Chu & Ghahramani's P(a > b) = Phi(d / s) exactly; the
  reward model sets kappa = :data:`TIE_BAND` once a tie is answered: Phi^-1(2/3), so that two items with
  equal f are answered a, b or tie with probability 1/3 each. eps scales with sigma_p, so the band adds no
  hyperparameter.

Every answer is a likelihood term of one linear functional u_j = (A f)_j of the latent at the items: a
rating's row of A picks f(x), a comparison's is e_a - e_b. The prior of u is N(0, K_u) with K_u = A K A', and
the likelihood factorises over u, so the Hessian W of the negative log likelihood is *diagonal in u* (in f it
is the sparse pairwise A' W A). The Laplace approximation is therefore Rasmussen & Williams' Algorithm 3.1
and 5.1 (GPML) with K replaced by K_u: Newton on u in the stable form with B = I + W^1/2 K_u W^1/2 (all
eigenvalues >= 1, since the probit and the band are log-concave, W >= 0), and the approximate log evidence

    log q = -1/2 a' u_hat + sum_j log p(y_j | u_hat_j) - sum log diag chol(B),    u_hat = K_u a,

whose gradient (:func:`evidence`) includes the implicit terms through d u_hat / d theta and the third
derivatives of the likelihood (GPML Eqs. 5.22-5.24, Sec. 5.5.1); for the likelihood's own hyperparameters
(sigma_n, sigma_p) the explicit terms are d log p / d theta and -1/2 sum_j Sigma_jj dW_jj / d theta with
Sigma = (K_u^-1 + W)^-1 = K_u - K_u W^1/2 B^-1 W^1/2 K_u, and d u_hat / d theta = Sigma d(grad log p)/d theta.
With ratings only the likelihood is Gaussian, the Laplace approximation exact and the evidence the LML of
:func:`sarl_lib.gp.lml` (to rounding). Probit terms are computed in log space (``scipy.special.log_ndtr``).

Hyperparameters: ``log_params (D + 3,)`` = [log l_1..l_D, log sigma_f, log sigma_n, log sigma_p].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.special import erfcx, log_ndtr, ndtri

from sarl_lib import gp

__all__ = [
    "ANSWER_CODES",
    "TIE_BAND",
    "Laplace",
    "PrefData",
    "answer_probabilities",
    "cov",
    "evidence",
    "hyperparameter_names",
    "laplace",
    "likelihood_terms",
    "pref_data",
    "predict",
]

#: kappa once a tie has been answered: P(tie | f(a) = f(b)) = 1/3 (module docstring).
TIE_BAND = float(ndtri(2.0 / 3.0))
#: Answer -> code of :class:`PrefData` (a rating row has code 2).
ANSWER_CODES = {"a": 1, "b": -1, "tie": 0}
RATING = 2
_LOG_SQRT_2PI = 0.5 * float(np.log(2.0 * np.pi))
#: Newton on u stops when the objective changes by less than NEWTON_TOL (relative; quadratic convergence
#: puts the next step at rounding level), after NEWTON_MAX steps, or when HALVINGS halvings of a step
#: cannot keep the objective from falling (by more than NEWTON_TOL: the mode at working precision).
NEWTON_TOL, NEWTON_MAX, HALVINGS = 1e-13, 100, 20


@dataclass(frozen=True)
class PrefData:
    """Answers as rows of functionals u = A f of the latent at the items.

    Attributes
    ----------
    X : ndarray (n, D)   items: the rated points, then every comparison's a, then every comparison's b
    A : ndarray (m, n)   one row per answer: e_i for a rating of item i, e_a - e_b for a comparison
    y : ndarray (m,)     the rating (NaN for a comparison)
    code : ndarray (m,)  2 for a rating, else :data:`ANSWER_CODES` of the comparison's answer
    band : float         kappa (module docstring), >= 0
    """

    X: np.ndarray
    A: np.ndarray
    y: np.ndarray
    code: np.ndarray
    band: float

    @property
    def is_rating(self) -> np.ndarray:
        return self.code == RATING


def pref_data(Xr, yr, Xa=None, Xb=None, answers=(), band: float = 0.0) -> PrefData:
    """:class:`PrefData` of ratings ``yr (r,)`` at ``Xr (r, D)`` and comparisons of ``Xa (c, D)`` with ``Xb``.

    ``answers`` are c codes (:data:`ANSWER_CODES` values) or answer strings. A tie needs ``band`` > 0.
    """
    Xr, yr = np.asarray(Xr, float), np.asarray(yr, float)
    D = Xr.shape[1]
    Xa = np.empty((0, D)) if Xa is None else np.asarray(Xa, float).reshape(-1, D)
    Xb = np.empty((0, D)) if Xb is None else np.asarray(Xb, float).reshape(-1, D)
    codes = np.array([ANSWER_CODES[c] if isinstance(c, str) else int(c) for c in answers], dtype=int)
    r, c = len(yr), len(Xa)
    if Xr.shape != (r, D) or Xb.shape != (c, D) or codes.shape != (c,) or not np.all(np.abs(codes) <= 1):
        raise ValueError(
            f"pref_data needs Xr (r, D), yr (r,), Xa, Xb (c, D), c answers; got {Xr.shape}, "
            f"{yr.shape}, {Xa.shape}, {Xb.shape}, {codes.shape}"
        )
    if np.any(codes == 0) and not band > 0:
        raise ValueError(f"a tie needs an 'about equal' band > 0; got band={band!r}")
    A = np.zeros((r + c, r + 2 * c))
    A[np.arange(r), np.arange(r)] = 1.0
    A[r + np.arange(c), r + np.arange(c)] = 1.0
    A[r + np.arange(c), r + c + np.arange(c)] = -1.0
    return PrefData(
        np.vstack([Xr, Xa, Xb]),
        A,
        np.r_[yr, np.full(c, np.nan)],
        np.r_[np.full(r, RATING), codes],
        float(band),
    )


def hyperparameter_names(dim: int) -> tuple[str, ...]:
    """Names of the entries of ``log_params (dim + 3,)``."""
    return gp.hyperparameter_names(dim) + ("log_comparison_std",)


# ----------------------------------------------------------------------------------------------------------
# Likelihood terms: log p, its first three derivatives in u, and their derivatives in log sigma_n / sigma_p
# ----------------------------------------------------------------------------------------------------------
def _band_limits(code: np.ndarray, band: float) -> tuple[np.ndarray, np.ndarray]:
    """Offsets (lower, upper) in t = d / s of a comparison's interval: P = Phi(t + upper) - Phi(t + lower)."""
    lower = np.where(code == 1, -np.inf, np.where(code == 0, -band, band))
    upper = np.where(code == 1, -band, np.where(code == 0, band, np.inf))
    return lower, upper


def _probit_terms(t: np.ndarray, code: np.ndarray, band: float) -> tuple[np.ndarray, ...]:
    """log P and its first three derivatives in t for comparisons coded ``code`` at ``t (c,)``.

    log P in log space: log_ndtr for the one-sided answers; for a tie, with t' = -|t| (P is even in t),
    log P = log_ndtr(t' + kappa) + log1p(-exp(log_ndtr(t' - kappa) - log_ndtr(t' + kappa))). With
    r(x) = phi(x) / P (0 at an infinite limit): P'/P = r(x1) - r(x0), P''/P = -x1 r(x1) + x0 r(x0),
    P'''/P = (x1^2 - 1) r(x1) - (x0^2 - 1) r(x0), x1 = t + upper, x0 = t + lower.
    """
    lower, upper = _band_limits(code, band)
    tt = -np.abs(t)
    with np.errstate(divide="ignore", invalid="ignore"):
        hi, lo = log_ndtr(tt + band), log_ndtr(tt - band)
        tie = hi + np.log1p(-np.exp(lo - hi))
    logp = np.where(code == 1, log_ndtr(t - band), np.where(code == -1, log_ndtr(-t - band), tie))
    x1, x0 = t + upper, t + lower

    def ratio(x):  # phi(x) / P, and x r(x), x^2 r(x); 0 at infinite limits
        fin = np.isfinite(x)
        xs = np.where(fin, x, 0.0)
        r = np.exp(np.where(fin, -0.5 * xs * xs - _LOG_SQRT_2PI - logp, -np.inf))
        return r, xs * r, xs * xs * r

    r1, xr1, xxr1 = ratio(x1)
    r0, xr0, xxr0 = ratio(x0)
    # one-sided answers: the inverse Mills ratio phi(x) / Phi(x) = sqrt(2 / pi) / erfcx(-x / sqrt 2), exact in
    # the far tail, where exp(log phi - log Phi) loses |x|^2 u of its precision
    one = code != 0
    if one.any():
        mills = np.sqrt(2.0 / np.pi) / erfcx(np.where(code == 1, -x1, x0) / np.sqrt(2.0))
        r1, r0 = (
            np.where(code == 1, mills, np.where(one, 0.0, r1)),
            np.where(code == -1, mills, np.where(one, 0.0, r0)),
        )
        x1f, x0f = np.where(code == 1, x1, 0.0), np.where(code == -1, x0, 0.0)
        xr1, xr0 = np.where(one, x1f * r1, xr1), np.where(one, x0f * r0, xr0)
        xxr1, xxr0 = np.where(one, x1f * x1f * r1, xxr1), np.where(one, x0f * x0f * r0, xxr0)
    p1, p2, p3 = r1 - r0, -xr1 + xr0, (xxr1 - r1) - (xxr0 - r0)
    g1 = p1
    g2 = p2 - p1 * p1
    g3 = p3 - 3.0 * p1 * p2 + 2.0 * p1**3
    return logp, g1, g2, g3


def likelihood_terms(u: np.ndarray, data: PrefData, log_params: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per-answer likelihood terms at ``u (m,)``.

    Returns ``(logp, g, W, d3, dlogp, dg, dW)``, each ``(m,)``: log p(y_j | u_j), its first derivative g, W =
    minus its second and d3 its third derivative in u_j, and the derivatives of log p, g and W in the one
    likelihood hyperparameter of the row (log sigma_n for a rating, log sigma_p for a comparison).
    """
    sn, sp = float(np.exp(log_params[-2])), float(np.exp(log_params[-1]))
    rate = data.is_rating
    out = [np.zeros(len(u)) for _ in range(7)]
    if rate.any():
        r = data.y[rate] - u[rate]
        v = sn * sn
        vals = (
            -0.5 * r * r / v - np.log(sn) - _LOG_SQRT_2PI,
            r / v,
            np.full(len(r), 1.0 / v),
            0.0 * r,
            r * r / v - 1.0,
            -2.0 * r / v,
            np.full(len(r), -2.0 / v),
        )
        for o, val in zip(out, vals):
            o[rate] = val
    comp = ~rate
    if comp.any():
        s = np.sqrt(2.0) * sp
        t = u[comp] / s
        logp, g1, g2, g3 = _probit_terms(t, data.code[comp], data.band)
        vals = (
            logp,
            g1 / s,
            -g2 / (s * s),
            g3 / s**3,
            -t * g1,
            -(t * g2 + g1) / s,
            (t * g3 + 2.0 * g2) / (s * s),
        )
        for o, val in zip(out, vals):
            o[comp] = val
    return tuple(out)


# ----------------------------------------------------------------------------------------------------------
# The Laplace approximation (GPML Alg. 3.1 on K_u)
# ----------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Laplace:
    """The Laplace approximation at fixed hyperparameters.

    Attributes
    ----------
    data : PrefData;  log_params : ndarray (D + 3,)
    Kf : ndarray (n, n) K(X, X) of the items;  Ku : ndarray (m, m) = A Kf A'
    a : ndarray (m,)  K_u^-1 u_hat in the stable form (= grad log p at the mode);  u : ndarray (m,) u_hat
    sW : ndarray (m,) W^1/2 at the mode;  L : ndarray (m, m) lower Cholesky factor of B
    terms : the :func:`likelihood_terms` at the mode;  value : float, the approximate log evidence log q
    n_newton : Newton steps taken
    """

    data: PrefData
    log_params: np.ndarray
    Kf: np.ndarray
    Ku: np.ndarray
    a: np.ndarray
    u: np.ndarray
    sW: np.ndarray
    L: np.ndarray
    terms: tuple
    value: float
    n_newton: int

    def R(self) -> np.ndarray:
        """W^1/2 B^-1 W^1/2 ``(m, m)`` (= (K_u + W^-1)^-1)."""
        return self.sW[:, None] * scipy.linalg.cho_solve((self.L, True), np.diag(self.sW))


def _psi(a: np.ndarray, Ku: np.ndarray, data: PrefData, lp: np.ndarray) -> tuple[float, np.ndarray, tuple]:
    u = Ku @ a
    terms = likelihood_terms(u, data, lp)
    return -0.5 * float(a @ u) + float(terms[0].sum()), u, terms


def laplace(data: PrefData, log_params: np.ndarray, a0: np.ndarray | None = None) -> Laplace:
    """The Laplace mode by Newton's method (GPML Alg. 3.1 with K_u), from ``a0`` (default 0).

    Each step: b = W u + g, a' = b - W^1/2 B^-1 W^1/2 K_u b, halved until
    Psi(a) = -1/2 a' K_u a + log p(K_u a) does not decrease (Psi is concave: the likelihood is
    log-concave). Raises ``numpy.linalg.LinAlgError`` when the log evidence is not finite.
    """
    lp = np.asarray(log_params, float)
    _, Kf, _ = gp._train_cov(data.X, lp[:-1])
    Ku = data.A @ Kf @ data.A.T
    a = np.zeros(len(data.y)) if a0 is None else np.array(a0, float)
    psi, u, terms = _psi(a, Ku, data, lp)
    n = 0
    while n < NEWTON_MAX:
        n += 1
        W = terms[2]
        sW = np.sqrt(np.maximum(W, 0.0))
        L = _chol_B(Ku, sW)
        b = W * u + terms[1]
        a_new = b - sW * scipy.linalg.cho_solve((L, True), sW * (Ku @ b))
        step, tol = a_new - a, NEWTON_TOL * max(1.0, abs(psi))
        for _ in range(HALVINGS):
            psi_new, u_new, terms_new = _psi(a + step, Ku, data, lp)
            if np.isfinite(psi_new) and psi_new >= psi - tol:
                break
            step *= 0.5
        else:
            break  # no step gains at working precision: a is the mode
        converged = abs(psi_new - psi) <= tol
        a, psi, u, terms = a + step, psi_new, u_new, terms_new
        if converged:
            break
    sW = np.sqrt(np.maximum(terms[2], 0.0))
    L = _chol_B(Ku, sW)
    value = psi - float(np.log(np.diag(L)).sum())
    if not np.isfinite(value):
        raise np.linalg.LinAlgError(f"Laplace evidence not finite at log_params={lp}")
    return Laplace(data, lp, Kf, Ku, a, u, sW, L, terms, value, n)


def _chol_B(Ku: np.ndarray, sW: np.ndarray) -> np.ndarray:
    B = sW[:, None] * Ku * sW[None, :]
    B.flat[:: len(B) + 1] += 1.0
    return scipy.linalg.cholesky(B, lower=True, check_finite=False)


def evidence(
    log_params: np.ndarray, data: PrefData, a0: np.ndarray | None = None
) -> tuple[float, np.ndarray, Laplace]:
    """Approximate log evidence log q, its exact gradient ``(D + 3,)`` and the Laplace state.

    GPML Alg. 5.1 on K_u: with R = W^1/2 B^-1 W^1/2, Sigma = K_u - K_u R K_u and s2 = 1/2 diag(Sigma) d3, a
    kernel hyperparameter's derivative is 1/2 tr((a a' - R) dK_u) + s2' (I - K_u R) dK_u a, summed over the
    items as 1/2 tr(M_f dK) with M_f = A'(a a' - R) A + p q' + q p' (p = A'(I - R K_u) s2, q = A' a), in the
    closed forms of :func:`sarl_lib.gp.lml_terms`; a likelihood hyperparameter's is
    sum_j (dlogp_j - 1/2 Sigma_jj dW_j) + s2' Sigma dg over its rows.
    """
    lp = np.asarray(log_params, float)
    st = laplace(data, lp, a0)
    A, Ku, a = data.A, st.Ku, st.a
    R = st.R()
    C = scipy.linalg.solve_triangular(st.L, st.sW[:, None] * Ku, lower=True, check_finite=False)
    diag_sigma = np.diag(Ku) - np.einsum("ij,ij->j", C, C)
    _, _, _, d3, dlogp, dg, dW = st.terms
    s2 = 0.5 * diag_sigma * d3
    v = s2 - R @ (Ku @ s2)
    p, q = A.T @ v, A.T @ a
    Mf = A.T @ (np.outer(a, a) - R) @ A + np.outer(p, q) + np.outer(q, p)
    ls = np.exp(lp[:-3])
    Z = (data.X - data.X.mean(axis=0)) / ls
    M = Mf * st.Kf
    grad = np.empty(len(lp))
    grad[:-3] = M.sum(1) @ (Z * Z) - np.einsum("id,id->d", Z, M @ Z)
    grad[-3] = M.sum()
    for k, rows in ((-2, data.is_rating), (-1, ~data.is_rating)):
        dgk = np.where(rows, dg, 0.0)
        sigma_dg = Ku @ dgk - Ku @ (R @ (Ku @ dgk))
        grad[k] = float(np.sum((dlogp - 0.5 * diag_sigma * dW)[rows]) + s2 @ sigma_dg)
    return st.value, grad, st


# ----------------------------------------------------------------------------------------------------------
# Prediction and the latent posterior's covariance
# ----------------------------------------------------------------------------------------------------------
def _cross(st: Laplace, Xs: np.ndarray) -> np.ndarray:
    """Cov(u, f(Xs)) under the prior: A K(X, Xs) ``(m, s)``."""
    return st.data.A @ gp.kernel(st.data.X, np.asarray(Xs, float), st.log_params[:-1])


def predict(st: Laplace, Xs: np.ndarray, noise: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Laplace posterior mean and std of f at ``Xs (s, D)`` (+ sigma_n^2 in the variance if ``noise``).

    mean = K(Xs, X) A' a; var = sigma_f^2 - k_u' R k_u with k_u = A K(X, Xs) (GPML Eqs. 3.21, 3.24).
    """
    ku = _cross(st, Xs)
    V = scipy.linalg.solve_triangular(st.L, st.sW[:, None] * ku, lower=True, check_finite=False)
    sf2, sn2 = np.exp(2.0 * st.log_params[-3]), np.exp(2.0 * st.log_params[-2])
    var = sf2 - np.einsum("ij,ij->j", V, V) + (sn2 if noise else 0.0)
    return ku.T @ st.a, np.sqrt(np.maximum(var, 0.0))


def cov(st: Laplace, P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Laplace posterior covariance of the latent between ``P (p, D)`` and ``Q (q, D)`` (no noise term)."""
    kp, kq = _cross(st, P), _cross(st, Q)
    Vp = scipy.linalg.solve_triangular(st.L, st.sW[:, None] * kp, lower=True, check_finite=False)
    Vq = scipy.linalg.solve_triangular(st.L, st.sW[:, None] * kq, lower=True, check_finite=False)
    return gp.kernel(np.asarray(P, float), np.asarray(Q, float), st.log_params[:-1]) - Vp.T @ Vq


def answer_probabilities(mu: np.ndarray, var: np.ndarray, sp: float, band: float) -> np.ndarray:
    """Predicted P("a"), P("b"), P("tie") ``(..., 3)`` of comparisons whose d = f(a) - f(b) ~ N(mu, var).

    Integrating the probit over the Gaussian: P(a) = Phi((mu - eps) / sqrt(s^2 + var)), P(b) =
    Phi((-mu - eps) / sqrt(s^2 + var)), P(tie) the rest (eps = kappa s, s = sqrt(2) sigma_p).
    """
    s = np.sqrt(2.0) * sp
    scale = np.sqrt(s * s + np.asarray(var, float))
    pa = np.exp(log_ndtr((mu - band * s) / scale))
    pb = np.exp(log_ndtr((-mu - band * s) / scale))
    tie = np.maximum(1.0 - pa - pb, 0.0) if band > 0 else np.zeros(np.shape(pa))
    return np.stack([pa, pb, tie], axis=-1)


def hypothetical_means(st: Laplace, C: np.ndarray, y_c: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Means at ``B (b, D)`` after one hypothetical rating per candidate of ``C (c, D)``, ``y_c (c, s)``.

    A Gaussian rating updates the Gaussian (Laplace) posterior exactly: m'(b) = m(b) + Sigma(b, c) (y_c -
    m(c)) / (Sigma(c, c) + sigma_n^2), as :func:`sarl_lib.gp.hypothetical_means`. Returns ``(c, s, b)``.
    """
    C, B, y_c = (np.asarray(v, float) for v in (C, B, y_c))
    m_c, std_c = predict(st, C, noise=True)
    m_b = predict(st, B, noise=False)[0]
    sigma_cb = cov(st, C, B)
    gain = (y_c.reshape(len(C), -1) - m_c[:, None]) / (std_c * std_c)[:, None]
    return m_b[None, None, :] + gain[:, :, None] * sigma_cb[:, None, :]


def _one_term_mode(mu: np.ndarray, var: np.ndarray, code: int, s: float, band: float) -> np.ndarray:
    """argmax_d of psi(d) = -(d - mu)^2 / (2 var) + log P(answer ``code`` | d), per entry.

    psi is concave, so its derivative psi'(d) = -(d - mu) / var + g(d) falls monotonically and its root
    lies between mu and mu + var g(mu) (g = d log P / dd is non-increasing). Newton's step is taken inside
    that bracket and bisection otherwise (a probit much narrower than the prior makes plain Newton
    oscillate across its edge); the bracket shrinks by the sign of psi' at every step.
    """
    codes = np.full(mu.shape, code)

    def slope(x):
        _, g1, g2, _ = _probit_terms(x / s, codes, band)
        return -(x - mu) / var + g1 / s, -1.0 / var + g2 / (s * s)

    edge = mu + var * slope(mu)[0]
    lo, hi = np.minimum(mu, edge), np.maximum(mu, edge)
    d = mu.copy()
    for _ in range(NEWTON_MAX):
        f1, f2 = slope(d)
        lo, hi = np.where(f1 > 0, d, lo), np.where(f1 > 0, hi, d)
        newton = d - f1 / f2
        inside = (newton >= lo) & (newton <= hi)
        d_new = np.where(inside, newton, 0.5 * (lo + hi))
        done = float(np.max(np.abs(d_new - d) / (np.sqrt(var) + s))) <= 1e-12
        d = d_new
        if done:
            break
    return d


def comparison_update(
    mean: np.ndarray, S: np.ndarray, sp: float, band: float
) -> tuple[np.ndarray, np.ndarray]:
    """Posterior means at K items after each answer to each pair of them, and the answers' probabilities.

    ``mean (K,)`` and ``S (K, K)`` are the current posterior of the latent at the items, ``sp`` sigma_p and
    ``band`` kappa. For the pair (i, j) (``numpy.triu_indices(K, 1)`` order) d = f_i - f_j ~ N(mu, v); the
    Laplace update of one more probit term finds the mode d* of N(d; mu, v) p(answer | d) (1-D Newton) and
    moves the means by the Gaussian regression on d: m' = m + Cov(f, d) (d* - mu) / v. This is a full
    Laplace step for the new term with the current posterior as its prior (the old terms' curvature held
    at the current mode), not a refit of the whole mode; tests/test_pref_gp.py bounds its error against the
    full refit. A tie has probability 0 without a band; its means are then the current ones.

    Returns ``(P, 3, K)`` means and ``(P, 3)`` probabilities, answers in the order "a", "b", "tie".
    """
    i, j = np.triu_indices(len(mean), 1)
    mu = mean[i] - mean[j]
    var = np.maximum(S[i, i] + S[j, j] - 2.0 * S[i, j], 1e-300)
    cov_fd = (S[:, i] - S[:, j]).T  # (P, K)
    s = np.sqrt(2.0) * sp
    probs = answer_probabilities(mu, var, sp, band)
    means = np.repeat(np.broadcast_to(mean, (len(mu), len(mean)))[:, None, :], 3, axis=1).copy()
    for k, code in enumerate((1, -1, 0)):
        if code == 0 and not band > 0:
            continue
        shift = (_one_term_mode(mu, var, code, s, band) - mu) / var
        means[:, k] += shift[:, None] * cov_fd
    return means, probs
