"""Tests of sarl_lib.gp_search: the documented start and box, and the bounded ML-II search against scipy's
L-BFGS-B from the same starts in the same box.

Tolerances are stated where they are used. The data are small, fixed and random.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from sarl_lib import gp, gp_search


def _problem(D: int, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Segment-mean-like features ~U(0, 0.6) and ratings that depend on two of them, noise 0.004."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(0.0, 0.6, (n, D))
    j = min(D // 2 + 1, D - 1)
    y = -((X[:, min(1, D - 1)] - 0.3) ** 2 + (X[:, j] - 0.6) ** 2) + 0.004 * rng.standard_normal(n)
    return X, y



# --------------------------------------------------------------------------------------------------------
# initial values and bounds
# --------------------------------------------------------------------------------------------------------
def test_initial_values_follow_the_original_rule():
    """l_d = std (N-1) of feature d, sigma_f = std(y), sigma_n = sigma_f / 10 (facts §6.3)."""
    X, y = _problem(3, 12, seed=11)
    lp = gp_search.initial_log_params(X, y)
    np.testing.assert_allclose(np.exp(lp), np.r_[X.std(0, ddof=1), y.std(ddof=1), y.std(ddof=1) / 10], rtol=1e-12)
    zero = gp_search.initial_log_params(X, np.zeros(12))  # segments without an objective: sigma_f = mean l
    assert np.exp(zero[-2]) == pytest.approx(X.std(0, ddof=1).mean(), rel=1e-12)
    assert np.exp(zero[-1]) == pytest.approx(np.exp(zero[-2]) / 10, rel=1e-12)


def test_bounds_are_scaled_to_the_data_and_handle_zero_ratings():
    X, y = _problem(3, 12, seed=12)
    b = gp_search.Bounds.from_data(X, y)
    sx, sy = np.log(X.std(0, ddof=1)), np.log(y.std(ddof=1))
    np.testing.assert_allclose(b.lower, np.r_[sx + np.log(1e-2), sy + np.log(1e-3), sy + np.log(1e-4)])
    np.testing.assert_allclose(b.upper, np.r_[sx + np.log(1e2), sy + np.log(1e2), sy + np.log(2.0)])
    assert np.all(b.lower < gp_search.initial_log_params(X, y)) and np.all(gp_search.initial_log_params(X, y) < b.upper)
    bz = gp_search.Bounds.from_data(X, np.zeros(12))
    assert np.all(np.isfinite(bz.lower)) and np.all(np.isfinite(bz.upper))
    assert np.all(bz.lower < gp_search.initial_log_params(X, np.zeros(12)))
    with pytest.raises(ValueError, match="lower < upper"):
        gp_search.Bounds(np.zeros(3), np.r_[1.0, 0.0, 1.0])


# --------------------------------------------------------------------------------------------------------
# the bounded search
# --------------------------------------------------------------------------------------------------------
def _fit_quiet(X, y, method, *, rng=None, n_restarts=0, callback=None):
    """gp_search.fit with the bound warnings silenced (tests that check them use gp_search.fit directly)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gp_search.HyperparameterBoundWarning)
        return gp_search.fit(X, y, rng=np.random.default_rng(0) if rng is None else rng, method=method,
                      n_restarts=n_restarts, callback=callback)


def _polish_gain(X, y, x, bounds):
    """How much L-BFGS-B still gains from ``x``: ~0 when ``x`` is a (constrained) local optimum."""
    fun = gp_search._Objective(X, y, None)
    x2, f2, _ = gp_search.lbfgsb(fun, x, bounds, 200)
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
    bounds = gp_search.Bounds.from_data(X, y)
    seen = {m: [] for m in gp_search.METHODS}
    res = {m: _fit_quiet(X, y, m, callback=seen[m].append) for m in gp_search.METHODS}
    for m in gp_search.METHODS:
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
        ours, ref = (_fit_quiet(X, y, m) for m in gp_search.METHODS)
        assert ours.lml == pytest.approx(ref.lml, abs=1e-4)


def test_bound_warning_names_the_hyperparameter():
    """An irrelevant feature's length-scale ends on the upper bound; the warning and the result name it."""
    rng = np.random.default_rng(13)
    X = rng.uniform(0, 0.6, (40, 2))
    y = np.sin(6 * X[:, 0]) + 0.01 * rng.standard_normal(40)  # feature 1 is irrelevant
    for method in gp_search.METHODS:
        with pytest.warns(gp_search.HyperparameterBoundWarning, match=r"log_length_scale\[1\]"):
            res = gp_search.fit(X, y, rng=rng, method=method)
        assert "log_length_scale[1]" in res.at_bounds and "log_length_scale[0]" not in res.at_bounds


def test_all_zero_ratings_end_on_the_signal_and_noise_floors():
    """std(y) = 0 (segments without an objective): finite fit, signal and noise on their lower bounds."""
    X = np.random.default_rng(14).uniform(0, 0.6, (8, 2))
    for method in gp_search.METHODS:
        with pytest.warns(gp_search.HyperparameterBoundWarning, match="log_noise_std"):
            res = gp_search.fit(X, np.zeros(8), rng=np.random.default_rng(0), method=method)
        assert np.isfinite(res.lml)
        assert {"log_signal_std", "log_noise_std"} <= set(res.at_bounds)


def test_no_warning_for_an_interior_optimum():
    X, y = _problem(2, 30, seed=0)
    res = _fit_quiet(X, y, "trust-region-cvxpy")
    wide = gp_search.Bounds(res.log_params - 3.0, res.log_params + 3.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", gp_search.HyperparameterBoundWarning)
        again = gp_search.fit(X, y, rng=np.random.default_rng(0), bounds=wide)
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
        gp_search.fit(X, y, rng=rng, method="newton")
    assert all(word in str(err.value) for word in ("'newton'", "'trust-region-cvxpy'", "'lbfgsb'"))
    with pytest.raises(ValueError, match="n_restarts"):
        gp_search.fit(X, y, rng=rng, n_restarts=-1)
    with pytest.raises(ValueError, match="max_iter"):
        gp_search.fit(X, y, rng=rng, max_iter=0)
    with pytest.raises(ValueError, match="bounds"):
        gp_search.fit(X, y, rng=rng, bounds=gp_search.Bounds(np.zeros(3), np.ones(3)))



def test_damped_bfgs_model_stays_positive_definite():
    """Pairs of negative curvature are damped, so B stays positive definite; a single pair of positive
    curvature is met exactly (secant equation B s = y) and U'U = B."""
    rng = np.random.default_rng(18)
    model = gp_search._DampedBFGS(5, 1.0)
    for _ in range(15):
        s = rng.standard_normal(5)
        model.update(s, -s + 0.1 * rng.standard_normal(5))  # concave: s'y < 0
        assert np.all(np.linalg.eigvalsh(model.B) > 0)
    fresh = gp_search._DampedBFGS(5, 1.0)
    s = rng.standard_normal(5)
    H = np.diag([1.0, 2.0, 5.0, 10.0, 50.0])
    fresh.update(s, H @ s)
    B, U = fresh.factor()
    np.testing.assert_allclose(B @ s, H @ s, rtol=1e-10)
    np.testing.assert_allclose(U.T @ U, B, rtol=1e-12, atol=1e-12)


def test_model_factor_recovers_from_an_indefinite_matrix():
    """If rounding ever made B indefinite, factor() resets it to a positive multiple of I."""
    model = gp_search._DampedBFGS(3, 2.0)
    model.B = np.diag([4.0, 1.0, -1e-3])
    B, U = model.factor()
    np.testing.assert_allclose(B, np.eye(3) * (4.999 / 3))
    np.testing.assert_allclose(U.T @ U, B)
