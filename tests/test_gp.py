"""Tests of sarl_lib.gp: posterior and likelihood against scikit-learn and finite differences, rank-one
conditioning against refits.

Tolerances are stated where they are used. The data are small, fixed and random.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from sarl_lib import gp, gp_search


def _problem(D: int, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Segment-mean-like features ~U(0, 0.6) and ratings that depend on two of them, noise 0.004."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(0.0, 0.6, (n, D))
    j = min(D // 2 + 1, D - 1)
    y = -((X[:, min(1, D - 1)] - 0.3) ** 2 + (X[:, j] - 0.6) ** 2) + 0.004 * rng.standard_normal(n)
    return X, y


def _random_log_params(D: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.r_[np.log(rng.uniform(0.2, 1.0, D)), np.log(0.05), np.log(0.01)]


def _sklearn(X, y, log_params) -> GaussianProcessRegressor:
    """scikit-learn's GP with the same fixed kernel: sigma_f^2 * RBF(l) + White(sigma_n^2), no optimiser."""
    ls, sf, sn = np.exp(log_params[:-2]), np.exp(log_params[-2]), np.exp(log_params[-1])
    kernel = (ConstantKernel(sf**2, "fixed") * RBF(ls, "fixed")) + WhiteKernel(sn**2, "fixed")
    return GaussianProcessRegressor(kernel, alpha=0.0, optimizer=None, normalize_y=False).fit(X, y)


# --------------------------------------------------------------------------------------------------------
# posterior and likelihood
# --------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("D", [2, 8])
def test_posterior_and_lml_match_sklearn(D):
    """Mean, std (with and without noise), latent covariance and LML equal sklearn's to 1e-8 relative."""
    X, y = _problem(D, 30, seed=D)
    Xs = np.random.default_rng(1).uniform(0.0, 0.6, (12, D))
    lp = _random_log_params(D, seed=D)
    ref = _sklearn(X, y, lp)
    post = gp.posterior(X, y, lp)
    mean, std = gp.predict(post, Xs, noise=True)
    ref_mean, ref_std = ref.predict(Xs, return_std=True)
    _, ref_cov = ref.predict(Xs, return_cov=True)
    latent = ref_cov - np.exp(2 * lp[-1]) * np.eye(
        len(Xs)
    )  # sklearn's test covariance includes the white noise
    np.testing.assert_allclose(mean, ref_mean, rtol=1e-8, atol=1e-8 * np.abs(ref_mean).max())
    np.testing.assert_allclose(std, ref_std, rtol=1e-8)
    np.testing.assert_allclose(gp.predict(post, Xs, noise=False)[1], np.sqrt(np.diag(latent)), rtol=1e-8)
    np.testing.assert_allclose(gp.cov(post, Xs, Xs), latent, rtol=1e-8, atol=1e-8 * np.abs(latent).max())
    assert gp.lml(lp, X, y)[0] == pytest.approx(ref.log_marginal_likelihood_value_, rel=1e-8)


def test_lml_gradient_matches_sklearn_and_finite_differences():
    """Analytic gradient = sklearn's (1e-8 relative) and = central differences (step 1e-6, 1e-6 of max|g|)."""
    X, y = _problem(5, 25, seed=3)
    for seed in range(3):
        lp = _random_log_params(5, seed)
        value, grad = gp.lml(lp, X, y)
        ref_val, ref_grad = _sklearn_free_lml(X, y, lp)
        assert value == pytest.approx(ref_val, rel=1e-8)
        np.testing.assert_allclose(grad, ref_grad, rtol=1e-8, atol=1e-8 * np.abs(ref_grad).max())
        h = 1e-6
        fd = np.array(
            [(gp.lml(lp + h * e, X, y)[0] - gp.lml(lp - h * e, X, y)[0]) / (2 * h) for e in np.eye(len(lp))]
        )
        np.testing.assert_allclose(grad, fd, rtol=0, atol=1e-6 * np.abs(grad).max())


def _sklearn_free_lml(X, y, lp):
    """sklearn's LML and gradient with the hyperparameters free, converted to our parameterisation:
    sklearn's theta is [log sf^2, log l_1..D, log sn^2], and d/dlog s = 2 d/dlog s^2 for the variances."""
    ls, sf, sn = np.exp(lp[:-2]), np.exp(lp[-2]), np.exp(lp[-1])
    kernel = ConstantKernel(sf**2) * RBF(ls) + WhiteKernel(sn**2)
    model = GaussianProcessRegressor(kernel, alpha=0.0, optimizer=None).fit(X, y)
    value, g = model.log_marginal_likelihood(model.kernel_.theta, eval_gradient=True)
    return value, np.r_[g[1:-1], 2.0 * g[0], 2.0 * g[-1]]


def test_failed_factorisation_gives_minus_inf_and_zero_gradient():
    """Duplicated inputs with negligible noise: K_y is singular, lml is -inf with a zero gradient."""
    X = np.array([[0.1, 0.2], [0.1, 0.2], [0.4, 0.5]])
    lp = np.array([0.0, 0.0, 0.0, -40.0])
    value, grad = gp.lml(lp, X, np.array([1.0, 2.0, 3.0]))
    assert value == -np.inf
    assert np.array_equal(grad, np.zeros(4))
    assert gp.lml(np.array([0.0, np.nan, 0.0, -1.0]), X, np.ones(3))[0] == -np.inf
    with pytest.raises(np.linalg.LinAlgError):
        gp.posterior(X, np.array([1.0, 2.0, 3.0]), lp)


def test_predict_noise_adds_the_noise_variance_and_posterior_is_read_only():
    X, y = _problem(3, 15, seed=4)
    lp = _random_log_params(3, 4)
    post = gp.posterior(X, y, lp)
    Xs = X[:5] + 0.01
    _, s_noise = gp.predict(post, Xs, noise=True)
    _, s_latent = gp.predict(post, Xs, noise=False)
    np.testing.assert_allclose(s_noise**2, s_latent**2 + np.exp(2 * lp[-1]), rtol=1e-12)
    with pytest.raises(ValueError):
        post.alpha[0] = 1.0


def test_condition_equals_refit():
    """Three rank-one extensions in a row equal a fresh posterior on the extended data (1e-10 relative)."""
    X, y = _problem(4, 20, seed=5)
    lp = _random_log_params(4, 5)
    new_X, new_y = _problem(4, 3, seed=6)
    post = gp.posterior(X, y, lp)
    for x1, y1 in zip(new_X, new_y):
        post = gp.condition(post, x1, y1)
    ref = gp.posterior(np.vstack([X, new_X]), np.r_[y, new_y], lp)
    Xs = np.random.default_rng(7).uniform(0, 0.6, (9, 4))
    np.testing.assert_allclose(post.chol, ref.chol, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(post.alpha, ref.alpha, rtol=1e-10, atol=1e-10 * np.abs(ref.alpha).max())
    for noise in (True, False):
        for a, b in zip(gp.predict(post, Xs, noise), gp.predict(ref, Xs, noise)):
            np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)


def test_hypothetical_means_equal_condition_then_predict():
    """The closed form equals condition, then predict.

    m'(B) = m(B) + Sigma(B,c)(y_c - m(c)) / (Sigma(c,c) + sn^2).
    """
    X, y = _problem(4, 20, seed=8)
    post = gp.posterior(X, y, _random_log_params(4, 8))
    C, _ = _problem(4, 5, seed=9)
    B, _ = _problem(4, 7, seed=10)
    m_c, s_c = gp.predict(post, C)
    y_c = np.stack([m_c + s_c, m_c - s_c], axis=1)  # the EPD sigma points
    out = gp.hypothetical_means(post, C, y_c, B)
    assert out.shape == (5, 2, 7)
    for i in range(5):
        for k in range(2):
            ref = gp.predict(gp.condition(post, C[i], y_c[i, k]), B)[0]
            np.testing.assert_allclose(out[i, k], ref, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(gp.hypothetical_means(post, C, y_c[:, 0], B), out[:, 0], rtol=1e-14)
    with pytest.raises(ValueError, match="y_c"):
        gp.hypothetical_means(post, C, y_c[:3], B)


def test_lml_hessian_matches_finite_differences_of_the_gradient():
    """Exact Hessian against central differences of the analytic gradient (step 1e-5; 1e-7 relative to
    the largest entry) and symmetric; value and gradient equal lml's exactly."""
    rng = np.random.default_rng(3)
    for D, n in [(1, 8), (4, 30), (16, 20)]:
        X = rng.uniform(0.0, 0.6, (n, D))
        y = np.sin(5 * X[:, 0]) + 0.05 * rng.standard_normal(n)
        lp = np.r_[np.log(rng.uniform(0.1, 1.0, D)), np.log(0.5), np.log(0.1)]
        value, grad, H = gp.lml_hessian(lp, X, y)
        assert value == gp.lml(lp, X, y)[0]
        np.testing.assert_array_equal(grad, gp.lml(lp, X, y)[1])
        h = 1e-5
        fd = np.array(
            [(gp.lml(lp + h * e, X, y)[1] - gp.lml(lp - h * e, X, y)[1]) / (2 * h) for e in np.eye(D + 2)]
        )
        np.testing.assert_allclose(H, fd, atol=1e-7 * np.abs(H).max())
        np.testing.assert_array_equal(H, H.T)


def test_hessian_scratch_reuse_changes_no_bit_and_a_mismatched_scratch_is_refused():
    """One SqDiffs serves a whole search: its scratch is overwritten by every Hessian, so a Hessian after
    others at other points (and data sizes) must equal, bit for bit, one computed with a fresh SqDiffs;
    a SqDiffs of other data (D or n) is a ValueError, not a silently wrong Hessian."""
    rng = np.random.default_rng(11)
    X, y = _problem(6, 25, 4)
    shared = gp.sq_diffs(X)
    points = [_random_log_params(6, s) + rng.normal(0.0, 0.3, 8) for s in range(5)]
    for lp in points + points[::-1]:
        terms = gp.lml_terms(lp, X, y)
        np.testing.assert_array_equal(
            gp.hessian_from_terms(terms, lp, shared), gp.hessian_from_terms(terms, lp, gp.sq_diffs(X))
        )
    with pytest.raises(ValueError, match="sq is for D = 6, n = 25"):
        gp.hessian_from_terms(gp.lml_terms(points[0][:7], X[:, :5], y), points[0][:7], shared)
    with pytest.raises(ValueError, match="sq is for D = 6, n = 25"):
        gp.hessian_from_terms(gp.lml_terms(points[0], X[:20], y[:20]), points[0], shared)


def test_posterior_factorises_wherever_lml_does_at_the_box_corners():
    """Near-duplicate inputs (pairs 1e-10 .. 1e-8 apart) at every corner of the default box (shortest or
    longest length scales, signal and noise at either end): the posterior factorises exactly where the
    likelihood does, and, as the Bounds docstring promises, everywhere (576 corners). Built through
    gp.kernel(X, X) instead of the likelihood's distances, 20 of these matrices were not positive definite."""
    agree = ok = 0
    for seed, eps in itertools.product(range(3), (1e-10, 1e-8)):
        rng = np.random.default_rng(seed)
        base = rng.uniform(0.0, 0.6, (10, 4))
        X = np.vstack([base, base[:6] + eps * rng.standard_normal((6, 4))])
        y = np.sin(4 * X[:, 0]) + 0.01 * rng.standard_normal(len(X))
        b = gp_search.Bounds.from_data(X, y)
        for corner in itertools.product(*zip(b.lower, b.upper)):
            lp = np.array(corner)
            finite = np.isfinite(gp.lml(lp, X, y)[0])
            try:
                gp.posterior(X, y, lp)
                factorised = True
            except np.linalg.LinAlgError:
                factorised = False
            agree += finite == factorised
            ok += finite and factorised
    assert agree == ok == 6 * 2**6
