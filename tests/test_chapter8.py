"""Chapter 8's mechanics: the acquisition variants (sarl_lib.acquisition), the learner's volunteered ratings and
their replay, the query schedule of the baselines, and the capped hyperparameter search (sarl_lib.runs.chapter8).

Learner runs use two policy updates (the tiny profile's scale) so that they take seconds."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sarl_lib import acquisition, gp_search, pibb, tasks
from sarl_lib.experts import ComputerExpert, ExpertConfig
from sarl_lib.learner import Learner, LearnerConfig, run_trial
from sarl_lib.runs import chapter8

VIAPLANE = tasks.TaskConfig(task="viapoint_viaplane")
VIAPOINT = tasks.TaskConfig(task="viapoint")


def multi_cfg(task=VIAPLANE, **kw) -> LearnerConfig:
    return LearnerConfig(task=task, reward="multi", tol=0.01, pibb=pibb.PIBBConfig(n_updates=2), seed=3, **kw)


def expert(task=VIAPLANE) -> ComputerExpert:
    return ComputerExpert(task, ExpertConfig(sigma=0.0032))


# -- the rule and its checks ---------------------------------------------------------------------------------
@pytest.mark.parametrize("kw, words", [
    ({"acquisition": "ucb"}, "'ucb'"),
    ({"random_segment_fraction": 1.0}, "random_segment_fraction"),
    ({"segment_weights": (1.0, 1.0)}, "4 entries"),
    ({"segment_weights": (1.0, -1.0, 1.0, 1.0)}, "segment_weights[1]"),
    ({"acquisition": "random"}, "query_schedule"),
    ({"acquisition": "max_variance", "query_schedule": (1, 1), "random_segment_fraction": 0.1}, "modify EPD"),
])
def test_bad_acquisition_settings_name_the_key(kw, words):
    with pytest.raises(ValueError) as err:
        LearnerConfig(**kw)
    assert words in str(err.value)


def test_config_round_trip_keeps_the_acquisition_fields():
    cfg = multi_cfg(segment_weights=(0.1, 1, 0.1, 1), random_segment_fraction=0.25)
    back = LearnerConfig.from_dict(cfg.to_dict())
    assert back == cfg and back.segment_weights == (0.1, 1.0, 0.1, 1.0)
    sched = LearnerConfig(acquisition="random", query_schedule=(2, 0, 1))
    assert LearnerConfig.from_dict(sched.to_dict()).query_schedule == (2, 0, 1)


# -- select: the pure functions ------------------------------------------------------------------------------
def test_epd_rule_is_the_thesis_argmax_and_threshold():
    rng = np.random.default_rng(0)
    rule = acquisition.Rule(tol=0.5)
    for _ in range(200):
        u = rng.random((10, 4))
        rated = rng.random((10, 4)) < 0.2
        j, s = np.unravel_index(np.argmax(u), u.shape)
        expected = None if rated[j, s] or not u[j, s] > 0.5 else (j, s, "epd")
        assert acquisition.select(u, rated, rule, update=0, asked=0, rng=rng) == expected


def test_weights_multiply_the_values_before_argmax_and_threshold():
    u = np.array([[0.9, 0.5, 0.2, 0.1]])
    rated = np.zeros((1, 4), bool)
    rng = np.random.default_rng(0)
    assert acquisition.select(u, rated, acquisition.Rule(tol=0.3), update=0, asked=0, rng=rng)[:2] == (0, 0)
    rule = acquisition.Rule(tol=0.3, weights=(0.1, 1.0, 0.1, 1.0))  # 0.09, 0.5, 0.02, 0.1
    assert acquisition.select(u, rated, rule, update=0, asked=0, rng=rng)[:2] == (0, 1)
    rule = acquisition.Rule(tol=0.6, weights=(0.1, 1.0, 0.1, 1.0))  # nothing above 0.6 once weighted
    assert acquisition.select(u, rated, rule, update=0, asked=0, rng=rng) is None


def test_random_fraction_is_the_share_of_random_queries():
    rng = np.random.default_rng(1)
    u = np.zeros((10, 4))
    u[2, 1] = 1.0  # EPD always wants rollout 2, segment 1
    rated = np.zeros((10, 4), bool)
    rule = acquisition.Rule(tol=0.1, random_fraction=0.25)
    picks = [acquisition.select(u, rated, rule, update=0, asked=0, rng=rng) for _ in range(4000)]
    share = np.mean([p[2] == "random" for p in picks])
    assert abs(share - 0.25) < 4 * np.sqrt(0.25 * 0.75 / 4000)  # binomial, 4 standard errors
    cells = {(p[0], p[1]) for p in picks if p[2] == "random"}
    assert len(cells) == 40  # uniform over the whole batch x segments
    # EPD says stop: no random query either (random queries come besides EPD's, not instead of its stop)
    assert acquisition.select(u * 0, rated, rule, update=0, asked=0, rng=rng) is None


def test_baselines_follow_the_schedule_and_skip_rated_pairs():
    rng = np.random.default_rng(2)
    std = np.arange(8.0).reshape(4, 2)
    rated = np.zeros((4, 2), bool)
    rated[3, 1] = True  # the largest std is rated: the next one is taken
    mv = acquisition.Rule(kind="max_variance", schedule=(2, 0))
    assert acquisition.select(std, rated, mv, update=0, asked=0, rng=rng) == (3, 0, "max_variance")
    assert acquisition.select(std, rated, mv, update=0, asked=2, rng=rng) is None
    assert acquisition.select(std, rated, mv, update=1, asked=0, rng=rng) is None
    rnd = acquisition.Rule(kind="random", schedule=(1,))
    j, s, how = acquisition.select(std, rated, rnd, update=0, asked=0, rng=rng)
    assert how == "random" and not rated[j, s]
    assert acquisition.select(std, np.ones((4, 2), bool), rnd, update=0, asked=0, rng=rng) is None


def test_computer_weights_and_interrupt_choice():
    assert acquisition.computer_segment_weights(VIAPLANE, 0.1) == (0.1, 1.0, 0.1, 1.0)
    assert acquisition.computer_segment_weights(VIAPOINT, 0.0) == (0.0, 1.0, 0.0, 0.0)
    rng = np.random.default_rng(3)
    trajs = np.stack([np.column_stack([np.linspace(0, 0.5, 800) + d, np.linspace(0.5, 0.3, 800)])
                      for d in (0.0, 0.05, -0.1)])
    seg = np.array([tasks.true_segment_returns(t, VIAPLANE) for t in trajs])
    worst = np.unravel_index(np.argmin(seg), seg.shape)
    pick = acquisition.interrupt_choice(trajs, VIAPLANE, probability=1.0, segmented=True, rng=rng)
    assert pick == (int(worst[0]), int(worst[1]))
    rated = np.zeros((3, 4), bool)
    rated[worst] = True
    second = np.unravel_index(np.argmin(np.where(rated, np.inf, seg)), seg.shape)
    assert acquisition.interrupt_choice(trajs, VIAPLANE, probability=1.0, segmented=True, rng=rng,
                                        rated=rated) == (int(second[0]), int(second[1]))
    assert all(acquisition.interrupt_choice(trajs, VIAPLANE, probability=0.0, segmented=True, rng=rng) is None
               for _ in range(50))
    whole = [tasks.true_return(t, VIAPLANE) for t in trajs]
    assert acquisition.interrupt_choice(trajs, VIAPLANE, probability=1.0, segmented=False,
                                        rng=rng) == (int(np.argmin(whole)), None)


def test_matched_schedule_keeps_the_mean_total():
    class R:
        def __init__(self, its):
            self.queries = [{"iteration": 0}] * 8 + [{"iteration": i} for i in its]
    results = [R([1, 1, 2, 3]), R([1, 3, 3]), R([1, 2])]  # active 4, 3, 2: mean 3
    sched = chapter8.matched_schedule(results, 3)
    assert sum(sched) == 3 and sched[0] == max(sched)  # update 1 (index 0) has the most, 4/3 on average


# -- the learner -------------------------------------------------------------------------------------------------
def test_weights_steer_every_active_query_and_exploration_is_unchanged():
    plain = run_trial(multi_cfg(task=VIAPOINT), expert(VIAPOINT))
    only_seg2 = run_trial(multi_cfg(task=VIAPOINT, segment_weights=(0.0, 1.0, 0.0, 0.0)), expert(VIAPOINT))
    active = [q for q in only_seg2.queries if q["iteration"] > 0]
    assert active and all(q["segment"] == 1 for q in active)
    # the initial demonstrations and the first batch come from the exploration stream alone
    assert [q["rating"] for q in plain.queries if q["iteration"] == 0] == \
        [q["rating"] for q in only_seg2.queries if q["iteration"] == 0]
    np.testing.assert_array_equal(plain.history[0]["validation_traj"], only_seg2.history[0]["validation_traj"])
    assert plain.n_rollouts == only_seg2.n_rollouts


def test_random_fraction_and_schedule_in_the_learner():
    res = run_trial(multi_cfg(random_segment_fraction=0.9), expert())  # ~9 random per EPD query
    how = [q["how"] for q in res.queries if q["iteration"] > 0]
    assert set(how) <= {"epd", "random"} and "random" in how
    sched = (3, 1)
    rnd = run_trial(multi_cfg(acquisition="random", query_schedule=sched), expert())
    per_update = [sum(q["iteration"] == k + 1 for q in rnd.queries) for k in range(2)]
    assert per_update == list(sched) and rnd.n_queries == 32 + sum(sched)


def test_volunteered_rating_is_logged_and_replayed_bit_for_bit():
    cfg = multi_cfg()
    plan = chapter8.Plan(expert(), interrupt_probability=1.0)
    res = chapter8.run_plan(cfg, plan)
    assert res.n_volunteered >= 1
    learner = chapter8._interrupted(cfg, plan)
    vol = [e for e in learner.events if e["event"] == "volunteer"]
    assert len(vol) == res.n_volunteered and set(vol[0]) == {"event", "rollout", "segment", "iteration", "rating"}
    items = [e["rating"] if e["event"] == "tell" else e for e in learner.events if e["event"] in ("tell", "volunteer")]
    again = Learner.replay(cfg, items)
    assert again.events == learner.events
    np.testing.assert_array_equal(again.theta, learner.theta)
    assert [r["rating"] for r in again.rated] == [r["rating"] for r in learner.rated]


def test_volunteer_refuses_bad_input_and_keeps_state():
    learner = Learner(multi_cfg())
    with pytest.raises(ValueError, match="current batch"):  # the initial demonstrations have no batch
        learner.volunteer(0, 1, -0.1)
    while learner.ask().iteration == 0:
        learner.tell(-0.01)
    q, n = learner.ask(), len(learner.events)
    other = next(r for r in learner.batch if r.id != q.rollout_id)
    for args, words in (((other.id, 7, -0.1), "current batch"), ((q.rollout_id, q.segment, -0.1), "pending"),
                        ((other.id, 1, float("nan")), "finite"), ((10_000, 1, -0.1), "current batch")):
        with pytest.raises(ValueError, match=words):
            learner.volunteer(*args)
    assert len(learner.events) == n and learner.ask() == q


def test_capped_search_bounds_the_likelihood_evaluations():
    rng = np.random.default_rng(4)
    X = rng.random((30, 8))
    y = np.sin(X @ rng.random(8)) + 0.01 * rng.standard_normal(30)
    free = gp_search.fit(X, y, rng=rng)
    counts = []
    with chapter8.capped_search(10, counts):
        capped = gp_search.fit(X, y, rng=rng)
    assert capped.n_evals <= 10 < free.n_evals
    assert counts == [(capped.n_evals, True)]
    with chapter8.capped_search(free.n_evals + 50, counts):
        same = gp_search.fit(X, y, rng=rng)
    np.testing.assert_array_equal(same.log_params, free.log_params)
    assert counts[-1] == (free.n_evals, False)
    assert gp_search.fit(X, y, rng=rng).n_evals == free.n_evals  # restored after the block


@pytest.mark.slow
def test_notebook_builds_the_tables_and_figures_on_the_tiny_profile(tmp_path, monkeypatch):
    import pandas as pd
    import papermill

    from sarl_lib.runs import params

    for var, sub in (("SARL_REPORT_DIR", "report"), ("SARL_CACHE_DIR", "cache")):
        monkeypatch.setenv(var, str(tmp_path / sub))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    values = params.resolve(params.paths.PARAMS / "ch8_beyond.yaml", "tiny")
    values |= {"remedy_experiments": ["viaplane_computer"], "random_fractions": [0.25]}  # fewer variants
    (tmp_path / "cwd").mkdir()
    papermill.execute_notebook(str(params.paths.NOTEBOOKS / "ch8_beyond.ipynb"), str(tmp_path / "out.ipynb"),
                               parameters=values, kernel_name="python3", cwd=str(tmp_path / "cwd"),
                               progress_bar=False, execution_timeout=1800)
    tables = tmp_path / "report" / "tables"
    rows = {n: len(pd.read_csv(tables / f"table-8-{n}.csv")) for n in (1, 2, 3)}
    assert rows == {1: 4, 2: 6, 3: 2}  # thesis + random, weights, interrupts; 2 x 3 baselines; thesis + cap
    figures = sorted(p.stem for p in (tmp_path / "report" / "figures").glob("fig-8-*.png"))
    assert len(figures) == 8 and not list((tmp_path / "cwd").iterdir())
