"""Chapter 8's mechanics: the acquisition variants (sarl_lib.acquisition), the learner's volunteered ratings and
their replay, the query schedule of the baselines, and the capped hyperparameter search (sarl_lib.runs.chapter8).

Learner runs use two policy updates (the tiny profile's scale) so that they take seconds."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sarl_lib import pibb, tasks
from sarl_lib.experts import ComputerExpert, ExpertConfig
from sarl_lib.learner import Learner, LearnerConfig, run_trial
from sarl_lib.runs import chapter8

VIAPLANE = tasks.TaskConfig(task="viapoint_viaplane")
VIAPOINT = tasks.TaskConfig(task="viapoint")


def multi_cfg(task=VIAPLANE, **kw) -> LearnerConfig:
    return LearnerConfig(task=task, reward="multi", tol=0.01, pibb=pibb.PIBBConfig(n_updates=2), seed=3, **kw)


def expert(task=VIAPLANE) -> ComputerExpert:
    return ComputerExpert(task, ExpertConfig(sigma=0.0032))


def test_config_round_trip_keeps_the_acquisition_fields():
    cfg = multi_cfg(segment_weights=(0.1, 1, 0.1, 1), random_segment_fraction=0.25)
    back = LearnerConfig.from_dict(cfg.to_dict())
    assert back == cfg and back.segment_weights == (0.1, 1.0, 0.1, 1.0)


def test_interrupt_choice_is_the_worst_unrated_true_segment():
    rng = np.random.default_rng(3)
    trajs = np.stack([np.column_stack([np.linspace(0, 0.5, 800) + d, np.linspace(0.5, 0.3, 800)])
                      for d in (0.0, 0.05, -0.1)])
    seg = np.array([tasks.true_segment_returns(t, VIAPLANE) for t in trajs])
    worst = np.unravel_index(np.argmin(seg), seg.shape)
    assert chapter8.interrupt_choice(trajs, VIAPLANE, probability=1.0, segmented=True, rng=rng) == \
        (int(worst[0]), int(worst[1]))
    rated = np.zeros((3, 4), bool)
    rated[worst] = True
    second = np.unravel_index(np.argmin(np.where(rated, np.inf, seg)), seg.shape)
    assert chapter8.interrupt_choice(trajs, VIAPLANE, probability=1.0, segmented=True, rng=rng,
                                     rated=rated) == (int(second[0]), int(second[1]))
    assert all(chapter8.interrupt_choice(trajs, VIAPLANE, probability=0.0, segmented=True, rng=rng) is None
               for _ in range(50))
    whole = [tasks.true_return(t, VIAPLANE) for t in trajs]
    assert chapter8.interrupt_choice(trajs, VIAPLANE, probability=1.0, segmented=False,
                                     rng=rng) == (int(np.argmin(whole)), None)


def test_matched_rate_is_the_mean_active_queries_per_update():
    class R:
        def __init__(self, its):
            self.queries = [{"iteration": 0}] * 8 + [{"iteration": i} for i in its]
    assert chapter8.matched_rate([R([1, 1, 2, 3]), R([1, 3, 3]), R([1, 2])], 3) == pytest.approx(1.0)


# -- the learner -------------------------------------------------------------------------------------------------
def test_weights_steer_every_active_query():
    res = run_trial(multi_cfg(task=VIAPOINT, segment_weights=(1e-9, 1.0, 1e-9, 1e-9)), expert(VIAPOINT))
    active = [q for q in res.queries if q["iteration"] > 0]
    assert active and all(q["segment"] == 1 for q in active)


def test_random_fraction_and_budget_in_the_learner():
    res = run_trial(multi_cfg(random_segment_fraction=0.9), expert())
    sources = [q.source for q in res.queries if q["iteration"] > 0]
    assert "random" in sources
    rnd = run_trial(multi_cfg(acquisition="random", queries_per_update=2.0), expert())
    per_update = [sum(q["iteration"] == k + 1 for q in rnd.queries) for k in range(2)]
    assert per_update == [2, 2] and rnd.n_queries == 32 + 4


def test_volunteered_rating_is_logged_and_replayed_bit_for_bit():
    cfg = multi_cfg()
    plan = chapter8.Plan(expert(), interrupt_probability=1.0)
    res = chapter8.run_plan(cfg, plan)
    assert res.n_volunteered >= 1 and chapter8.trial_measures(res)["n_volunteered"] == res.n_volunteered
    learner = chapter8._interrupted(cfg, plan)
    vol = [e for e in learner.events if e["event"] == "volunteer"]
    assert len(vol) == res.n_volunteered
    again = Learner.replay(cfg, [e["rating"] for e in learner.events if e["event"] == "tell"], volunteered=vol)
    assert again.events == learner.events
    np.testing.assert_array_equal(again.theta, learner.theta)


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
