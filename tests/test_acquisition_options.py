"""The learner's acquisition options beyond the thesis (thesis 7-3 remedies and baselines): random segment
queries from their own stream, segment weights on the acquisition values, budgeted random / max-variance
baselines, and volunteered ratings replayed bit for bit. Tiny settings (few updates, L-BFGS-B search)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sarl_lib import dmp, pibb, seeding, tasks
from sarl_lib.experts import ComputerExpert, ExpertConfig, objective_weights, worst_segment
from sarl_lib.learner import Learner, LearnerConfig


def reference_only(thetas, cfg):
    """A simulator without the arm: the DMP reference itself."""
    return dmp.rollout_batch(thetas, cfg.dmp)


def tiny(reward="multi", **options) -> LearnerConfig:
    return LearnerConfig(
        task=tasks.TaskConfig(task="viapoint"),
        reward=reward,
        tol=1e-4,
        n_initial=3,
        pibb=pibb.PIBBConfig(n_updates=3),
        gp_method="lbfgsb",
        seed=5,
        **options,
    )


def run(cfg, volunteer_at=None):
    """Answer every query with the computer expert; optionally volunteer once (see the test)."""
    learner = Learner(cfg, simulate=reference_only)
    expert, rng = ComputerExpert(cfg.task, ExpertConfig(sigma=0.004)), seeding.stream(cfg.seed, "expert")
    while (q := learner.ask()) is not None:
        if (
            volunteer_at is not None
            and q.iteration >= 1
            and not any(e["event"] == "volunteer" for e in learner.events)
        ):
            volunteer_at(learner, q)
        learner.tell(expert.rate(q, rng=rng))
    return learner


def test_default_options_are_left_out_of_stored_configs_and_old_configs_still_load():
    cfg = tiny()
    data = cfg.to_dict()
    assert not {
        "acquisition",
        "random_segment_fraction",
        "segment_weights",
        "queries_per_update",
        "gp_max_iter",
        "gp_max_evals",
    } & set(data)
    assert LearnerConfig.from_dict(data) == cfg
    other = tiny(acquisition="max_variance", random_segment_fraction=0.2, segment_weights=(1, 0.1, 1, 0.1))
    assert other.segment_weights == (1.0, 0.1, 1.0, 0.1)
    assert LearnerConfig.from_dict(other.to_dict()) == other
    with pytest.raises(ValueError, match="'ucb'"):
        tiny(acquisition="ucb")
    with pytest.raises(ValueError, match="random_segment_fraction"):
        tiny(random_segment_fraction=1.5)
    with pytest.raises(ValueError, match="4 weight"):
        tiny(segment_weights=(1.0, 1.0))


def test_random_segment_queries_follow_their_own_stream_and_leave_the_exploration_noise():
    f = 0.4
    plain, noisy = run(tiny()), run(tiny(random_segment_fraction=f))
    # replay the acquisition stream over the recorded passes: a pass is random exactly when its draw < f
    rng = seeding.stream(noisy.cfg.seed, "acquisition")
    rated = {(q.rollout, q.segment) for q in noisy.queries if q.iteration == 0}
    n_random = n_passes = 0
    for u in noisy.updates:
        for p in u.passes:
            free = [(j, s) for j, rid in enumerate(u.batch) for s in range(4) if (rid, s) not in rated]
            if rng.random() < f and free:
                assert p.decision == "random" and p.nominee == free[int(rng.integers(len(free)))]
                n_random += 1
            else:
                assert p.decision != "random"
            if p.query is not None:
                rated.add((u.batch[p.nominee[0]], p.nominee[1]))
            n_passes += 1
    assert n_random > 0 and n_random < n_passes
    assert sum(q.source == "random" for q in noisy.queries) == n_random
    assert all(q.value is None for q in noisy.queries if q.source == "random")
    # the exploration noise is its own stream: D_0 and the first batch (at theta_0) are the same rollouts
    first = len(plain.updates[0].batch) + plain.cfg.n_initial
    for i in range(first):
        np.testing.assert_array_equal(plain.rollouts[i].theta, noisy.rollouts[i].theta)


def test_segment_weights_multiply_the_acquisition_values_before_the_choice():
    weights = objective_weights(tasks.TaskConfig(task="viapoint"), floor=0.25)
    assert weights == (0.25, 1.0, 0.25, 0.25)
    plain, weighted = run(tiny()), run(tiny(segment_weights=weights))
    a, b = plain.updates[0].passes[0], weighted.updates[0].passes[0]  # same model (D_0) in both runs
    np.testing.assert_array_equal(b.values, a.values * np.asarray(weights))
    for u in weighted.updates:
        for p in u.passes:
            assert p.nominee == np.unravel_index(np.argmax(p.values), p.values.shape)


@pytest.mark.parametrize("acquisition", ["random", "max_variance"])
def test_the_baselines_ask_their_budget_of_unrated_rollout_segments(acquisition):
    learner = run(tiny(acquisition=acquisition, queries_per_update=2.0))
    rated = {(q.rollout, q.segment) for q in learner.queries if q.iteration == 0}
    for u in learner.updates:
        asked = [p for p in u.passes if p.decision == "asked"]
        assert len(asked) == 2 and u.passes[-1].decision == "budget spent"
        for p in asked:
            free = [(j, s) for j, rid in enumerate(u.batch) for s in range(4) if (rid, s) not in rated]
            assert p.nominee in free
            if acquisition == "max_variance":
                assert p.values[p.nominee] == max(p.values[j, s] for j, s in free)
            rated.add((u.batch[p.nominee[0]], p.nominee[1]))


@pytest.mark.parametrize("reward", ["single", "multi"])
def test_a_volunteered_rating_is_logged_and_replayed_bit_for_bit(reward):
    cfg = tiny(reward)
    task = cfg.task

    def volunteer(learner, q):
        with pytest.raises(ValueError, match="rated already"):
            learner.volunteer(0, None if reward == "single" else 0, 0.0)  # rollout 0 is in D_0
        events = list(learner.events)
        candidates = [
            rid
            for rid in learner.rollouts
            if (rid, None) not in {(r.rollout, r.segment) for r in learner.queries}
        ]
        if reward == "single":
            rid, seg = candidates[-1], None
        else:
            ids = learner.current_batch
            assert len(ids) == 10 and q.rollout_id in ids  # n_first = 10; later n_new + n_reuse = 10
            j, seg = worst_segment(np.stack([learner.rollouts[i].traj for i in ids]), task)
            rid = ids[j]
            if (rid, seg) in {(r.rollout, r.segment) for r in learner.queries}:
                seg = (seg + 1) % 4
        assert learner.events == events  # a refused volunteer left the log alone
        rating = (
            tasks.true_return(learner.rollouts[rid].traj, task)
            if seg is None
            else float(tasks.true_segment_returns(learner.rollouts[rid].traj, task)[seg])
        )
        learner.volunteer(rid, seg, rating)
        assert learner.ask() is q  # the pending query stays pending

    original = run(cfg, volunteer_at=volunteer)
    assert original.current_batch == ()
    assert original.updates[0].batch and set(original.updates[-1].batch) <= set(original.rollouts)
    (event,) = [e for e in original.events if e["event"] == "volunteer"]
    assert [q.source for q in original.queries].count("volunteered") == 1
    ratings = [e["rating"] for e in original.events if e["event"] == "tell"]
    again = Learner.replay(cfg, ratings, volunteered=[event], simulate=reference_only)
    assert again.events == original.events
    assert np.array_equal(again.theta, original.theta)
    assert [dataclasses.astuple(q) for q in again.queries] == [
        dataclasses.astuple(q) for q in original.queries
    ]
    for a, b in zip(again.history, original.history):
        assert np.array_equal(a.traj, b.traj) and a.model_return == b.model_return


def test_volunteering_is_refused_outside_a_policy_update():
    learner = Learner(tiny("single"), simulate=reference_only)
    with pytest.raises(ValueError, match="only while a query of a policy update"):
        learner.volunteer(0, None, 0.1)
    assert not any(e["event"] == "volunteer" for e in learner.events)


def test_a_search_cap_reaches_the_hyperparameter_search():
    """gp_max_iter = 1 stops each search after one iteration: the model differs from the uncapped one."""
    capped, free = run(tiny("single", gp_max_iter=1)), run(tiny("single"))
    assert capped.history[1].model_return != free.history[1].model_return
    assert capped.updates[0].passes[0].values.tolist() != free.updates[0].passes[0].values.tolist()


def test_an_evaluation_budget_ends_searches_and_the_learner_says_which():
    """gp_max_evals = 3 ends every search of a first fit (the data-driven start is never stationary);
    without it no search stops on the budget. One stop per GP refitted."""
    capped, free = run(tiny("single", gp_max_evals=3)), run(tiny("single"))
    assert capped.search_stops and free.search_stops
    assert capped.search_stops.count("max_evals") >= 1 and "max_evals" not in free.search_stops
    assert capped.history[-1].model_return != free.history[-1].model_return
    multi = run(tiny("multi"))
    assert (
        len(multi.search_stops) >= 4
    )  # the four segment GPs fitted on the initial ratings, then one per query
    with pytest.raises(ValueError, match="gp_max_evals"):
        tiny("single", gp_max_evals=1)
