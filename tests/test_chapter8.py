"""Chapter 8's mechanics: the acquisition variants (LearnerConfig.acquisition), the learner's volunteered
ratings and their replay, the query schedule of the baselines, and the capped hyperparameter search
(sarl_lib.runs.chapter8).

Learner runs use two policy updates (the tiny profile's scale) so that they take seconds."""

from __future__ import annotations

from types import SimpleNamespace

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
    trajs = np.stack(
        [
            np.column_stack([np.linspace(0, 0.5, 800) + d, np.linspace(0.5, 0.3, 800)])
            for d in (0.0, 0.05, -0.1)
        ]
    )
    seg = np.array([tasks.true_segment_returns(t, VIAPLANE) for t in trajs])
    worst = np.unravel_index(np.argmin(seg), seg.shape)
    assert chapter8.interrupt_choice(trajs, VIAPLANE, probability=1.0, segmented=True, rng=rng) == (
        int(worst[0]),
        int(worst[1]),
    )
    rated = np.zeros((3, 4), bool)
    rated[worst] = True
    second = np.unravel_index(np.argmin(np.where(rated, np.inf, seg)), seg.shape)
    assert chapter8.interrupt_choice(
        trajs, VIAPLANE, probability=1.0, segmented=True, rng=rng, rated=rated
    ) == (int(second[0]), int(second[1]))
    assert all(
        chapter8.interrupt_choice(trajs, VIAPLANE, probability=0.0, segmented=True, rng=rng) is None
        for _ in range(50)
    )
    whole = [tasks.true_return(t, VIAPLANE) for t in trajs]
    assert chapter8.interrupt_choice(trajs, VIAPLANE, probability=1.0, segmented=False, rng=rng) == (
        int(np.argmin(whole)),
        None,
    )


def test_matched_rate_is_the_mean_active_queries_per_update():
    class R:
        def __init__(self, its):
            self.queries = [SimpleNamespace(iteration=0)] * 8 + [SimpleNamespace(iteration=i) for i in its]

    assert chapter8.matched_rate([R([1, 1, 2, 3]), R([1, 3, 3]), R([1, 2])], 3) == pytest.approx(1.0)


# -- the learner
# -------------------------------------------------------------------------------------------------
def test_weights_steer_every_active_query():
    res = run_trial(multi_cfg(task=VIAPOINT, segment_weights=(1e-9, 1.0, 1e-9, 1e-9)), expert(VIAPOINT))
    active = [q for q in res.queries if q.iteration > 0]
    assert active and all(q.segment == 1 for q in active)


def test_random_fraction_and_budget_in_the_learner():
    res = run_trial(multi_cfg(random_segment_fraction=0.9), expert())
    sources = [q.source for q in res.queries if q.iteration > 0]
    assert "random" in sources
    rnd = run_trial(multi_cfg(acquisition="random", queries_per_update=2.0), expert())
    per_update = [sum(q.iteration == k + 1 for q in rnd.queries) for k in range(2)]
    assert per_update == [2, 2] and rnd.n_queries == 32 + 4


def test_volunteered_rating_is_logged_and_replayed_bit_for_bit():
    cfg = multi_cfg()
    plan = chapter8.Plan(expert(), interrupt_probability=1.0)
    res = chapter8.run_plan(cfg, plan)
    assert res.n_volunteered >= 1 and chapter8.trial_measures(res)["n_volunteered"] == res.n_volunteered
    # every rating counted once: the asked queries plus the volunteered ones
    asked = sum(getattr(q, "source", None) != "volunteered" for q in res.queries)
    assert chapter8.trial_measures(res)["n_ratings"] == asked + res.n_volunteered == len(res.queries)
    learner = chapter8._interrupted(cfg, plan)
    vol = [e for e in learner.events if e["event"] == "volunteer"]
    assert len(vol) == res.n_volunteered
    again = Learner.replay(
        cfg, [e["rating"] for e in learner.events if e["event"] == "tell"], volunteered=vol
    )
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
    papermill.execute_notebook(
        str(params.paths.NOTEBOOKS / "ch8_beyond.ipynb"),
        str(tmp_path / "out.ipynb"),
        parameters=values,
        kernel_name="python3",
        cwd=str(tmp_path / "cwd"),
        progress_bar=False,
        execution_timeout=1800,
    )
    tables = tmp_path / "report" / "tables"
    rows = {n: len(pd.read_csv(tables / f"table-8-{n}.csv")) for n in (1, 2, 3)}
    assert rows == {1: 4, 2: 6, 3: 2}  # thesis + random, weights, interrupts; 2 x 3 baselines; thesis + cap
    figures = sorted(p.stem for p in (tmp_path / "report" / "figures").glob("fig-8-*.png"))
    assert len(figures) == 8 and not list((tmp_path / "cwd").iterdir())


def test_verdicts_read_a_stored_record_whose_undefined_shares_are_null(tmp_path):
    """A record goes to disk with NaN as null (no searches counted: the capped share is undefined); the
    verdicts of the record read back must not trip over the None, and say what they can."""
    from sarl_lib.report.chapter8 import load_record, save_record, summary, verdicts

    def trial(n_ratings):
        return {
            "viapoint_distance": 0.01 * n_ratings,
            "viaplane_sse_summary": None,
            "n_ratings": n_ratings,
            "n_active_queries": n_ratings - 8,
            "n_volunteered": 0,
            "n_random": 0,
            "focus_share": None,
            "segment_shares": None,
            "n_searches": 0,
            "n_searches_capped": 0,
        }

    def variant(label, position, ratings):
        trials = [trial(n) for n in ratings]
        return {"label": label, "position": position, "trials": trials, "summary": summary(trials)}

    group = {"thesis": variant("EPD (thesis)", 0, [24, 26, 27]), "cap100": variant("capped", 1, [20, 21, 23])}
    record = {
        "parameters": {"gp_max_evals": 100},
        "questions": {"search": {"question": "q", "groups": {"viapoint_computer single": group}}},
    }
    assert np.isnan(group["cap100"]["summary"]["searches_capped"])
    save_record(record, tmp_path)
    stored = load_record(tmp_path)
    assert (
        stored["questions"]["search"]["groups"]["viapoint_computer single"]["cap100"]["summary"][
            "searches_capped"
        ]
        is None
    )
    thesis = {"mean": 20.5, "std": 3.8, "n": 20}
    (text,) = verdicts(stored, thesis)
    assert text == verdicts(record, thesis)[0]  # the same words from the record in memory and on disk
    assert (
        "21.3 ± 1.53 ratings" in text and "the cap stopped" not in text and "Table 6-2's query count" in text
    )


def test_the_index_table_is_compact_and_keeps_the_numbers():
    """The index page's Table 8-N: measures as mean ± std, the four Welch p-values in one column."""
    import pandas as pd

    from sarl_lib.report.chapter8 import compact_table

    df = pd.DataFrame(
        [
            {
                "experiment": "viapoint_computer multi",
                "variant": "EPD (thesis)",
                "trials": 20,
                "viapoint distance [m] mean": 0.0181,
                "viapoint distance [m] std": 0.011,
                "viaplane SSE [m^2] mean": float("nan"),
                "viaplane SSE [m^2] std": float("nan"),
                "ratings mean": 40.9,
                "ratings std": 3.8,
                "focus share mean": 0.6,
                "focus share std": 0.2,
                "Welch p viapoint distance": float("nan"),
                "Welch p viaplane SSE": float("nan"),
                "Welch p ratings": 0.0123,
                "Welch p focus share": 0.5,
                "share segment 1": 0.1,
            }
        ]
    )
    out = compact_table(df)
    assert list(out.columns) == [
        "experiment, variant",
        "trials",
        "viapoint distance [m]",
        "viaplane SSE [m²]",
        "ratings",
        "focus share",
        "Welch p: distance / SSE / ratings / focus",
    ]
    row = out.iloc[0]
    assert row["experiment, variant"] == "viapoint_computer multi: EPD (thesis)" and row["trials"] == 20
    assert row["viapoint distance [m]"] == "0.0181 ± 0.0110" and row["viaplane SSE [m²]"] == ""
    assert (
        row["ratings"] == "40.9 ± 3.80"
        and row["Welch p: distance / SSE / ratings / focus"] == "– / – / 0.012 / 0.5"
    )
