"""EPD (thesis 4-4-1, 5-3) against explicit conditioning, and its basic properties."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sarl_lib import gp, pibb
from sarl_lib.epd import expected_policy_divergence
from sarl_lib.reward_models import MultiGPModel, SingleGPModel

H = 10.0


def smooth_trajs(rng, n):
    """Rollout-like trajectories: a straight path plus a few random smooth bumps, (n, 800, 2)."""
    t = np.linspace(0, 1, 800)
    base = np.stack([0.5 * t, 0.5 - 0.2 * t], axis=1)
    bumps = np.stack([np.sin(np.pi * t * (j + 1)) for j in range(3)], axis=1)  # (800, 3)
    coef = rng.normal(0, 0.05, size=(n, 3, 2))
    return base[None] + np.einsum("tj,njd->ntd", bumps, coef)


def fitted(model, trajs, ratings, segment=None):
    for traj, r in zip(trajs, ratings):
        if isinstance(model, MultiGPModel):
            for s in range(4):
                model = model.add(traj, r if s == 1 else 0.5 * r, s)
        else:
            model = model.add(traj, r)
    return model.refit(None, rng=np.random.default_rng(0), method="lbfgsb")


def true_r(trajs):
    return -np.sum((trajs[:, 299] - np.array([0.3, 0.6])) ** 2, axis=1)


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(3)
    demos, batch = smooth_trajs(rng, 12), smooth_trajs(rng, 10)
    return demos, true_r(demos) + rng.normal(0, 0.004, 12), batch


def test_single_gp_epd_equals_explicit_rank_one_conditioning(data):
    demos, ratings, batch = data
    model = fitted(SingleGPModel.empty(False), demos, ratings)
    u = expected_policy_divergence(model, batch, batch, H)[:, 0]
    Xb = model.inputs(batch)
    current = pibb.weights(model.returns(batch), H)
    for j in range(len(batch)):
        mu, sd = gp.predict(model.gp.post, Xb[j : j + 1])
        kls = []
        for y in (mu[0] + sd[0], mu[0] - sd[0]):
            post = gp.condition(model.gp.post, Xb[j], y)
            new = pibb.weights(gp.predict(post, Xb)[0], H)
            kls.append(np.sum(new * np.log(new / current)))
        assert u[j] == pytest.approx(np.mean(kls), rel=1e-6, abs=1e-12)


def test_epd_is_non_negative_and_vanishes_with_the_predictive_std(data):
    demos, ratings, batch = data
    model = fitted(SingleGPModel.empty(False), demos, ratings)
    u = expected_policy_divergence(model, batch, batch, H)
    assert np.all(u >= 0) and np.any(u > 0)
    # shrink signal and noise std together: the sigma points close in, and EPD goes to 0 with them
    values = []
    for shrink in (1.0, 1e-2, 1e-4):
        lp = model.gp.post.log_params.copy()
        lp[-2:] += np.log(shrink)
        post = gp.posterior(model.gp.X, model.gp.y, lp)
        m = dataclasses.replace(model, gp=dataclasses.replace(model.gp, post=post))
        values.append(expected_policy_divergence(m, batch, batch, H).max())
    # with signal and noise scaled by s the posterior mean is unchanged and the sigma-point shift is
    # proportional to s, so EPD falls like s^2 (1e-8 here); allow two orders of magnitude of slack
    assert values[0] > values[1] > values[2]
    assert values[2] <= 1e-6 * values[0]


def test_multi_gp_epd_alters_only_the_queried_segment(data):
    demos, ratings, batch = data
    model = fitted(MultiGPModel.empty(False), demos, ratings)
    before = [g.post for g in model.gps]
    hyp = model.hypothetical_returns(batch, batch)  # (c, 4, 2, K)
    assert [g.post for g in model.gps] == before  # EPD changed no GP
    X = model.inputs(batch)
    seg_means = np.stack([gp.predict(g.post, X[:, s])[0] for s, g in enumerate(model.gps)])
    for j in (0, 4):
        for s in range(4):
            g = model.gps[s].post
            mu, sd = gp.predict(g, X[j : j + 1, s])
            post = gp.condition(g, X[j, s], mu[0] + sd[0])
            expected = seg_means.sum(axis=0) - seg_means[s] + gp.predict(post, X[:, s])[0]
            np.testing.assert_allclose(hyp[j, s, 0], expected, rtol=1e-8, atol=1e-12)
    u = expected_policy_divergence(model, batch, batch, H)
    assert u.shape == (len(batch), 4) and np.all(u >= 0)
