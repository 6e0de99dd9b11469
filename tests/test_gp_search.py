"""Tests of sarl_lib.gp_search: the documented start and box, and the bounded ML-II search against scipy's
L-BFGS-B from the same starts in the same box.

Tolerances are stated where they are used. The data are small, fixed and random.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from sarl_lib import gp, gp_search, tr_step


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
    np.testing.assert_allclose(
        np.exp(lp), np.r_[X.std(0, ddof=1), y.std(ddof=1), y.std(ddof=1) / 10], rtol=1e-12
    )
    zero = gp_search.initial_log_params(X, np.zeros(12))  # segments without an objective: sigma_f = mean l
    assert np.exp(zero[-2]) == pytest.approx(X.std(0, ddof=1).mean(), rel=1e-12)
    assert np.exp(zero[-1]) == pytest.approx(np.exp(zero[-2]) / 10, rel=1e-12)


def test_bounds_are_scaled_to_the_data_and_handle_zero_ratings():
    X, y = _problem(3, 12, seed=12)
    b = gp_search.Bounds.from_data(X, y)
    sx, sy = np.log(X.std(0, ddof=1)), np.log(y.std(ddof=1))
    np.testing.assert_allclose(b.lower, np.r_[sx + np.log(1e-2), sy + np.log(1e-3), sy + np.log(1e-4)])
    np.testing.assert_allclose(b.upper, np.r_[sx + np.log(1e2), sy + np.log(1e2), sy + np.log(2.0)])
    assert np.all(b.lower < gp_search.initial_log_params(X, y)) and np.all(
        gp_search.initial_log_params(X, y) < b.upper
    )
    bz = gp_search.Bounds.from_data(X, np.zeros(12))
    assert np.all(np.isfinite(bz.lower)) and np.all(np.isfinite(bz.upper))
    assert np.all(bz.lower < gp_search.initial_log_params(X, np.zeros(12)))
    with pytest.raises(ValueError, match="lower < upper"):
        gp_search.Bounds(np.zeros(3), np.r_[1.0, 0.0, 1.0])


# --------------------------------------------------------------------------------------------------------
# the bounded search
# --------------------------------------------------------------------------------------------------------
def _fit_quiet(X, y, method, *, rng=None, n_restarts=0, callback=None, max_evals=None):
    """gp_search.fit with the bound warnings silenced (tests that check them use gp_search.fit directly)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gp_search.HyperparameterBoundWarning)
        return gp_search.fit(
            X,
            y,
            rng=np.random.default_rng(0) if rng is None else rng,
            method=method,
            n_restarts=n_restarts,
            callback=callback,
            max_evals=max_evals,
        )


def _polish_gain(X, y, x, bounds):
    """How much L-BFGS-B still gains from ``x``: ~0 when ``x`` is a (constrained) local optimum."""
    fun = gp_search._Objective(X, y, None)
    out = gp_search.lbfgsb(fun, x, bounds, 200)
    return -out.f - gp.lml(x, X, y)[0]


@pytest.mark.parametrize(
    "D,n,seed", [(2, 30, 0), (4, 40, 1), (8, 60, 2), (8, 60, 4), (16, 60, 0), (16, 60, 3)]
)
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
    assert ours.n_evals - 1 <= ours.n_steps <= ours.n_evals  # one evaluation per step tried, plus the start
    assert ours.n_qp_solves <= ours.n_steps  # cvxpy only on the steps the box or the region decides
    assert ours.stop == "gradient" and ours.projected_gradient <= gp_search.GTOL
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
    runs = [
        _fit_quiet(X, y, "trust-region-cvxpy", n_restarts=2, rng=np.random.default_rng(5)) for _ in range(2)
    ]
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


def test_curvature_model_is_the_hessian_where_it_is_positive_definite_else_its_absolute_value():
    """B = H for a positive definite H; otherwise B = V |Lambda| V' (floored), positive definite, U'U = B."""
    rng = np.random.default_rng(18)
    Q = np.linalg.qr(rng.standard_normal((5, 5)))[0]
    H = (Q * np.array([1.0, 2.0, 5.0, 10.0, 50.0])) @ Q.T
    B, U = tr_step.curvature_model(H)
    assert B is H
    np.testing.assert_allclose(U.T @ U, H, rtol=1e-12, atol=1e-12)
    lam = np.array([-3.0, -1e-14, 0.5, 2.0, 7.0])
    B, U = tr_step.curvature_model((Q * lam) @ Q.T)
    want = np.maximum(np.abs(lam), tr_step.EIG_FLOOR * 7.0)
    np.testing.assert_allclose(np.linalg.eigvalsh(B), np.sort(want), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(U.T @ U, B, rtol=1e-10, atol=1e-12)


def test_region_step_is_the_qp_minimiser_when_it_returns_one():
    """Where region_step returns a step it is feasible and its model value is no higher than that of a fresh
    cvxpy solve of the model over the box and the l2 region (1e-9); the steps agree to 1e-6, or to 1e-4 on
    the region's sphere (the conic solver's accuracy there); positive definite models, some regions far,
    some binding. With the region far away and no bound near, it is Newton's step; a bound near and pushed
    on is moved onto."""
    import cvxpy as cp

    rng = np.random.default_rng(19)
    n, found, in_region = 5, 0, 0
    for _ in range(60):
        M = rng.standard_normal((n, n))
        B = M @ M.T + 0.5 * np.eye(n)
        g = rng.standard_normal(n)
        lo, hi = -rng.uniform(0, 2, n), rng.uniform(0, 2, n)
        lo[rng.uniform(size=n) < 0.3] = 0.0  # some entries sit on a bound
        r = float(rng.choice([10.0, rng.uniform(0.1, 1.0)]))
        d = tr_step.region_step(g, B, lo, hi, r, 1e-3)
        if d is None:
            continue
        found += 1
        on_sphere = np.linalg.norm(d) > r * (1 - 1e-6)
        in_region += on_sphere
        v = cp.Variable(n)
        cp.Problem(
            cp.Minimize(g @ v + 0.5 * cp.quad_form(v, B)), [v >= lo, v <= hi, cp.norm(v, 2) <= r]
        ).solve(solver="CLARABEL")
        assert np.all(d >= lo) and np.all(d <= hi) and np.linalg.norm(d) <= r * (1 + 1e-9)
        assert g @ d + 0.5 * d @ B @ d <= g @ v.value + 0.5 * v.value @ B @ v.value + 1e-9
        np.testing.assert_allclose(d, v.value, atol=1e-4 if on_sphere else 1e-6)
    assert found >= 10 and in_region >= 3
    B, g = np.diag([1.0, 2.0, 4.0]), np.array([1.0, -1.0, 2.0])
    far = np.full(3, 10.0)
    np.testing.assert_allclose(tr_step.region_step(g, B, -far, far, 100.0, 1e-3), -g / np.diag(B))
    d = tr_step.region_step(g, B, np.array([-1e-4, -10.0, -10.0]), far, 100.0, 1e-3)
    np.testing.assert_allclose(d, [-1e-4, 0.5, -0.5])


def test_shifted_step_solves_the_trust_region_subproblem_for_indefinite_models():
    """Indefinite model (eigenvalues -2, 1, 3): the step has length r, mu >= 2 makes H + mu I positive
    semidefinite and (H + mu I) d = -g (Moré & Sorensen's conditions of the global minimiser); with no
    gradient along the lowest eigenvector (hard case) the step still has length r."""
    lam = np.array([-2.0, 1.0, 3.0])
    for c in (np.array([0.5, -1.0, 2.0]), np.array([0.0, 1e-3, -1e-3])):
        mu, w = tr_step.shifted_step(lam, c, 0.7)
        assert np.linalg.norm(w) == pytest.approx(0.7, rel=1e-6) and mu >= 2.0
        if c[0] != 0.0:
            np.testing.assert_allclose((lam + mu) * w, -c, rtol=1e-9, atol=1e-12)
    mu, w = tr_step.shifted_step(np.array([1.0, 2.0]), np.array([0.1, 0.1]), 5.0)
    assert mu == 0.0 and np.allclose(w, [-0.1, -0.05])


def test_tail_step_moves_only_the_entries_still_heading_for_a_bound():
    """Newton's step (-g / diag H here) moves entry 0 by 0.5 towards its upper bound and entry 1 by 1e-6:
    only entry 0 is moved, onto its bound; an entry held on a bound stays; None without such an entry or
    where H is not positive definite on the free entries."""
    H, lo, hi = np.diag([2.0, 1.0, 1.0]), np.full(3, -5.0), np.array([3.0, 5.0, 0.0])
    g = np.array([-1.0, -1e-6, -2.0])  # entry 2 sits on its upper bound, pushed onto it
    np.testing.assert_array_equal(tr_step.tail_step(g, H, lo, hi, 1e-3), [3.0, 0.0, 0.0])
    assert tr_step.tail_step(np.array([-1e-3, -1e-6, -2.0]), H, lo, hi, 1e-3) is None
    assert tr_step.tail_step(g, np.diag([2.0, -1.0, 1.0]), lo, hi, 1e-3) is None


# --------------------------------------------------------------------------------------------------------
# issue examples: no stop on a plateau; evaluation budget
# --------------------------------------------------------------------------------------------------------
def _plateau():
    """16 features, 10 ratings: a nearly flat LML at the original's start.

    From there the kernel is nearly diagonal.
    """
    rng = np.random.default_rng(5)
    X = rng.standard_normal((10, 16))
    return X, X[:, 0] + 0.1 * rng.standard_normal(10)


def test_no_stop_on_the_plateau():
    """scipy's L-BFGS-B with its relative-decrease rule stops at LML -9.45 after a few evaluations; run on
    the projected gradient alone (ftol = 0) from the same start in the same box it reaches 6.0774. The
    trust region reaches the same LML (1e-6) and stops on its gradient rule there."""
    import scipy.optimize

    X, y = _plateau()
    bounds = gp_search.Bounds.from_data(X, y)
    x0 = bounds.clip(gp_search.initial_log_params(X, y))
    ref = scipy.optimize.minimize(
        lambda x: tuple(-a for a in gp.lml(x, X, y)),
        x0,
        jac=True,
        method="L-BFGS-B",
        bounds=list(zip(bounds.lower, bounds.upper)),
        options={"ftol": 0.0, "gtol": gp_search.GTOL, "maxiter": 2000},
    )
    early = _fit_quiet(X, y, "lbfgsb")
    ours = _fit_quiet(X, y, "trust-region-cvxpy")
    assert early.stop == "decrease" and early.lml < 0.0  # the plateau stop of a relative-decrease rule
    assert -ref.fun > 6.0
    assert ours.lml == pytest.approx(-ref.fun, abs=1e-6)
    assert ours.stop == "gradient" and ours.projected_gradient <= gp_search.GTOL


@pytest.mark.parametrize("method", ["trust-region-cvxpy", "lbfgsb"])
def test_max_evals_caps_the_evaluations_of_each_start(method):
    """An evaluation is one point at which the likelihood is computed (what the callback sees)."""
    X, y = _problem(8, 60, seed=2)
    full = _fit_quiet(X, y, method)
    assert full.n_evals > 6
    seen = []
    capped = _fit_quiet(X, y, method, max_evals=6, callback=seen.append)
    assert capped.n_evals == len(seen) == 6 and capped.stop == "max_evals"
    assert capped.lml == pytest.approx(max(gp.lml(p, X, y)[0] for p in seen), abs=1e-9)  # best point so far
    restarts = _fit_quiet(X, y, method, max_evals=6, n_restarts=2)
    assert restarts.n_evals <= 18
    with pytest.raises(ValueError, match="max_evals"):
        gp_search.fit(X, y, rng=np.random.default_rng(0), method=method, max_evals=0)


# --------------------------------------------------------------------------------------------------------
# property: every fit ends at a stationary point of the box; no worse than L-BFGS-B more often than not
# --------------------------------------------------------------------------------------------------------
def _random_problem(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """n in [4, 60], D in [1, 16]; ratings smooth in a few features, or in none (noise only)."""
    n, D = int(rng.integers(4, 61)), int(rng.integers(1, 17))
    X = rng.uniform(0.0, 0.6, (n, D)) * rng.uniform(0.1, 10.0, D)
    k = int(rng.integers(0, min(D, 3) + 1))
    y = sum(np.sin(rng.uniform(1, 8) * X[:, j] / X[:, j].std()) for j in range(k)) if k else np.zeros(n)
    return X, y + rng.uniform(0.001, 0.3) * rng.standard_normal(n)


def _random_fits(count: int = 16, seed: int = 21):
    """Trust-region and L-BFGS-B fits of ``count`` random problems, from the same (the original's) start."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        X, y = _random_problem(rng)
        out.append((X.shape, _fit_quiet(X, y, "trust-region-cvxpy"), _fit_quiet(X, y, "lbfgsb")))
    return out


@pytest.fixture(scope="module")
def random_fits():
    return _random_fits()


def test_every_fit_ends_at_a_stationary_point(random_fits):
    """16 random problems (seed 21; n in [4, 60], D in [1, 16]): every trust-region fit stops on its
    projected-gradient rule (<= GTOL), not on a plateau, the step rule or the cap."""
    for shape, ours, _ in random_fits:
        assert ours.stop == "gradient", (shape, ours.stop, ours.projected_gradient)
        assert ours.projected_gradient <= gp_search.GTOL


def test_the_fit_ties_or_beats_lbfgsb_at_least_as_often_as_it_loses(random_fits):
    """Over the same problems, from the same start (different basins are allowed): LML within 1e-6 is a
    tie; wins + ties >= losses."""
    gaps = np.array([ours.lml - ref.lml for _, ours, ref in random_fits])
    wins, ties, losses = (
        int(np.sum(gaps > 1e-6)),
        int(np.sum(np.abs(gaps) <= 1e-6)),
        int(np.sum(gaps < -1e-6)),
    )
    assert wins + ties >= losses, (wins, ties, losses)


@pytest.mark.parametrize("method", gp_search.METHODS)
@pytest.mark.parametrize("max_evals", [None, 5])
def test_reported_lml_and_projected_gradient_are_those_at_the_returned_point(method, max_evals):
    """FitResult.lml and .projected_gradient are taken from the search's own evaluation at the point it
    returns (not recomputed): they must equal, exactly, lml and the projected gradient evaluated afresh
    there; with restarts and with an evaluation budget too."""
    rng = np.random.default_rng(8)
    for _ in range(6):
        X, y = _random_problem(rng)
        res = _fit_quiet(X, y, method, n_restarts=1, max_evals=max_evals)
        value, grad = gp.lml(res.log_params, X, y)
        assert res.lml == value
        assert res.projected_gradient == gp_search.projected_gradient(
            res.log_params, -grad, gp_search.Bounds.from_data(X, y)
        )
