"""The GP's promises on degenerate data: ratings all equal (all zero included), near-duplicate inputs
(0 or 1e-12..1e-6 apart), constant features, n = 1..60, D = 1..16.

(a) every fit returns ``log_params`` inside ``[bounds.lower, bounds.upper]`` exactly (``<=``, no
tolerance), for both methods, with and without restarts and an evaluation budget; (b) ``gp.lml`` and
``gp.posterior`` factorise K + sigma_n^2 I at every point of the box of ``Bounds.from_data`` -- its
corners above all, where sigma_f is largest and sigma_n smallest.

No hypothesis in the environment: the data sets come from a seeded generator (:func:`_degenerate`). The
concrete cases failed before the fix: (a) a trust-region iterate x + s overshot a bound by rounding and
was returned; (b) the fast expansion |a|^2 + |b|^2 - 2 a'b of the squared distances made K indefinite by
more than sigma_n^2 on near-duplicate rows far from the mean in units of a short length scale.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from sarl_lib import gp, gp_search


def _degenerate(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A degenerate data set ``X (n, D)``, ``y (n,)``: n in [1, 60], D in [1, 16].

    Inputs: rows drawn from 1..n cluster centres (features ~U(0, 0.6) times a scale in [0.1, 10]), each
    row moved off its centre by 0 or by 10^U(-12, -6) (near-duplicates); about a fifth of the features
    constant. Ratings: all zero, all one value (|c| in 1e-3..1e3), all one value but one, or noise.
    """
    n, D = int(rng.integers(1, 61)), int(rng.integers(1, 17))
    centres = rng.uniform(0.0, 0.6, (int(rng.integers(1, n + 1)), D)) * rng.uniform(0.1, 10.0, D)
    X = centres[rng.integers(0, len(centres), n)]
    X = X + (0.0 if rng.uniform() < 0.25 else 10 ** rng.uniform(-12, -6)) * rng.standard_normal((n, D))
    X[:, rng.uniform(size=D) < 0.2] = rng.uniform(0.0, 0.6)
    c = float(rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-3, 3))
    kind = int(rng.integers(0, 4))
    y = [np.zeros(n), np.full(n, c), np.r_[np.full(n - 1, c), c + 1.0], rng.standard_normal(n)][kind]
    return X, y[:n]


def _box_points(bounds: gp_search.Bounds, rng: np.random.Generator, count: int) -> np.ndarray:
    """``(count + 2, D + 2)`` points of the box: sigma_f on its upper and sigma_n on its lower bound (the
    worst conditioned K), the length scales all upper, all lower, then each at random on a bound or
    inside; one point uniform in the box."""
    lo, hi = bounds.lower, bounds.upper
    D = len(lo) - 2
    pts = [np.r_[hi[:D], hi[D], lo[D + 1]], np.r_[lo[:D], hi[D], lo[D + 1]]]
    for _ in range(count - 1):
        pick = rng.integers(0, 3, D)
        ls = np.where(pick == 0, lo[:D], np.where(pick == 1, hi[:D], rng.uniform(lo[:D], hi[:D])))
        pts.append(np.r_[ls, hi[D], lo[D + 1]])
    pts.append(bounds.sample(rng=rng))
    return np.array(pts)


def _fit(X, y, method, n_restarts=0, max_evals=None, seed=0) -> gp_search.FitResult:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gp_search.HyperparameterBoundWarning)
        return gp_search.fit(
            X, y, rng=np.random.default_rng(seed), method=method, n_restarts=n_restarts, max_evals=max_evals
        )


def _assert_in_box(res: gp_search.FitResult, bounds: gp_search.Bounds) -> None:
    lp = res.log_params
    assert np.all(bounds.lower <= lp) and np.all(lp <= bounds.upper), (
        lp - bounds.lower,
        bounds.upper - lp,
    )


def _assert_factorises(X, y, lp) -> None:
    value, grad = gp.lml(lp, X, y)
    assert np.isfinite(value) and np.all(np.isfinite(grad)), lp
    post = gp.posterior(X, y, lp)  # raises LinAlgError where K + sigma_n^2 I does not factorise
    assert np.all(np.isfinite(post.alpha))


# --------------------------------------------------------------------------------------------------------
# (b) the likelihood and the posterior factorise everywhere in the box
# --------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("gap", [0.0, 1e-12, 1e-9, 1e-6])
def test_near_duplicates_far_from_the_mean_factorise_at_the_short_length_scale_corner(gap):
    """D = 1, n = 20: 17 rows at 0 and 3 near-duplicates at 1 (``gap`` apart), ratings all zero. At the
    corner (l lower, sigma_f upper, sigma_n lower) |x / l| ~ 230 for the three, and the expansion's rounding,
    u |x / l|^2 sigma_f^2 ~ 6e-12 sigma_f^2, exceeds sigma_n^2 = 1e-12 sigma_f^2: lml was -inf and
    posterior raised for gap > 0 (gap 0: the rows are exact duplicates, whose distances cancel exactly)."""
    X = np.r_[np.zeros(17), 1.0 + gap * np.arange(3)][:, None]
    y = np.zeros(20)
    b = gp_search.Bounds.from_data(X, y)
    corner = np.r_[b.lower[0], b.upper[1], b.lower[2]]
    _assert_factorises(X, y, corner)


@pytest.mark.parametrize("scale", [0.0, 0.1])
def test_the_fallback_gives_the_likelihood_to_the_accuracy_its_conditioning_allows(scale):
    """At that corner (K_y's condition number ~2e13) the fallback's lml equals a 60-digit decimal one
    to 1e-3 relative (measured: 6e-6 with ratings all zero, 9e-5 with ratings of std 0.1)."""
    from decimal import Decimal, getcontext

    getcontext().prec = 60
    X = np.r_[np.zeros(17), 1.0 + 1e-9 * np.arange(3)][:, None]
    y = scale * np.random.default_rng(0).standard_normal(20)
    b = gp_search.Bounds.from_data(X, y)
    lp = np.r_[b.lower[0], b.upper[1], b.lower[2]]
    x, (l, sf2, sn2) = (
        [Decimal(v) for v in X[:, 0]],
        [Decimal(v).exp() for v in (lp[0], 2 * lp[1], 2 * lp[2])],
    )
    n = len(x)
    K = [
        [sf2 * (-(((a - c) / l) ** 2) / 2).exp() + (sn2 if i == j else 0) for j, c in enumerate(x)]
        for i, a in enumerate(x)
    ]
    L = [[Decimal(0)] * n for _ in range(n)]
    for j in range(n):  # Cholesky, then w = L^-1 y: lml = -|w|^2 / 2 - sum log L_jj - n/2 log 2 pi
        L[j][j] = (K[j][j] - sum(L[j][k] ** 2 for k in range(j))).sqrt()
        for i in range(j + 1, n):
            L[i][j] = (K[i][j] - sum(L[i][k] * L[j][k] for k in range(j))) / L[j][j]
    w: list[Decimal] = []
    for i in range(n):
        w.append((Decimal(y[i]) - sum(L[i][k] * w[k] for k in range(i))) / L[i][i])
    ref = -sum(v * v for v in w) / 2 - sum(L[j][j].ln() for j in range(n)) - n * Decimal(gp._LOG_2PI) / 2
    assert gp.lml(lp, X, y)[0] == pytest.approx(float(ref), rel=1e-3)


def test_the_fallback_changes_nothing_where_the_first_factorisation_succeeds():
    """Ordinary data: _train_factor returns the fast expansion's matrix and factor, bit for bit."""
    rng = np.random.default_rng(3)
    X, y = rng.uniform(0, 0.6, (30, 4)), rng.standard_normal(30)
    lp = gp_search.initial_log_params(X, y)
    Z, Kf, sn = gp._train_cov(X, lp)
    L = gp._cholesky(gp._add_noise(Kf, sn))
    got = gp._train_factor(X, lp)
    for a, b in zip((Z, Kf, L), (got[0], got[1], got[3])):
        np.testing.assert_array_equal(a, b)
    exact = gp._train_cov(X, lp, exact=True)[1]
    assert not np.array_equal(exact, Kf)  # the two distance computations round differently
    np.testing.assert_allclose(exact, Kf, rtol=1e-12, atol=1e-13)


def test_lml_and_posterior_factorise_in_the_box_of_degenerate_data():
    """Property, 300 degenerate data sets (seed 1): lml finite (with a finite gradient) and the posterior
    built at 12 points of each box, 10 of them with sigma_f largest and sigma_n smallest."""
    rng = np.random.default_rng(1)
    for _ in range(300):
        X, y = _degenerate(rng)
        for lp in _box_points(gp_search.Bounds.from_data(X, y), rng, 10):
            _assert_factorises(X, y, lp)


# --------------------------------------------------------------------------------------------------------
# (a) every fit returns a point inside its box, exactly
# --------------------------------------------------------------------------------------------------------
#: Seeds of :func:`_degenerate` (from ``np.random.default_rng(seed)``) whose trust-region fits (restarts,
#: budget as given) returned a point outside the box before the fix, by rounding (x + s past a bound).
OVERSHOOTS = [(3, 0, 5), (42, 0, None), (42, 1, None), (191, 0, 5), (242, 0, None)]


@pytest.mark.parametrize("seed,n_restarts,max_evals", OVERSHOOTS)
def test_a_step_that_overshoots_a_bound_by_rounding_is_not_returned(seed, n_restarts, max_evals):
    """The returned point is clipped into the box, and FitResult.lml is a fresh lml there."""
    X, y = _degenerate(np.random.default_rng(seed))
    b = gp_search.Bounds.from_data(X, y)
    res = _fit(X, y, "trust-region-cvxpy", n_restarts, max_evals)
    _assert_in_box(res, b)
    assert res.lml == gp.lml(res.log_params, X, y)[0]


def _fits(count: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    for k in range(count):
        X, y = _degenerate(rng)
        b = gp_search.Bounds.from_data(X, y)
        n_restarts, max_evals = k % 3, (None, 5, 20)[(k // 3) % 3]
        for method in gp_search.METHODS:
            res = _fit(X, y, method, n_restarts, max_evals, seed=k)
            _assert_in_box(res, b)
            assert np.isfinite(res.lml)
            assert res.lml == gp.lml(res.log_params, X, y)[0]


def test_fits_of_degenerate_data_end_inside_the_box():
    """Property, 24 degenerate data sets (seed 2), both methods, 0-2 restarts, budget None, 5 or 20:
    log_params inside the box (<=, no tolerance), lml finite and equal to a fresh lml there."""
    _fits(24, seed=2)


@pytest.mark.slow
def test_many_fits_of_degenerate_data_end_inside_the_box():
    """The same property over 400 data sets (seed 4)."""
    _fits(400, seed=4)
