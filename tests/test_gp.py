"""Tests of sarl_lib.gp: posterior and likelihood against scikit-learn and finite differences, rank-one
conditioning against refits, and the bounded ML-II search against scipy's L-BFGS-B.

Tolerances are stated where they are used. The data are small, fixed and random.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from sarl_lib import gp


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
    latent = ref_cov - np.exp(2 * lp[-1]) * np.eye(len(Xs))  # sklearn's test covariance includes the white noise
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
        fd = np.array([(gp.lml(lp + h * e, X, y)[0] - gp.lml(lp - h * e, X, y)[0]) / (2 * h)
                       for e in np.eye(len(lp))])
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
    """The closed form m'(B) = m(B) + Sigma(B,c)(y_c - m(c)) / (Sigma(c,c) + sn^2) equals condition+predict."""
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


# --------------------------------------------------------------------------------------------------------
# initial values and bounds
# --------------------------------------------------------------------------------------------------------
def test_initial_values_follow_the_original_rule():
    """l_d = std (N-1) of feature d, sigma_f = std(y), sigma_n = sigma_f / 10 (facts §6.3)."""
    X, y = _problem(3, 12, seed=11)
    lp = gp.initial_log_params(X, y)
    np.testing.assert_allclose(np.exp(lp), np.r_[X.std(0, ddof=1), y.std(ddof=1), y.std(ddof=1) / 10], rtol=1e-12)
    zero = gp.initial_log_params(X, np.zeros(12))  # segments without an objective: sigma_f = mean l
    assert np.exp(zero[-2]) == pytest.approx(X.std(0, ddof=1).mean(), rel=1e-12)
    assert np.exp(zero[-1]) == pytest.approx(np.exp(zero[-2]) / 10, rel=1e-12)


def test_bounds_are_scaled_to_the_data_and_handle_zero_ratings():
    X, y = _problem(3, 12, seed=12)
    b = gp.Bounds.from_data(X, y)
    sx, sy = np.log(X.std(0, ddof=1)), np.log(y.std(ddof=1))
    np.testing.assert_allclose(b.lower, np.r_[sx + np.log(1e-2), sy + np.log(1e-3), sy + np.log(1e-4)])
    np.testing.assert_allclose(b.upper, np.r_[sx + np.log(1e2), sy + np.log(1e2), sy + np.log(2.0)])
    assert np.all(b.lower < gp.initial_log_params(X, y)) and np.all(gp.initial_log_params(X, y) < b.upper)
    bz = gp.Bounds.from_data(X, np.zeros(12))
    assert np.all(np.isfinite(bz.lower)) and np.all(np.isfinite(bz.upper))
    assert np.all(bz.lower < gp.initial_log_params(X, np.zeros(12)))
    with pytest.raises(ValueError, match="lower < upper"):
        gp.Bounds(np.zeros(3), np.r_[1.0, 0.0, 1.0])


# --------------------------------------------------------------------------------------------------------
# the bounded search
# --------------------------------------------------------------------------------------------------------
def _fit_quiet(X, y, method, *, rng=None, n_restarts=0, callback=None):
    """gp.fit with the bound warnings silenced (tests that check them use gp.fit directly)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gp.HyperparameterBoundWarning)
        return gp.fit(X, y, rng=np.random.default_rng(0) if rng is None else rng, method=method,
                      n_restarts=n_restarts, callback=callback)


def _polish_gain(X, y, x, bounds):
    """How much L-BFGS-B still gains from ``x``: ~0 when ``x`` is a (constrained) local optimum."""
    fun = gp._Objective(X, y, None)
    x2, f2, _ = gp._lbfgsb(fun, x, bounds, 200)
    return -f2 - gp.lml(x, X, y)[0]


@pytest.mark.parametrize("D,n,seed", [(2, 30, 0), (4, 40, 1), (8, 60, 2), (8, 60, 4), (16, 60, 0), (16, 60, 3)])
def test_search_stays_in_bounds_and_reaches_the_lbfgsb_optimum(D, n, seed):
    """Every evaluated point of both methods lies in the box; from the same start the trust region ends at
    least as high as L-BFGS-B (LML within 1e-4), and at a point L-BFGS-B cannot improve by 1e-4.

    Both methods often end in different local optima on these multimodal likelihoods (ARD switches a
    relevant feature off in one of them); the trust region's is then the higher one, so the comparison is
    one-sided, and the polish check shows that the trust region did converge.
    """
    X, y = _problem(D, n, seed)
    bounds = gp.Bounds.from_data(X, y)
    seen = {m: [] for m in gp.METHODS}
    res = {m: _fit_quiet(X, y, m, callback=seen[m].append) for m in gp.METHODS}
    for m in gp.METHODS:
        pts = np.array(seen[m])
        assert len(pts) == res[m].n_evals
        assert np.all(pts >= bounds.lower) and np.all(pts <= bounds.upper), m
    ours, ref = res["trust-region-cvxpy"], res["lbfgsb"]
    assert ours.lml >= ref.lml - 1e-4
    assert _polish_gain(X, y, ours.log_params, bounds) < 1e-4
    assert ours.method == "trust-region-cvxpy" and ours.solver == "CLARABEL"
    assert ours.n_evals - 1 <= ours.n_qp_solves <= ours.n_evals  # one QP per step, one lml per step
    assert ref.n_qp_solves == 0 and ref.solver is None


def test_search_reaches_the_same_optimum_when_both_share_a_basin():
    """On problems where both methods end in the same basin, their LMLs agree to 1e-4."""
    for D, n, seed in [(2, 30, 1), (4, 40, 0), (8, 60, 4), (16, 60, 1)]:
        X, y = _problem(D, n, seed)
        ours, ref = (_fit_quiet(X, y, m) for m in gp.METHODS)
        assert ours.lml == pytest.approx(ref.lml, abs=1e-4)


def test_bound_warning_names_the_hyperparameter():
    """An irrelevant feature's length-scale ends on the upper bound; the warning and the result name it."""
    rng = np.random.default_rng(13)
    X = rng.uniform(0, 0.6, (40, 2))
    y = np.sin(6 * X[:, 0]) + 0.01 * rng.standard_normal(40)  # feature 1 is irrelevant
    for method in gp.METHODS:
        with pytest.warns(gp.HyperparameterBoundWarning, match=r"log_length_scale\[1\]"):
            res = gp.fit(X, y, rng=rng, method=method)
        assert "log_length_scale[1]" in res.at_bounds and "log_length_scale[0]" not in res.at_bounds


def test_all_zero_ratings_end_on_the_signal_and_noise_floors():
    """std(y) = 0 (segments without an objective): finite fit, signal and noise on their lower bounds."""
    X = np.random.default_rng(14).uniform(0, 0.6, (8, 2))
    for method in gp.METHODS:
        with pytest.warns(gp.HyperparameterBoundWarning, match="log_noise_std"):
            res = gp.fit(X, np.zeros(8), rng=np.random.default_rng(0), method=method)
        assert np.isfinite(res.lml)
        assert {"log_signal_std", "log_noise_std"} <= set(res.at_bounds)


def test_no_warning_for_an_interior_optimum():
    X, y = _problem(2, 30, seed=0)
    res = _fit_quiet(X, y, "trust-region-cvxpy")
    wide = gp.Bounds(res.log_params - 3.0, res.log_params + 3.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", gp.HyperparameterBoundWarning)
        again = gp.fit(X, y, rng=np.random.default_rng(0), bounds=wide)
    assert again.at_bounds == ()


def test_restarts_come_from_the_rng_and_are_reproducible():
    X, y = _problem(4, 30, seed=15)
    single = _fit_quiet(X, y, "trust-region-cvxpy")
    runs = [_fit_quiet(X, y, "trust-region-cvxpy", n_restarts=2, rng=np.random.default_rng(5)) for _ in range(2)]
    np.testing.assert_array_equal(runs[0].log_params, runs[1].log_params)
    assert runs[0].lml >= single.lml - 1e-9  # the data-driven start is one of the starts
    assert runs[0].n_evals > single.n_evals
    rng = np.random.default_rng(5)
    state = rng.bit_generator.state
    _fit_quiet(X, y, "lbfgsb", rng=rng, n_restarts=0)
    assert rng.bit_generator.state == state  # no restarts, no draws


def test_invalid_options_raise_value_error():
    X, y = _problem(2, 10, seed=16)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError) as err:
        gp.fit(X, y, rng=rng, method="newton")
    assert all(word in str(err.value) for word in ("'newton'", "'trust-region-cvxpy'", "'lbfgsb'"))
    with pytest.raises(ValueError, match="n_restarts"):
        gp.fit(X, y, rng=rng, n_restarts=-1)
    with pytest.raises(ValueError, match="max_iter"):
        gp.fit(X, y, rng=rng, max_iter=0)
    with pytest.raises(ValueError, match="bounds"):
        gp.fit(X, y, rng=rng, bounds=gp.Bounds(np.zeros(3), np.ones(3)))


# --------------------------------------------------------------------------------------------------------
# the pieces of the trust region
# --------------------------------------------------------------------------------------------------------
def test_compiled_qp_equals_a_fresh_cvxpy_solve():
    """The re-solve through the compiled data gives the QP's minimiser (vs a fresh cvxpy solve, 1e-5)."""
    import cvxpy as cp

    rng = np.random.default_rng(17)
    n = 6
    qp = gp._box_qp(n)
    for _ in range(5):
        M = rng.standard_normal((n, n))
        U = np.linalg.cholesky(M @ M.T + 0.5 * np.eye(n)).T
        g, lo, hi = 5 * rng.standard_normal(n), -rng.uniform(0.1, 1, n), rng.uniform(0.1, 1, n)
        d = cp.Variable(n)
        cp.Problem(cp.Minimize(g @ d + 0.5 * cp.sum_squares(U @ d)), [d >= lo, d <= hi]).solve(
            solver="CLARABEL", tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
        got = qp.solve(g, U, lo, hi)
        np.testing.assert_allclose(got, d.value, atol=1e-5)
        assert np.all(got >= lo - 1e-7) and np.all(got <= hi + 1e-7)


def test_damped_bfgs_model_stays_positive_definite():
    """Pairs of negative curvature are damped, so B stays positive definite; a single pair of positive
    curvature is met exactly (secant equation B s = y) and U'U = B."""
    rng = np.random.default_rng(18)
    model = gp._DampedBFGS(5, 1.0)
    for _ in range(15):
        s = rng.standard_normal(5)
        model.update(s, -s + 0.1 * rng.standard_normal(5))  # concave: s'y < 0
        assert np.all(np.linalg.eigvalsh(model.B) > 0)
    fresh = gp._DampedBFGS(5, 1.0)
    s = rng.standard_normal(5)
    H = np.diag([1.0, 2.0, 5.0, 10.0, 50.0])
    fresh.update(s, H @ s)
    B, U = fresh.factor()
    np.testing.assert_allclose(B @ s, H @ s, rtol=1e-10)
    np.testing.assert_allclose(U.T @ U, B, rtol=1e-12, atol=1e-12)


def test_model_factor_recovers_from_an_indefinite_matrix():
    """If rounding ever made B indefinite, factor() resets it to a positive multiple of I."""
    model = gp._DampedBFGS(3, 2.0)
    model.B = np.diag([4.0, 1.0, -1e-3])
    B, U = model.factor()
    np.testing.assert_allclose(B, np.eye(3) * (4.999 / 3))
    np.testing.assert_allclose(U.T @ U, B)
