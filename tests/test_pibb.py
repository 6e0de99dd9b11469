"""Tests of sarl_lib.pibb: properties of the weights (Algorithm 1 lines 13-15), the update (lines 17-18, facts
§4.3), reuse, sampling, annealing, KL closed forms, and a PI^BB loop on a 40-D quadratic."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sarl_lib import pibb

CFG = pibb.PIBBConfig()


@pytest.mark.parametrize("seed", range(20))
def test_weights_sum_to_one_and_are_shift_and_scale_invariant(seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(2, 15))
    spread = 10.0 ** rng.uniform(-3, 3)
    returns = rng.normal(0.0, spread, k)
    # the shift is kept within 100 spreads: a larger one only measures cancellation in R + shift
    shift, scale = rng.normal(0.0, 30.0 * spread), 10.0 ** rng.uniform(-3, 3)
    p = pibb.weights(returns, 10.0)
    assert p.shape == (k,) and np.all(p > 0)
    np.testing.assert_allclose(p.sum(), 1.0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(pibb.weights(scale * returns + shift, 10.0), p, rtol=1e-9, atol=0)
    # best return -> largest weight; best/worst weight ratio is exp(h) (relative returns span [0, 1]).
    assert np.argmax(p) == np.argmax(returns)
    np.testing.assert_allclose(p.max() / p.min(), math.exp(10.0), rtol=1e-9)


def test_weights_closed_form_and_degenerate_cases():
    # returns (0, 1, 0.5): relative returns (0, 1, 0.5) -> P ∝ exp(10 * (0, 1, 0.5)).
    e = np.exp(10.0 * np.array([0.0, 1.0, 0.5]))
    np.testing.assert_allclose(pibb.weights(np.array([0.0, 1.0, 0.5]), 10.0), e / e.sum(), rtol=1e-13)
    np.testing.assert_allclose(pibb.weights(np.full(6, -0.3), 10.0), np.full(6, 1 / 6), rtol=1e-15)
    np.testing.assert_allclose(pibb.weights(np.array([3.0, -2.0]), 0.0), [0.5, 0.5])
    for bad in (np.array([0.0, np.nan]), np.array([np.inf, 1.0]), np.array([])):
        with pytest.raises(ValueError):
            pibb.weights(bad, 10.0)


def test_update_is_the_weighted_mean_of_the_samples_whatever_the_current_theta():
    # delta = sum_k P_k (theta_k - theta), so theta_new = sum_k P_k theta_k for any current theta (facts §4.3:
    # reused samples contribute their offset from the current mean, not their stored noise).
    rng = np.random.default_rng(7)
    samples, returns = rng.normal(size=(10, 40)), rng.normal(size=10)
    expected = pibb.weights(returns, 10.0) @ samples
    for theta in (np.zeros(40), rng.normal(5.0, 3.0, 40)):
        new, diag = pibb.update(theta, samples, returns, 10.0)
        np.testing.assert_allclose(new, expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(diag["step_norm"], np.linalg.norm(expected - theta), rtol=1e-12)
    assert diag["weights"].shape == (10,)


def test_update_diagnostics_closed_forms():
    theta, samples = np.zeros(2), np.array([[1.0, 0.0], [0.0, 1.0]])
    new, diag = pibb.update(theta, samples, np.array([2.0, 2.0]), 10.0)
    np.testing.assert_allclose(new, [0.5, 0.5])
    np.testing.assert_allclose(diag["entropy"], math.log(2.0))
    np.testing.assert_allclose(diag["ess"], 2.0)
    np.testing.assert_allclose(diag["step_norm"], math.sqrt(0.5))
    with pytest.raises(ValueError, match="shape"):
        pibb.update(np.zeros(3), samples, np.array([1.0, 2.0]), 10.0)


def test_select_reuse_takes_the_highest_returns_best_first_with_stable_ties():
    returns = np.array([0.1, 0.5, -1.0, 0.5, 0.3, 0.5])
    np.testing.assert_array_equal(pibb.select_reuse(returns, 4), [1, 3, 5, 4])
    assert pibb.select_reuse(returns, 0).size == 0
    with pytest.raises(ValueError, match="n_reuse"):
        pibb.select_reuse(returns, 7)


def test_sample_has_the_requested_mean_and_std():
    theta = np.array([1.0, -2.0, 3.0])
    x = pibb.sample(theta, 20000, 5.0, rng=np.random.default_rng(8))
    assert x.shape == (20000, 3)
    np.testing.assert_allclose(x.mean(axis=0), theta, atol=4 * 5.0 / math.sqrt(20000))
    np.testing.assert_allclose(x.std(axis=0, ddof=1), 5.0, rtol=0.03)
    a = pibb.sample(theta, 4, 5.0, rng=np.random.default_rng(9))
    np.testing.assert_array_equal(a, pibb.sample(theta, 4, 5.0, rng=np.random.default_rng(9)))
    np.testing.assert_array_equal(
        pibb.sample(theta, 4, 0.0, rng=np.random.default_rng(9)), np.tile(theta, (4, 1))
    )


def test_exploration_std_anneals_to_the_floor():
    assert pibb.exploration_std(CFG, 0) == 100.0
    np.testing.assert_allclose(pibb.exploration_std(CFG, 44), 100.0 * 0.95**44, rtol=1e-14)  # 10.47
    assert pibb.exploration_std(CFG, 45) == pytest.approx(10.0)  # clamp binds from update 45 (facts §4.1)
    assert CFG.exploration_std(48) == pytest.approx(10.0)
    with pytest.raises(ValueError, match="k"):
        pibb.exploration_std(CFG, -1)


def _pibb_on_quadratic(cfg: pibb.PIBBConfig, n_updates: int, seed: int) -> tuple[float, float]:
    """The PI^BB loop (facts §4.1: n_first new, then n_new new + n_reuse best of the previous batch)."""
    rng = np.random.default_rng(seed)
    target = rng.uniform(-100.0, 100.0, 40)

    def ret(x):
        return -np.sum((x - target) ** 2, axis=-1)

    theta = np.zeros(40)
    samples = pibb.sample(theta, cfg.n_first, pibb.exploration_std(cfg, 0), rng=rng)
    returns = ret(samples)
    for k in range(n_updates):
        theta, _ = pibb.update(theta, samples, returns, cfg.h)
        keep = pibb.select_reuse(returns, cfg.n_reuse)
        new = pibb.sample(theta, cfg.n_new, pibb.exploration_std(cfg, k + 1), rng=rng)
        samples, returns = np.concatenate([new, samples[keep]]), np.concatenate([ret(new), returns[keep]])
    return float(np.linalg.norm(target)), float(np.linalg.norm(theta - target))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pibb_loop_minimises_a_40d_quadratic(seed):
    # Slower annealing and a lower floor than Table 6-1 so that the loop can converge: from ~380 to < 1
    # (measured 0.28-0.47 over six seeds), i.e. the minimum to 0.3 % of the initial distance.
    cfg = pibb.PIBBConfig(anneal=0.98, min_anneal=1e-4)
    d0, d = _pibb_on_quadratic(cfg, 400, seed)
    assert d0 > 300 and d < 1.0


def test_pibb_loop_with_table_6_1_settings_makes_progress_in_49_updates():
    # Table 6-1 settings, 49 updates (facts §4.4): the squared distance at least halves (measured 0.19-0.42).
    d0, d = _pibb_on_quadratic(CFG, CFG.n_updates, 0)
    assert (d / d0) ** 2 < 0.5


def test_kl_divergence_closed_forms_and_properties():
    p, q = np.array([0.5, 0.5]), np.array([0.25, 0.75])
    np.testing.assert_allclose(pibb.kl_divergence(p, q), 0.5 * math.log(2.0) + 0.5 * math.log(2.0 / 3.0))
    np.testing.assert_allclose(pibb.kl_divergence(np.array([1.0, 0.0]), p), math.log(2.0))  # 0 log 0 = 0
    assert pibb.kl_divergence(p, np.array([1.0, 0.0])) == math.inf
    rng = np.random.default_rng(10)
    for _ in range(50):
        a, b = rng.dirichlet(np.ones(10)), rng.dirichlet(np.ones(10))
        assert pibb.kl_divergence(a, b) > 0
        assert pibb.kl_divergence(a, a) == 0.0
    with pytest.raises(ValueError):
        pibb.kl_divergence(np.array([0.5, 0.6]), p)


@pytest.mark.parametrize(
    "field,value",
    [
        ("n_new", 0),
        ("n_first", 2.5),
        ("std", -1.0),
        ("anneal", 1.5),
        ("min_anneal", float("nan")),
        ("h", -1.0),
        ("n_reuse", 11),
        ("n_updates", -1),
    ],
)
def test_config_validation_names_the_field_and_value(field, value):
    with pytest.raises(ValueError, match=field) as info:
        pibb.PIBBConfig(**{field: value})
    assert repr(value) in str(info.value)


def test_config_is_frozen_keyword_only_with_table_6_1_defaults():
    assert (
        CFG.n_first,
        CFG.n_new,
        CFG.n_reuse,
        CFG.std,
        CFG.anneal,
        CFG.min_anneal,
        CFG.h,
        CFG.n_updates,
    ) == (10, 5, 5, 100.0, 0.95, 0.1, 10.0, 49)
    with pytest.raises(TypeError):
        pibb.PIBBConfig(10)  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        CFG.h = 1.0  # type: ignore[misc]
