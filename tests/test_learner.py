"""The ask/tell contract, the event log and replay (thesis Alg. 2 / Alg. 3 as one loop)."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from sarl_lib import dmp, pibb, tasks
from sarl_lib.experts import ComputerExpert, ExpertConfig
from sarl_lib.learner import Learner, LearnerConfig, TrialResult, run_trial


def small_config(reward: str, *, task: str = "viapoint", n_updates: int = 3, seed: int = 7) -> LearnerConfig:
    """A short run: few updates and initial demonstrations, same loop as the thesis-scale one."""
    return LearnerConfig(
        task=tasks.TaskConfig(task=task),
        reward=reward,
        tol=1e-3,
        n_initial=3,
        pibb=pibb.PIBBConfig(n_updates=n_updates),
        seed=seed,
    )


def rate_all(learner: Learner, expert: ComputerExpert, seed: int = 0) -> list[float]:
    rng = np.random.default_rng(seed)
    ratings = []
    while (q := learner.ask()) is not None:
        ratings.append(expert.rate(q, rng=rng))
        learner.tell(ratings[-1])
    return ratings


def expert_for(cfg: LearnerConfig) -> ComputerExpert:
    return ComputerExpert(cfg.task, ExpertConfig(sigma=0.004))


def test_ask_is_idempotent_and_initial_queries_cover_every_segment():
    cfg = small_config("multi")
    learner = Learner(cfg)
    first = learner.ask()
    assert learner.ask() is first
    assert (first.index, first.segment, first.iteration) == (0, 0, 0)
    seen = []
    for _ in range(cfg.n_initial * 4):
        q = learner.ask()
        seen.append((q.rollout_id, q.segment))
        learner.tell(0.0)
    assert seen == [(r, s) for r in range(cfg.n_initial) for s in range(4)]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "0.5", None, True])
def test_tell_refuses_non_finite_or_non_numbers_and_keeps_state(bad):
    learner = Learner(small_config("single"))
    events_before = list(learner.events)
    pending = learner.ask()
    with pytest.raises(ValueError):
        learner.tell(bad)
    assert learner.events == events_before
    assert learner.ask() is pending


def test_tell_refuses_an_answer_to_a_query_that_was_not_asked():
    learner = Learner(small_config("single"))
    with pytest.raises(ValueError, match="pending query is 0"):
        learner.tell(0.1, query_index=1)
    learner.tell(0.1, query_index=0)
    assert learner.ask().index == 1


def test_tell_after_done_is_refused():
    cfg = small_config("true")
    learner = Learner(cfg)
    assert learner.ask() is None and learner.done
    with pytest.raises(ValueError, match="done"):
        learner.tell(0.0)


def test_events_log_every_ask_and_tell_in_order():
    cfg = small_config("single")
    learner = Learner(cfg)
    rate_all(learner, expert_for(cfg))
    kinds = [e["event"] for e in learner.events]
    assert kinds[-1] == "done"
    asks = [e for e in learner.events if e["event"] == "ask"]
    tells = [e for e in learner.events if e["event"] == "tell"]
    assert len(asks) == len(tells) == learner.n_queries
    assert [e["query"] for e in tells] == list(range(learner.n_queries))
    # every tell directly follows the ask of the same query
    for i, e in enumerate(learner.events[:-1]):
        if e["event"] == "tell":
            assert learner.events[i - 1]["event"] == "ask"
            assert learner.events[i - 1]["query"] == e["query"]


@pytest.mark.parametrize("reward", ["single", "multi"])
def test_replayed_log_gives_the_final_policy_bit_for_bit(reward):
    cfg = small_config(reward)
    original = Learner(cfg)
    ratings = rate_all(original, expert_for(cfg))
    replayed = Learner.replay(cfg, ratings)
    assert replayed.done
    assert np.array_equal(original.theta, replayed.theta)
    assert original.events == replayed.events
    for a, b in zip(original.history, replayed.history):
        assert np.array_equal(a.traj, b.traj)


def test_replay_refuses_more_ratings_than_queries():
    cfg = small_config("single", n_updates=1)
    learner = Learner(cfg)
    ratings = rate_all(learner, expert_for(cfg))
    with pytest.raises(ValueError, match="session ended"):
        Learner.replay(cfg, ratings + [0.0])


def test_queries_are_never_repeated_for_the_same_rollout_and_segment():
    cfg = small_config("multi", n_updates=4)
    learner = Learner(cfg)
    rate_all(learner, expert_for(cfg))
    keys = [(q.rollout, q.segment) for q in learner.queries]
    assert len(keys) == len(set(keys))
    # queries during learning were above the EPD threshold
    assert all(q.value > cfg.tol for q in learner.queries if q.iteration > 0)


def test_run_trial_counts_rollouts_and_queries_like_the_thesis():
    cfg = small_config("single", n_updates=3)
    result = run_trial(cfg, expert_for(cfg))
    assert isinstance(result, TrialResult)
    # n_initial demonstrations + 10 + 5 per later update (Table 6-1, facts §4.4)
    assert result.n_rollouts == cfg.n_initial + 10 + 5 * (cfg.pibb.n_updates - 1)
    assert result.n_initial_queries == cfg.n_initial
    assert result.n_queries >= cfg.n_initial
    assert len(result.history) == cfg.pibb.n_updates + 1
    assert result.viapoint_distance == pytest.approx(tasks.viapoint_distance(result.final_traj))


def test_pibb_baseline_asks_nothing_and_improves_the_true_return():
    cfg = dataclasses.replace(small_config("true", n_updates=8), n_initial=8)
    result = run_trial(cfg, expert=None)
    assert result.n_queries == 0
    returns = [h.true_return for h in result.history]
    assert returns[-1] > returns[0]


def test_config_round_trip_and_strict_keys():
    cfg = small_config("multi", task="viapoint_viaplane")
    assert LearnerConfig.from_dict(cfg.to_dict()) == cfg
    bad = cfg.to_dict()
    bad["tolerance"] = 0.1
    with pytest.raises(ValueError, match="tolerance"):
        LearnerConfig.from_dict(bad)
    bad = cfg.to_dict()
    bad["reward"] = "double"
    with pytest.raises(ValueError, match="double"):
        LearnerConfig.from_dict(bad)


def test_config_from_dict_refuses_a_missing_key():
    data = small_config("single").to_dict()
    del data["pibb"]["h"]
    with pytest.raises(ValueError, match="missing key in LearnerConfig.pibb: h"):
        LearnerConfig.from_dict(data)


def reference_only(thetas, cfg):
    """A simulator without the arm: the DMP reference itself (the plant tracks it closely)."""
    return dmp.rollout_batch(thetas, cfg.dmp)


@pytest.mark.parametrize("reward", ["single", "multi"])
def test_update_records_hold_the_batch_passes_queries_and_weights(reward):
    cfg = small_config(reward, n_updates=4)
    learner = Learner(cfg, simulate=reference_only)
    rate_all(learner, expert_for(cfg))
    updates, kept = learner.updates, ()
    assert [u.iteration for u in updates] == list(range(cfg.pibb.n_updates))
    assert [h.iteration for h in learner.history] == list(range(cfg.pibb.n_updates + 1))
    for u in updates:
        n_new = cfg.pibb.n_first if u.iteration == 0 else cfg.pibb.n_new
        assert u.batch[n_new:] == kept and u.reused == (False,) * n_new + (True,) * len(kept)
        assert set(u.batch[:n_new]) == set(range(min(u.batch[:n_new]), min(u.batch[:n_new]) + n_new))
        np.testing.assert_array_equal(u.weights, pibb.weights(u.returns, cfg.pibb.h))
        assert u.kept == tuple(u.batch[i] for i in pibb.select_reuse(u.returns, cfg.pibb.n_reuse))
        assert u.passes and u.passes[-1].decision != "asked"
        asked = [p.query for p in u.passes if p.decision == "asked"]
        assert tuple(asked) == u.queries and all(
            learner.queries[i].iteration == u.iteration + 1 for i in asked
        )
        for p in u.passes:  # the arg max of each pass, and the value the rated query carries
            assert p.nominee == np.unravel_index(np.argmax(p.values), p.values.shape)
            if p.query is not None:
                assert learner.queries[p.query].value == p.values[p.nominee]
        kept = u.kept
    trajs = np.stack([learner.rollouts[i].traj for i in updates[-1].batch])
    np.testing.assert_array_equal(updates[-1].returns, learner.model.returns(trajs))
    assert [q.query for q in learner.queries] == list(range(learner.n_queries))


def test_records_are_read_by_attribute_only():
    cfg = small_config("single", n_updates=2)
    learner = Learner(cfg, simulate=reference_only)
    rate_all(learner, expert_for(cfg))
    h, q = learner.history[-1], learner.queries[-1]
    assert h.model_return is not None and h.model_segment_returns is None  # the single GP has no segments
    assert q.segment is None and q.value is not None and q.source == "acquisition"
    for record in (h, q):
        with pytest.raises(TypeError):
            record["iteration"]
    assert not hasattr(learner, "rated")
    baseline = Learner(small_config("true", n_updates=1), simulate=reference_only)
    assert baseline.history[0].model_return is None and baseline.history[0].model_std is None


def test_a_simulator_passed_in_is_the_only_one_used_and_runs_with_one_blas_thread():
    from threadpoolctl import threadpool_info

    seen = []

    def spy(thetas, cfg):
        seen.append({p["internal_api"]: p["num_threads"] for p in threadpool_info()})
        return reference_only(thetas, cfg)

    cfg = small_config("single", n_updates=2)
    learner = Learner(cfg, simulate=spy)
    rate_all(learner, expert_for(cfg))
    # D_0, then per update its batch and its validation rollout, and the final validation rollout
    assert len(seen) == 1 + 2 * cfg.pibb.n_updates + 1
    assert all(n == 1 for pools in seen for n in pools.values()) and any(seen)
    np.testing.assert_array_equal(learner.history[-1].traj, reference_only(learner.theta[None], cfg)[0])


def test_the_learner_never_touches_pybullet_when_given_a_simulator():
    """pybullet made unimportable: the learner imports and runs with a simulator passed in, and nothing it
    imports loads pybullet."""
    code = textwrap.dedent("""
        import sys
        sys.modules["pybullet"] = None  # any "import pybullet" now raises ImportError
        from sarl_lib import dmp, pibb, tasks
        from sarl_lib.learner import LearnerConfig, run_trial
        from sarl_lib.experts import ComputerExpert, ExpertConfig
        cfg = LearnerConfig(
            task=tasks.TaskConfig(task="viapoint"), n_initial=3, pibb=pibb.PIBBConfig(n_updates=1)
        )
        simulate = lambda t, c: dmp.rollout_batch(t, c.dmp)
        r = run_trial(cfg, ComputerExpert(cfg.task, ExpertConfig()), simulate=simulate)
        print(r.n_rollouts, sys.modules["pybullet"])
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["13", "None"]
