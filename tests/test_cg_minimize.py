"""The original's GP search (sarl_lib.cg_minimize) against scipy, on a smooth function and on a GP likelihood.

References are scipy's minimisers run to tight tolerances (an independent implementation); tolerances are
stated per test.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

from sarl_lib import cg_minimize, gp, gp_search


def rosenbrock(x):
    return float(scipy.optimize.rosen(x)), scipy.optimize.rosen_der(x)


def test_rosenbrock_minimum_matches_scipy():
    # 2-D Rosenbrock from (-1.2, 1): the minimum (1, 1), which scipy's BFGS also reaches; 400 evaluations
    # are ample for a conjugate-gradient method with a Wolfe line search on this valley.
    x0 = np.array([-1.2, 1.0])
    x, f, n, _, _ = cg_minimize.minimize(rosenbrock, x0, length=400)
    ref = scipy.optimize.minimize(rosenbrock, x0, jac=True, method="BFGS", options={"gtol": 1e-10})
    assert n <= 400
    np.testing.assert_allclose(x, ref.x, atol=1e-4)
    assert f <= 1e-8


def test_quadratic_is_solved_in_few_line_searches():
    # A convex quadratic in 5 dimensions: conjugate gradients with near-exact line searches need about
    # n = 5 of them; the minimiser A^-1 b is the closed-form reference (1e-6).
    rng = np.random.default_rng(0)
    m = rng.standard_normal((5, 5))
    a, b = m @ m.T + 5 * np.eye(5), rng.standard_normal(5)

    def quad(x):
        return float(0.5 * x @ a @ x - b @ x), a @ x - b

    x, _, _, n_ls, _ = cg_minimize.minimize(quad, np.zeros(5), length=200)
    np.testing.assert_allclose(x, np.linalg.solve(a, b), atol=1e-6)
    assert n_ls <= 40


def test_budget_is_kept_and_best_point_returned():
    # length caps the evaluations exactly, and the result is never worse than the start.
    calls = []

    def f(x):
        calls.append(1)
        return rosenbrock(x)

    x0 = np.array([-1.2, 1.0])
    x, fx, n, _, stop = cg_minimize.minimize(f, x0, length=10)
    assert n == len(calls) <= 10 and stop == "max_evals"
    assert fx <= rosenbrock(x0)[0] and fx == pytest.approx(rosenbrock(x)[0], rel=1e-12)


def test_non_finite_trial_point_is_bisected():
    # f is infinite beyond x = 2: the first trial step overshoots there and is bisected back; the minimum
    # of (x - 1.5)^2 inside is still found (1e-6).
    def f(x):
        if x[0] > 2.0:
            return np.inf, np.array([np.nan])
        return float((x[0] - 1.5) ** 2), np.array([2 * (x[0] - 1.5)])

    x, _, _, _, _ = cg_minimize.minimize(f, np.array([-20.0]), length=100)
    assert x[0] == pytest.approx(1.5, abs=1e-6)


def _gp_data(seed=3, n=25, d=2):
    rng = np.random.default_rng(seed)
    X = rng.uniform(0, 1, (n, d))
    y = np.sin(3 * X[:, 0]) + 0.5 * X[:, 1] + 0.05 * rng.standard_normal(n)
    return X, y


def test_gp_likelihood_optimum_matches_scipy():
    # The negative log marginal likelihood of a small 2-D GP from the original's start: the 100-evaluation
    # search reaches scipy's BFGS optimum (run to gtol 1e-9) to 1e-6 in -lml and 1e-3 in log parameters.
    X, y = _gp_data()

    def nlml(x):
        v, g = gp.lml(x, X, y)
        return -v, -g

    x0 = gp_search.initial_log_params(X, y)
    x, f, n, _, _ = cg_minimize.minimize(nlml, x0, length=100)
    ref = scipy.optimize.minimize(nlml, x0, jac=True, method="BFGS", options={"gtol": 1e-9, "maxiter": 500})
    assert n <= 100
    assert f == pytest.approx(ref.fun, abs=1e-6)
    np.testing.assert_allclose(x, ref.x, atol=1e-3)


def test_fit_with_the_original_search_clamps_at_minus_ten():
    # gp_search.fit with "cg-gpml": the search is unbounded and the end point is clamped into the
    # original's box (lower -10); on this data it reaches scipy's BFGS optimum (1e-6 in lml) within the
    # 100 evaluations.
    X, y = _gp_data()
    res = gp_search.fit(X, y, rng=np.random.default_rng(0), method="cg-gpml")
    assert np.all(res.log_params >= gp_search.ORIGINAL_CLAMP)
    assert res.n_evals <= cg_minimize.ORIGINAL_LENGTH and res.n_qp_solves == 0
    ref = -scipy.optimize.minimize(
        lambda x: tuple(-v for v in gp.lml(x, X, y)),
        gp_search.initial_log_params(X, y),
        jac=True,
        method="BFGS",
        options={"gtol": 1e-9, "maxiter": 500},
    ).fun
    assert res.lml == pytest.approx(ref, abs=1e-6)


@pytest.mark.filterwarnings("ignore::sarl_lib.gp_search.HyperparameterBoundWarning")
def test_previous_stopping_rule_stops_no_later():
    # "trust-region-ftol" is the trust region plus the relative-decrease rule: it never takes more
    # evaluations than the trust region alone, and lands within 1e-4 of its likelihood on this data.
    X, y = _gp_data(seed=5, n=30, d=3)
    a = gp_search.fit(X, y, rng=np.random.default_rng(0), method="trust-region-cvxpy")
    b = gp_search.fit(X, y, rng=np.random.default_rng(0), method="trust-region-ftol")
    assert b.n_evals <= a.n_evals
    assert b.lml == pytest.approx(a.lml, abs=1e-4)
