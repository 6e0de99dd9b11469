"""Tests of sarl_lib.boxqp: the compiled box-constrained QP against a fresh cvxpy solve."""

from __future__ import annotations

import numpy as np

from sarl_lib import boxqp


def test_compiled_qp_equals_a_fresh_cvxpy_solve():
    """The re-solve through the compiled data gives the QP's minimiser (vs a fresh cvxpy solve, 1e-5)."""
    import cvxpy as cp

    rng = np.random.default_rng(17)
    n = 6
    qp = boxqp.box_qp(n)
    for _ in range(5):
        M = rng.standard_normal((n, n))
        U = np.linalg.cholesky(M @ M.T + 0.5 * np.eye(n)).T
        g, lo, hi = 5 * rng.standard_normal(n), -rng.uniform(0.1, 1, n), rng.uniform(0.1, 1, n)
        d = cp.Variable(n)
        cp.Problem(cp.Minimize(g @ d + 0.5 * cp.sum_squares(U @ d)), [d >= lo, d <= hi]).solve(
            solver="CLARABEL", tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10
        )
        got = qp.solve(g, U, lo, hi)
        np.testing.assert_allclose(got, d.value, atol=1e-5)
        assert np.all(got >= lo - 1e-7) and np.all(got <= hi + 1e-7)
