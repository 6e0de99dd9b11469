"""Tests of sarl_lib.dmp against the original's numbers (facts §3), an independent scalar re-statement of the
integration scheme, closed forms of the basis, and imitation of a minimum-jerk demonstration."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sarl_lib import dmp

CFG = dmp.DMPConfig()
GOAL = np.array(CFG.goal)


def scalar_reference(theta: np.ndarray) -> np.ndarray:
    """The scheme of facts §3 written out with plain floats and the math module (independent of dmp.py)."""
    tau, dt, n = 0.5 / 8.0, 0.01, 800
    c = [math.exp(-25.0 / 3.0 * 0.5 * i / 19) for i in range(20)]
    h = [1.0 / (0.55 * (c[i + 1] - c[i])) ** 2 for i in range(19)] + [0.0]
    h[19] = h[18]
    out = np.empty((n, 2))
    for d, (y0, g) in enumerate(((0.0, 0.5), (0.5, 0.3))):
        y, z, x = y0, 0.0, 1.0
        out[0, d] = y
        for k in range(1, n):
            x = x * (1.0 - 25.0 / 3.0 * tau * dt)
            psi = [math.exp(-0.5 * h[i] * (x - c[i]) ** 2) for i in range(20)]
            f = x * sum(theta[d, i] * psi[i] for i in range(20)) / (sum(psi) + 20e-10)
            zd = tau * (25.0 * (6.25 * (g - y) - z) + f)
            y, z = y + dt * tau * z, z + dt * zd
            out[k, d] = y
    return out


def minimum_jerk_via(t: np.ndarray, start, via, goal, t_via: float, t_end: float) -> np.ndarray:
    """Flash-Hogan minimum-jerk path through a viapoint: two quintics, at rest at both ends, C^4 at t_via."""

    def row(s: float, order: int) -> np.ndarray:  # d^order/ds^order of [1, s, ..., s^5]
        return np.array([math.perm(p, order) * s ** (p - order) if p >= order else 0.0 for p in range(6)])

    out = np.empty((t.size, 2))
    for d in range(2):
        a, b = np.zeros((12, 12)), np.zeros(12)
        rows = [(row(0.0, o), 0, (start[d] if o == 0 else 0.0)) for o in range(3)]
        rows += [(row(t_end - t_via, o), 6, (goal[d] if o == 0 else 0.0)) for o in range(3)]
        rows += [(row(t_via, 0), 0, via[d]), (row(0.0, 0), 6, via[d])]
        for i, (r, off, v) in enumerate(rows):
            a[i, off : off + 6], b[i] = r, v
        for i, o in enumerate(range(1, 5), start=len(rows)):
            a[i, :6], a[i, 6:] = row(t_via, o), -row(0.0, o)
        coef = np.linalg.solve(a, b)
        tt = np.minimum(t, t_end)
        out[:, d] = np.where(
            tt <= t_via, np.polyval(coef[:6][::-1], tt), np.polyval(coef[6:][::-1], tt - t_via)
        )
    return out


def test_theta_zero_reproduces_the_original_reference():
    # facts §3: theta = 0 gives (0.3393, 0.3643) at sample 300 and (0.4931, 0.3028) at the end (4 decimals).
    y = dmp.rollout(np.zeros((2, 20)), CFG)
    assert y.shape == (800, 2)
    np.testing.assert_array_equal(y[0], CFG.start)
    np.testing.assert_allclose(y[299], [0.3393, 0.3643], atol=1e-4)
    np.testing.assert_allclose(y[-1], [0.4931, 0.3028], atol=1e-4)


def test_phase_and_basis_closed_forms():
    x = dmp.phase(CFG)
    assert x[0] == 1.0
    np.testing.assert_allclose(x[-1], 0.01542, atol=1e-5)  # facts §3: x(7.99 s) ~ 0.01542
    np.testing.assert_allclose(x[1:] / x[:-1], 1.0 - 25.0 / 3.0 * 0.0625 * 0.01, rtol=1e-13)
    c, h = dmp.centres(CFG), dmp.widths(CFG)
    np.testing.assert_allclose(c[[0, -1]], [1.0, math.exp(-25.0 / 6.0)], rtol=1e-14)
    np.testing.assert_allclose(np.diff(np.log(c)), -25.0 / 6.0 / 19.0, rtol=1e-12)  # evenly spaced in time
    np.testing.assert_allclose(h[:-1], 1.0 / (0.55 * np.diff(c)) ** 2, rtol=1e-14)
    assert h[-1] == h[-2]
    np.testing.assert_allclose(np.diag(dmp.basis(c, CFG)), 1.0)  # psi_i(c_i) = 1


@pytest.mark.parametrize("seed", [0, 1])
def test_rollout_matches_scalar_statement_of_the_scheme(seed):
    theta = np.random.default_rng(seed).normal(0.0, 100.0, (2, 20))
    np.testing.assert_allclose(dmp.rollout(theta, CFG), scalar_reference(theta), rtol=0, atol=1e-12)


def test_goal_reached_at_8s_within_tolerance():
    # With tau = 0.5/duration the spring-damper is ~7.5 mm short of the goal at 8 s (facts §3); moderate
    # weights (std 10) add a few mm: tolerances 8 mm and 15 mm.
    end0 = dmp.rollout(np.zeros((2, 20)), CFG)[-1]
    assert np.linalg.norm(end0 - GOAL) < 0.008
    thetas = np.random.default_rng(2).normal(0.0, 10.0, (50, 2, 20))
    ends = dmp.rollout_batch(thetas, CFG)[:, -1]
    assert np.max(np.linalg.norm(ends - GOAL, axis=1)) < 0.015


def test_goal_is_the_attractor_past_the_duration():
    # Same tau, four durations: the forcing term fades with the phase and y converges to g (tolerance 1e-6 m).
    thetas = np.concatenate([np.zeros((1, 2, 20)), np.random.default_rng(3).normal(0.0, 100.0, (20, 2, 20))])
    ends = dmp.rollout_batch(thetas, CFG, horizon=3200)[:, -1]
    assert np.max(np.linalg.norm(ends - GOAL, axis=1)) < 1e-6


def test_rollout_batch_is_bit_identical_to_rollout():
    thetas = np.random.default_rng(4).normal(0.0, 100.0, (7, 2, 20))
    batch = dmp.rollout_batch(thetas, CFG)
    assert batch.shape == (7, 800, 2)
    for r in range(7):
        assert np.array_equal(batch[r], dmp.rollout(thetas[r], CFG))
    assert np.array_equal(dmp.rollout_batch(thetas[2:5], CFG), batch[2:5])


def array_form_integrate(f: np.ndarray, cfg: dmp.DMPConfig) -> np.ndarray:
    """The transformation system as elementwise operations on the (n, 2) state, one sample at a time: the
    form ``dmp.integrate`` had before it ran on Python floats."""
    t, g = dmp.tau(cfg), np.asarray(cfg.goal)
    y = np.empty_like(f)
    y_prev = np.broadcast_to(np.asarray(cfg.start), f[:, 0].shape).copy()
    z_prev = np.zeros_like(y_prev)
    y[:, 0] = y_prev
    for k in range(1, f.shape[1]):
        zd = t * (cfg.alpha_z * (cfg.beta_z * (g - y_prev) - z_prev) + f[:, k])
        y_prev = y_prev + cfg.dt * t * z_prev
        z_prev = z_prev + cfg.dt * zd
        y[:, k] = y_prev
    return y


@pytest.mark.parametrize("n, scale", [(1, 100.0), (6, 1e4), (3, 1e-3)])
def test_integrate_is_bit_identical_to_the_array_form(n, scale):
    cfg = dataclasses.replace(CFG, start=(0.1, 0.45), goal=(0.4, 0.35))
    f = dmp.forcing(np.random.default_rng(n).normal(0.0, scale, (n, 2, 20)), cfg)
    assert dmp.integrate(f, cfg).tobytes() == array_form_integrate(f, cfg).tobytes()


def test_fit_inverts_rollout():
    theta = np.random.default_rng(5).normal(0.0, 100.0, (2, 20))
    np.testing.assert_allclose(dmp.fit(dmp.rollout(theta, CFG), CFG), theta, rtol=0, atol=1e-6)


def test_fit_reproduces_a_minimum_jerk_demonstration():
    t = np.arange(800) * 0.01
    demo = minimum_jerk_via(t, CFG.start, (0.3, 0.6), CFG.goal, t_via=2.99, t_end=7.0)
    np.testing.assert_allclose(demo[299], [0.3, 0.6], atol=1e-12)
    y = dmp.rollout(dmp.fit(demo, CFG), CFG)
    # 20 basis functions per coordinate: the path is reproduced to 0.1 mm everywhere (measured 4.5e-5 m).
    assert np.max(np.linalg.norm(y - demo, axis=1)) < 1e-4


def test_config_is_frozen_keyword_only_and_validated():
    with pytest.raises(TypeError):
        dmp.DMPConfig(20)  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        CFG.dt = 0.02  # type: ignore[misc]
    with pytest.raises(ValueError, match="dt"):
        dmp.DMPConfig(dt=-0.01)
    with pytest.raises(ValueError, match="n_basis"):
        dmp.DMPConfig(n_basis=1)
    with pytest.raises(ValueError, match="shape"):
        dmp.rollout(np.zeros((20, 2)), CFG)
    assert dmp.tau(CFG) == 0.0625 and dmp.n_samples(CFG) == 800
