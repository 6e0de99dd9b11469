"""Computer, simulated-human and replay experts (thesis 6-1-1, facts §2.3, §8.5)."""

from __future__ import annotations

import numpy as np
import pytest

from sarl_lib import tasks
from sarl_lib.experts import ComputerExpert, ExpertConfig, ReplayExpert, SimulatedHumanExpert
from sarl_lib.learner import Query


def straight(offset=0.0):
    t = np.linspace(0, 1, 800)
    return np.stack([0.5 * t, 0.5 - 0.2 * t + offset], axis=1)


VIA = tasks.TaskConfig(task="viapoint")
BOTH = tasks.TaskConfig(task="viapoint_viaplane")


def q(traj, segment=None):
    return Query(0, 0, segment, 0, traj)


def test_gaussian_noise_has_the_configured_std_and_zero_mean():
    expert = ComputerExpert(VIA, ExpertConfig(sigma=0.004, noise="gaussian"))
    rng = np.random.default_rng(0)
    truth = tasks.true_return(straight(), VIA)
    noise = np.array([expert.rate(q(straight()), rng=rng) for _ in range(4000)]) - truth
    # std of the sample std for n=4000 is sigma/sqrt(2n) = 4.5e-5; allow 4 of those
    assert noise.std(ddof=1) == pytest.approx(0.004, abs=1.8e-4)
    assert abs(noise.mean()) < 4 * 0.004 / np.sqrt(4000)


def test_uniform_noise_is_the_originals_biased_u01():
    expert = ComputerExpert(VIA, ExpertConfig(sigma=0.004, noise="uniform"))
    rng = np.random.default_rng(1)
    truth = tasks.true_return(straight(), VIA)
    noise = np.array([expert.rate(q(straight()), rng=rng) for _ in range(4000)]) - truth
    assert noise.min() >= 0 and noise.max() <= 0.004
    assert noise.mean() == pytest.approx(0.002, abs=1e-4)


def test_segments_without_objective_are_exactly_zero():
    expert = ComputerExpert(VIA, ExpertConfig(sigma=0.004))
    rng = np.random.default_rng(2)
    assert [expert.rate(q(straight(), s), rng=rng) for s in (0, 2, 3)] == [0.0, 0.0, 0.0]
    both = ComputerExpert(BOTH, ExpertConfig(sigma=0.0032))
    assert [both.rate(q(straight(), s), rng=rng) for s in (0, 2)] == [0.0, 0.0]
    assert both.rate(q(straight(), 3), rng=rng) != pytest.approx(0.0, abs=1e-9)


def test_simulated_human_is_monotone_in_the_true_return_and_on_its_own_scale():
    expert = SimulatedHumanExpert(VIA, ExpertConfig(kind="simulated_human", sigma=0.0))
    rng = np.random.default_rng(3)
    offsets = [0.4, 0.2, 0.1, 0.05, 0.0]  # moving the path up towards the viapoint
    ratings = [expert.rate(q(straight(o)), rng=rng) for o in offsets]
    dists = [tasks.viapoint_distance(straight(o)) for o in offsets]
    order = np.argsort(dists)
    assert all(0.0 <= r <= 10.0 for r in ratings)
    assert list(np.array(ratings)[order]) == sorted(ratings, reverse=True)
    assert expert.rate(q(straight(), 0), rng=rng) == 0.0
    noisy = SimulatedHumanExpert(VIA, ExpertConfig(kind="simulated_human", sigma=0.3))
    values = [noisy.rate(q(straight(0.1)), rng=rng) for _ in range(50)]
    assert len(set(values)) > 1 and all(round(v, 1) == v for v in values)


def test_replay_expert_answers_in_order_and_refuses_extra_queries():
    expert = ReplayExpert([1.0, 2.5])
    assert [expert.rate(q(straight())), expert.rate(q(straight()))] == [1.0, 2.5]
    with pytest.raises(ValueError, match="2 ratings"):
        expert.rate(q(straight()))


def test_replay_expert_checks_the_recorded_queries():
    recorded = [Query(0, 3, None, 0, straight()).describe()]
    expert = ReplayExpert([1.0], queries=recorded)
    with pytest.raises(ValueError, match="mismatch"):
        expert.rate(Query(0, 4, None, 0, straight()))
    assert expert.rate(Query(0, 3, None, 0, straight())) == 1.0
