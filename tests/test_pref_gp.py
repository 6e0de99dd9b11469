"""The GP over ratings and comparisons (pref_gp, pref_search) against independent references.

References: sarl_lib.gp (ratings only: the Gaussian case, where the Laplace approximation is exact),
scipy.stats.norm (probit terms), scipy.optimize.minimize (the Laplace mode), central differences (the
evidence gradient), scipy.stats.spearmanr (recovery) and full refits (the one-term Laplace update).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize
import scipy.stats

from sarl_lib import gp, gp_search, pref_gp, pref_search, threads


@pytest.fixture(autouse=True)
def _one_blas_thread():
    """One BLAS thread, as the learner runs them: these matrices are small, threads only contend."""
    with threads.one_blas_thread():
        yield


def _items(n: int, d: int = 3, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(n, d))


def _utility(X: np.ndarray) -> np.ndarray:
    return np.sin(X[:, 0]) + 0.5 * X[:, 1]


def _mixed(seed: int = 1, n_ratings: int = 5, n_comp: int = 15, ties: bool = True) -> pref_gp.PrefData:
    rng = np.random.default_rng(seed)
    Xr, Xa, Xb = rng.normal(size=(n_ratings, 3)), rng.normal(size=(n_comp, 3)), rng.normal(size=(n_comp, 3))
    yr = _utility(Xr) + 0.1 * rng.normal(size=n_ratings)
    codes = np.where(_utility(Xa) > _utility(Xb), 1, -1)
    if ties:
        codes[:3] = 0
    return pref_gp.pref_data(Xr, yr, Xa, Xb, codes, band=pref_gp.TIE_BAND if ties else 0.0)


LP = np.array([0.1, -0.2, 0.3, 0.0, -1.5, -1.0])


def test_ratings_only_equals_the_gp_to_1e10():
    X = _items(12)
    y = _utility(X) + 0.1 * np.random.default_rng(3).normal(size=12)
    for lp in (LP[:-1], np.array([-0.5, 0.4, 0.0, 0.7, -2.5])):
        value, grad = gp.lml(lp, X, y)
        v2, g2, st = pref_gp.evidence(np.r_[lp, -1.0], pref_gp.pref_data(X, y))
        assert abs(value - v2) <= 1e-10 * max(1.0, abs(value))
        np.testing.assert_allclose(g2[:-1], grad, rtol=0, atol=1e-10 * max(1.0, np.abs(grad).max()))
        assert g2[-1] == 0.0  # no comparison: sigma_p does not enter
        Xs = _items(5, seed=9)
        m, s = gp.predict(gp.posterior(X, y, lp), Xs)
        m2, s2 = pref_gp.predict(st, Xs)
        np.testing.assert_allclose(m2, m, rtol=0, atol=1e-10)
        np.testing.assert_allclose(s2, s, rtol=0, atol=1e-10)


@pytest.mark.parametrize("band", [0.0, pref_gp.TIE_BAND])
def test_probit_terms_match_scipy_stats_and_their_derivatives(band):
    t = np.linspace(-30.0, 30.0, 121)
    codes = [1, -1] + ([0] if band else [])
    for code in codes:
        c = np.full(t.shape, code)
        logp, g1, g2, g3 = pref_gp._probit_terms(t, c, band)
        norm = scipy.stats.norm
        if code == 1:
            ref = norm.logcdf(t - band)
        elif code == -1:
            ref = norm.logcdf(-t - band)
        else:  # log(Phi(t + k) - Phi(t - k)), by the survival function on the right for accuracy
            with np.errstate(divide="ignore"):
                ref = np.where(
                    t < 0,
                    np.log(norm.cdf(t + band) - norm.cdf(t - band)),
                    np.log(norm.sf(t - band) - norm.sf(t + band)),
                )
        finite = np.isfinite(ref)
        np.testing.assert_allclose(logp[finite], ref[finite], rtol=1e-9, atol=1e-12)
        h = 1e-4  # central differences of the exact log P, where scipy's value is accurate
        inner = np.abs(t) < 8
        x, ci = t[inner], c[inner]

        def deriv(k, at, ci=ci):  # the k-th returned term of _probit_terms at ``at``
            return pref_gp._probit_terms(at, ci, band)[k]

        for k, got, rtol in ((0, g1, 1e-6), (1, g2, 1e-6), (2, g3, 1e-5)):
            fd = (deriv(k, x + h) - deriv(k, x - h)) / (2 * h)
            np.testing.assert_allclose(got[inner], fd, rtol=rtol, atol=10 * rtol * 1e-2)
        assert np.all(g2 <= 1e-12)  # log-concave: W >= 0


def test_laplace_mode_matches_scipy_minimize_of_the_negative_log_posterior():
    data = _mixed(n_ratings=3, n_comp=6)
    st = pref_gp.laplace(data, LP)
    K = gp.kernel(data.X, data.X, LP[:-1])
    K.flat[:: len(K) + 1] += 1e-8  # distinct items: K is invertible; the jitter moves f by ~1e-8

    def neg_log_post(f):
        u = data.A @ f
        logp, g, *_ = pref_gp.likelihood_terms(u, data, LP)
        Kf = np.linalg.solve(K, f)
        return 0.5 * f @ Kf - logp.sum(), Kf - data.A.T @ g

    f0 = np.zeros(len(K))
    res = scipy.optimize.minimize(neg_log_post, f0, jac=True, method="BFGS", options={"gtol": 1e-10})
    f_hat = st.Kf @ data.A.T @ st.a
    np.testing.assert_allclose(f_hat, res.x, rtol=0, atol=1e-5)
    np.testing.assert_allclose(data.A @ f_hat, st.u, rtol=0, atol=1e-12)


@pytest.mark.parametrize("ties", [False, True])
def test_evidence_gradient_matches_central_differences(ties):
    data = _mixed(ties=ties)
    _, grad, _ = pref_gp.evidence(LP, data)
    h = 1e-5
    fd = np.array(
        [
            (pref_gp.evidence(LP + h * e, data)[0] - pref_gp.evidence(LP - h * e, data)[0]) / (2 * h)
            for e in np.eye(len(LP))
        ]
    )
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-6)


def _comparisons(X: np.ndarray, n: int, seed: int) -> pref_gp.PrefData:
    rng = np.random.default_rng(seed)
    i, j = rng.integers(len(X), size=(2, n))
    keep = i != j
    i, j = i[keep], j[keep]
    u = _utility(X)
    codes = np.where(u[i] > u[j], 1, -1)
    return pref_gp.pref_data(np.empty((0, X.shape[1])), np.empty(0), X[i], X[j], codes)


def test_noise_free_comparisons_recover_the_ranking_and_shrink_the_variance():
    X = _items(20, d=2, seed=4)
    lp = np.array([0.0, 0.0, 0.0, -2.0, -2.0])  # unit length scales and prior std, sigma_p = 0.14
    st = pref_gp.laplace(_comparisons(X, 150, seed=5), lp)
    mean, _ = pref_gp.predict(st, X, noise=False)
    assert scipy.stats.spearmanr(mean, _utility(X)).statistic >= 0.95
    # the same hyperparameters: more comparisons, less posterior variance -- of f at the items, and of the
    # differences f_i - f_j that comparisons measure (the common level of f is never observed)
    var, diff_var = [], []
    for n in (15, 50, 150):
        post = pref_gp.laplace(_comparisons(X, n, seed=5), lp)
        S = pref_gp.cov(post, X, X)
        var.append(np.diag(S).mean())
        diff_var.append((np.diag(S)[:, None] + np.diag(S)[None, :] - 2 * S).mean())
    assert var[0] > var[1] > var[2]
    assert diff_var[2] < 0.5 * diff_var[0]


def test_with_ratings_only_the_start_and_box_are_the_gps():
    X = _items(12)
    y = _utility(X)
    start, bounds = pref_search.start_and_bounds(pref_gp.pref_data(X, y))
    gp_box = gp_search.Bounds.from_data(X, y)
    np.testing.assert_array_equal(start[:-1], gp_search.initial_log_params(X, y))
    np.testing.assert_array_equal(bounds.lower[:-1], gp_box.lower)
    np.testing.assert_array_equal(bounds.upper[:-1], gp_box.upper)


def test_search_matches_lbfgsb_and_stays_in_its_box():
    data = _mixed()
    rng = np.random.default_rng(0)
    tr = pref_search.fit(data, rng=rng, method="trust-region-cvxpy")
    lb = pref_search.fit(data, rng=rng, method="lbfgsb")
    _, bounds = pref_search.start_and_bounds(data)
    for fit in (tr, lb):
        assert np.all(fit.log_params >= bounds.lower) and np.all(fit.log_params <= bounds.upper)
        assert fit.stop in gp_search.STOPS
    assert tr.lml >= lb.lml - 1e-6


def test_one_term_update_is_close_to_the_full_refit():
    """The EPD's Laplace update (one new term, the old curvature held) against refitting the mode in full.

    Error bound: 2 % of the posterior std at the items, on a model of 5 ratings and 15 comparisons.
    """
    data = _mixed()
    st = pref_gp.laplace(data, LP)
    B = _items(5, seed=11)
    mean, S = pref_gp.predict(st, B, noise=False)[0], pref_gp.cov(st, B, B)
    sp = float(np.exp(LP[-1]))
    means, probs = pref_gp.comparison_update(mean, S, sp, data.band)
    np.testing.assert_allclose(probs.sum(axis=1), 1.0, atol=1e-12)
    std = np.sqrt(np.diag(S))
    r, c = int(data.is_rating.sum()), int((~data.is_rating).sum())
    Xr, yr = data.X[:r], data.y[:r]
    Xa, Xb = data.X[r : r + c], data.X[r + c :]
    codes = data.code[~data.is_rating]
    worst = 0.0
    for p, (i, j) in enumerate(zip(*np.triu_indices(len(B), 1))):
        for k, code in enumerate((1, -1, 0)):
            full = pref_gp.pref_data(
                Xr, yr, np.vstack([Xa, B[i]]), np.vstack([Xb, B[j]]), np.r_[codes, code], data.band
            )
            refit = pref_gp.predict(pref_gp.laplace(full, LP), B, noise=False)[0]
            worst = max(worst, float(np.max(np.abs(means[p, k] - refit) / std)))
    assert worst <= 0.02


def test_answer_probabilities_integrate_the_probit_over_the_gaussian():
    mu, var, sp, band = 0.3, 0.5, 0.4, pref_gp.TIE_BAND
    s = np.sqrt(2) * sp
    dens = lambda d: scipy.stats.norm.pdf(d, mu, np.sqrt(var))  # noqa: E731
    pa = scipy.integrate.quad(lambda d: dens(d) * scipy.stats.norm.cdf(d / s - band), -20, 20)[0]
    pb = scipy.integrate.quad(lambda d: dens(d) * scipy.stats.norm.cdf(-d / s - band), -20, 20)[0]
    got = pref_gp.answer_probabilities(np.array(mu), np.array(var), sp, band)
    np.testing.assert_allclose(got, [pa, pb, 1 - pa - pb], atol=1e-8)


def test_a_tie_needs_a_band_and_shapes_are_checked():
    X = _items(2)
    with pytest.raises(ValueError, match="band"):
        pref_gp.pref_data(np.empty((0, 3)), np.empty(0), X[:1], X[1:], [0])
    with pytest.raises(ValueError, match="pref_data needs"):
        pref_gp.pref_data(np.empty((0, 3)), np.empty(0), X[:1], X, [1])
