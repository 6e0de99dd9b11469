"""Chapter 9's measures, record, tables and verdicts (sarl_lib.runs.chapter9, sarl_lib.report.chapter9).

The measures are checked against hand-computed values on constructed validation histories, the
Kaplan-Meier estimate against scipy's (``scipy.stats.ecdf`` of censored data), the tables and verdicts on
constructed records whose answers are known; one real ratings-only trial (two policy updates) checks the
runner's measures against its own records."""

from __future__ import annotations

import dataclasses
import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
import scipy.stats
from markupsafe import Markup
from matplotlib.colors import to_hex

from sarl_lib import pibb, tasks
from sarl_lib.experts import ComputerExpert, ExpertConfig
from sarl_lib.figures import curves, query_efficiency, style
from sarl_lib.learner import LearnerConfig, run_trial
from sarl_lib.report import chapter9, index, stats
from sarl_lib.runs import cache, chapter6, params
from sarl_lib.runs.chapter9 import (
    VARIANTS,
    Costs,
    curve_at_budgets,
    effort,
    feedback_config,
    feedback_variants,
    queries_to_target,
    query_costs,
    trial_measures,
    value_at_budget,
)
from sarl_lib.thesis import SECTIONS

COSTS = Costs(10.0, 12.0, source="test")


# -- the measures on constructed histories -----------------------------------------------------------------
def test_queries_to_target_is_the_first_validation_within_the_target():
    distances = [0.05, 0.02, 0.009, 0.012, 0.004]
    asked = [8, 8, 11, 13, 13]
    # the first validation within 1 cm is the third (0.009 m), simulated after 11 queries
    assert queries_to_target(distances, asked, 13, 0.01) == (11, True)
    # exactly on the target counts as within it
    assert queries_to_target([0.05, 0.01], [8, 9], 9, 0.01) == (9, True)
    # the policy before any learning may already be there: the initial queries only
    assert queries_to_target([0.001, 0.02], [8, 9], 9, 0.01) == (8, True)


def test_a_trial_that_never_gets_there_is_censored_at_its_total_queries():
    assert queries_to_target([0.05, 0.02, 0.011], [8, 12, 15], 15, 0.01) == (15, False)
    with pytest.raises(ValueError, match="2 distances but 3"):
        queries_to_target([0.05, 0.02], [8, 12, 15], 15, 0.01)


def test_value_at_budget_reads_the_last_validation_with_at_most_that_many_queries():
    values, asked = [0.5, 0.4, 0.3, 0.2, 0.1], [8, 8, 10, 10, 14]
    assert value_at_budget(values, asked, 7) == 0.5  # before the first: the initial policy
    assert value_at_budget(values, asked, 8) == 0.4  # the last of the validations at 8 queries
    assert value_at_budget(values, asked, 9.5) == 0.4
    assert value_at_budget(values, asked, 10) == 0.2
    assert value_at_budget(values, asked, 13) == 0.2
    assert value_at_budget(values, asked, 100) == 0.1  # a trial that stopped asking keeps its last
    assert curve_at_budgets(values, asked, [0, 8, 10, 14]) == [0.5, 0.4, 0.2, 0.1]
    with pytest.raises(ValueError, match="must not decrease"):
        value_at_budget([1.0, 2.0], [9, 8], 8)


def test_effort_and_the_costs():
    assert effort({"rating": 3, "comparison": 5}, COSTS) == 3 * 10.0 + 5 * 12.0
    assert COSTS.relative() == (1.0, 1.2)
    got = query_costs({"assumed_cost": [4.0, 6.0]})
    assert (got.rating, got.comparison, got.assumed) == (4.0, 6.0, True) and "assumed_cost" in got.source
    for bad in ([4.0], None, [1.0, 2.0, 3.0]):
        with pytest.raises(ValueError, match="assumed_cost"):
            query_costs({"assumed_cost": bad})
    with pytest.raises(ValueError, match="comparison must be a positive"):
        Costs(1.0, 0.0, source="x")
    with pytest.raises(ValueError, match="unknown query kind 'ranking'"):
        COSTS.of("ranking")


# -- Kaplan-Meier ------------------------------------------------------------------------------------------
def test_kaplan_meier_by_hand():
    # times 3, 5 (censored), 5, 8, 10 (censored): S(3) = 4/5; at 5 four at risk (the censoring at 5 follows
    # the event), S(5) = 4/5 * 3/4 = 3/5; at 8 two at risk: S(8) = 3/5 * 1/2 = 3/10
    t, s = stats.kaplan_meier([3, 5, 5, 8, 10], [True, False, True, True, False])
    np.testing.assert_array_equal(t, [3, 5, 8])
    np.testing.assert_allclose(s, [0.8, 0.6, 0.3], rtol=0, atol=1e-15)
    assert stats.kaplan_meier_median([3, 5, 5, 8, 10], [True, False, True, True, False]) == 8
    # more than half censored before S falls to 1/2: no median
    assert stats.kaplan_meier_median([3, 20, 20, 20], [True, False, False, False]) == math.inf
    assert stats.kaplan_meier_median([4, 6], [True, True]) == 4  # S(4) = 1/2
    assert math.isnan(stats.kaplan_meier_median([], []))


def test_kaplan_meier_against_scipy():
    rng = np.random.default_rng(5)
    times = rng.integers(8, 40, size=30).astype(float)
    observed = rng.random(30) < 0.7
    t, s = stats.kaplan_meier(times, observed)
    data = scipy.stats.CensoredData(uncensored=times[observed], right=times[~observed])
    reference = scipy.stats.ecdf(data).sf.evaluate(t)
    np.testing.assert_allclose(s, reference, rtol=0, atol=1e-12)


# -- constructed records -----------------------------------------------------------------------------------
def trial(distance, n_rating, n_comparison, *, curve=None, reached=None, sse=1e-3):
    """Chapter 9's measures of a made-up trial: the final distance, the queries by kind, a validation curve
    (distances at growing query counts) ending at the final distance."""
    total = n_rating + n_comparison
    distances, asked = curve or ([0.1, distance], [min(8, total), total])
    q, hit = queries_to_target(distances, asked, total, 0.01)
    return {
        "viapoint_distance": distance,
        "viaplane_sse_summary": sse,
        "n_queries": total,
        "n_initial_queries": min(8, total),
        "n_rating": n_rating,
        "n_comparison": n_comparison,
        "effort": effort({"rating": n_rating, "comparison": n_comparison}, COSTS),
        "queries_to_target": q,
        "reached_target": hit if reached is None else reached,
        "curve_viapoint_distance": list(distances),
        "curve_viaplane_sse": [sse] * len(distances),
        "curve_n_queries": list(asked),
    }


def record_of(groups):
    """A chapter-9 record of ``{(experiment, model): {variant: [trial, ...]}}``."""
    rec = {"parameters": {}, "costs": COSTS.to_dict(), "target_distance": 0.01, "groups": {}}
    position = 0
    for (experiment, model), variants in groups.items():
        g = rec["groups"].setdefault(
            f"{experiment} {model}", {"experiment": experiment, "model": model, "variants": {}}
        )
        for name, trials in variants.items():
            g["variants"][name] = {
                "label": VARIANTS[name],
                "position": position,
                "trials": trials,
                "summary": chapter9.summary(trials),
            }
            position += 1
    return rec


def spread(center, n=6, width=0.1):
    """``n`` values about ``center`` (relative spread ``width``), the same for every call."""
    return [center * (1 + width * (i - (n - 1) / 2) / n) for i in range(n)]


def clear_record():
    """Comparisons far more accurate than ratings at the same queries, mixing better than both; one
    mixed variant meets the moonshot."""
    viapoint = {
        "ratings": [trial(d, 20, 0) for d in spread(0.02)],
        "comparisons": [trial(d, 0, 20) for d in spread(0.008)],
        "mixed": [trial(d, 10, 8) for d in spread(0.004)],
        "mixed_cost": [trial(d, 12, 8) for d in spread(0.012)],
    }
    viaplane = {name: [trial(d * 2, r, c) for d, r, c in [(0.02, 30, 0)] * 4] for name in VARIANTS}
    return record_of({("viapoint_computer", "single"): viapoint, ("viaplane_computer", "multi"): viaplane})


def test_summary_counts_the_censored_trials_and_keeps_the_lower_bound():
    trials = [
        trial(0.005, 12, 0, curve=([0.1, 0.02, 0.005], [8, 10, 12])),  # within 1 cm at 12
        trial(0.008, 14, 0, curve=([0.1, 0.009, 0.008], [8, 9, 14])),  # at 9
        trial(0.02, 16, 0, curve=([0.1, 0.05, 0.02], [8, 10, 16])),  # censored at 16
    ]
    s = chapter9.summary(trials)
    assert (s["n_reached"], s["n_censored"]) == (2, 1)
    assert s["to_target_km_median"] == 12  # S(9) = 2/3, S(12) = 1/3
    assert s["to_target_mean"] == pytest.approx((12 + 9 + 16) / 3)
    assert s["n_queries_mean"] == pytest.approx(14) and s["n_comparison_mean"] == 0
    assert s["effort_mean"] == pytest.approx(140.0)


def test_the_table_files_and_their_layout(tmp_path):
    rec = clear_record()
    written = chapter9.save_tables(rec, tmp_path)
    assert sorted(p.name for p in written) == sorted(
        f"{stem}.{ext}" for stem in chapter9.TABLE_STEMS for ext in ("csv", "md")
    )
    t1 = pd.read_csv(tmp_path / "table-9-1.csv")
    assert list(t1["variant"]) == list(VARIANTS.values()) and (t1["trials"] == 6).all()
    assert {"viapoint distance [m] mean", "ratings mean", "comparisons mean", "censored"} <= set(t1.columns)
    assert t1.loc[0, ["Welch p viapoint distance", "Welch p queries"]].isna().all()  # ratings: no test
    assert t1.loc[1, "Welch p viapoint distance"] < 1e-6
    assert "ASSUMED" in (tmp_path / "table-9-1.md").read_text().splitlines()[0]
    assert len(pd.read_csv(tmp_path / "table-9-2.csv")) == 4
    assert len(pd.read_csv(tmp_path / "table-9-3.csv")) == 2 * len(chapter9.PAIRS)
    moon = pd.read_csv(tmp_path / "table-9-4.csv")
    assert list(moon["meets the moonshot"]) == [False, False, True, False] + [False] * 4
    compact = chapter9.compact_table(t1)
    assert compact.loc[1, "ratings / comparisons"] == "0 / 20" and len(compact.columns) <= 10


def test_equal_queries_compares_at_the_lower_mean_budget():
    # ratings reach 1 cm with their 20th query, comparisons take 30 queries in all but are at 0.005 m after
    # 15; at the common budget of 20 queries comparisons are closer
    ratings = [trial(d, 20, 0, curve=([0.1, 0.03, d], [8, 14, 20])) for d in spread(0.01)]
    comparisons = [trial(0.002, 0, 30, curve=([0.1, d, 0.002], [8, 15, 30])) for d in spread(0.005)]
    rec = record_of({("viapoint_computer", "single"): {"ratings": ratings, "comparisons": comparisons}})
    v = rec["groups"]["viapoint_computer single"]["variants"]
    assert chapter9.budget(v["comparisons"], v["ratings"]) == 20
    assert chapter9.at_budget(v["comparisons"], 20) == pytest.approx(spread(0.005))
    row = chapter9.equal_queries_table(rec).iloc[0]
    assert row["budget Q [queries]"] == 20 and row["outcome"] == "comparisons beat ratings"
    assert row["variant distance at Q [m] mean"] == pytest.approx(0.005)
    # at 14 queries the ratings trials had 0.03 m: a budget below the ratings' count reads their curve
    assert chapter9.at_budget(v["ratings"], 14) == [0.03] * 6


def test_verdicts_on_constructed_numbers():
    text = chapter9.verdicts(clear_record())
    single = [t for t in text if t.startswith("viapoint_computer single")]
    assert "comparisons beat ratings" in single[0] and "p = " in single[0]
    assert single[1].startswith("viapoint_computer single: mixed (EPD chooses the type) beats both")
    assert "does not beat both" in single[2]  # mixed per unit cost: worse than comparisons
    assert "queries until within 1 cm" in single[3]
    assert text[-1].startswith("Moonshot") and "met by viapoint_computer single GP: mixed" in text[-1]
    # equal samples: no test, no claim
    flat = [t for t in text if t.startswith("viaplane_computer multi")]
    assert "not testable" in flat[0]


def test_the_moonshot_not_met_says_how_far_the_best_is():
    rec = record_of(
        {
            ("viapoint_computer", "single"): {
                "ratings": [trial(d, 21, 0) for d in spread(0.015)],
                "comparisons": [trial(d, 0, 18) for d in spread(0.01)],
            }
        }
    )
    text = chapter9.moonshot_verdict(rec)
    assert "not met" in text and "comparisons only, 0.010 m (2 x the goal" in text


def test_a_stored_record_reads_back_with_the_same_tables(tmp_path):
    rec = clear_record()
    rec["groups"]["viapoint_computer single"]["variants"]["ratings"]["summary"]["to_target_km_median"] = (
        math.inf
    )
    chapter9.save_record(rec, tmp_path)
    back = chapter9.load_record(tmp_path)
    for key, df in chapter9.chapter_tables(rec).items():
        pd.testing.assert_frame_equal(chapter9.chapter_tables(back)[key], df)
    assert chapter9.verdicts(back) == chapter9.verdicts(rec)


def test_the_index_section_escapes_what_it_reads(tmp_path):
    rec = clear_record()
    rec["groups"]["viapoint_computer single"]["variants"]["comparisons"]["label"] = "<script>x</script>"
    chapter9.save_record(rec, tmp_path / "results")
    chapter9.save_tables(rec, tmp_path / "tables")
    page = index.Page(tmp_path, {}, params.thesis_values())
    block = index.render_chapter9(page)
    html = str(block.body) + "".join(str(c.body) for c in block.children)
    assert isinstance(block.body, Markup) and "<script>" not in html and "&lt;script&gt;" in html
    assert [c.id for c in block.children][:5] == ["chapter9-verdicts", *chapter9.TABLE_STEMS]
    assert "tables/table-9-3.csv" in html
    empty = index.render_chapter9(index.Page(tmp_path / "none", {}, params.thesis_values()))
    assert "No chapter-9 record" in str(empty.body)


# -- the variants and one real trial ----------------------------------------------------------------------
def test_the_ratings_variant_is_chapter_6s_trial():
    """Same config and expert as chapter 6's run, so the same cache key: its trials are read, not run."""
    overrides = {"n_trials": 20, "master_seed": 1, "n_updates": 49, "n_initial": 8}
    cfg, expert, same = chapter6.computer_method("viapoint_computer", "single", "full", overrides)
    p = params.resolve(params.paths.PARAMS / "ch6_experiments" / "viapoint_computer.yaml", "full")
    configs, experts, _ = chapter6.configure(SECTIONS["viapoint_computer"], p)
    (v,) = feedback_variants("viapoint_computer", "single", cfg, expert, COSTS, ["ratings"])
    assert same and v.cfg is cfg and v.cfg == configs["single"] and v.expert == experts["single"]
    key = cache.key_inputs(v.cfg, v.expert, run_trial, "lib")
    assert key == cache.key_inputs(configs["single"], experts["single"], run_trial, "lib")
    with pytest.raises(ValueError, match="unknown chapter-9 variant 'votes'"):
        feedback_config(cfg, "votes", COSTS)
    with pytest.raises(ValueError, match="a computer-expert run is needed"):
        chapter6.computer_method("viapoint_human", "single", "full", overrides)
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['n_trails'\]"):
        chapter6.computer_method("viapoint_computer", "single", "full", {"n_trails": 2})


def test_measures_of_a_real_ratings_trial_agree_with_its_records():
    task = tasks.TaskConfig(task="viapoint")
    cfg = LearnerConfig(task=task, reward="single", tol=0.1, pibb=pibb.PIBBConfig(n_updates=2), seed=3)
    res = run_trial(cfg, ComputerExpert(task, ExpertConfig(sigma=0.004, noise="uniform")))
    m = trial_measures(res, costs=COSTS, target=0.01)
    assert (m["n_rating"], m["n_comparison"]) == (res.n_queries, 0)
    assert m["effort"] == 10.0 * res.n_queries
    assert m["curve_n_queries"] == [h.n_queries for h in res.history] and len(m["curve_n_queries"]) == 3
    assert m["curve_viapoint_distance"][-1] == res.viapoint_distance
    hits = [h.n_queries for h in res.history if h.viapoint_distance <= 0.01]
    assert (m["queries_to_target"], m["reached_target"]) == (
        (hits[0], True) if hits else (res.n_queries, False)
    )
    far = trial_measures(res, costs=COSTS, target=1e-9)  # never that close: censored
    assert (far["queries_to_target"], far["reached_target"]) == (res.n_queries, False)
    assert dataclasses.asdict(COSTS) == COSTS.to_dict()


# -- the figures -------------------------------------------------------------------------------------------
def test_accuracy_against_queries_draws_each_trial_and_the_variants_means():
    panels = {
        "viapoint_computer: single GP": {
            "ratings only (chapter 6)": ([20, 22, 24], [0.02, 0.01, 0.03]),
            "comparisons only": ([30, 40], [0.004, 0.006]),
        }
    }
    goal = {"viapoint_computer: single GP": (20, 5e-3)}
    refs = {"viapoint_computer: single GP": {"thesis single GP (Table 6-2)": (20.5, 1.5e-2)}}
    fig = query_efficiency.accuracy_vs_queries(panels, ylabel="distance [m]", goal=goal, references=refs)
    (ax,) = fig.axes
    means = [c for c in ax.containers]  # one errorbar per variant, at the means
    assert [tuple(c.lines[0].get_xydata()[0]) for c in means] == [
        pytest.approx((22.0, 0.02)),
        pytest.approx((35.0, 0.005)),
    ]
    assert to_hex(means[0].lines[0].get_color()) == style.METHOD_COLOURS["single"].lower()
    assert to_hex(means[1].lines[0].get_color()) == style.VARIANT_COLOURS[0].lower()
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert sorted(texts) == sorted(
        ["ratings only (chapter 6) (3)", "comparisons only (2)", "thesis single GP (Table 6-2)", "goal"]
    )
    assert ax.get_yscale() == "log" and ax.get_ylim()[0] < 5e-3 < ax.get_ylim()[1]
    plt.close(fig)


def test_learning_curves_against_queries_place_the_points_at_the_budgets():
    budgets = np.array([0.0, 8.0, 9.0, 12.0])
    values = np.array([[0.1, 0.05, 0.02, 0.01], [0.1, 0.07, 0.04, 0.03]])
    fig = curves.learning_curves(
        {"single GP": {"ratings": values}}, band="se", colour_by="variant", x=budgets
    )
    line = fig.axes[0].get_lines()[0]
    np.testing.assert_array_equal(line.get_xdata(), budgets)
    np.testing.assert_allclose(line.get_ydata(), values.mean(axis=0))
    two = curves.learning_curves(
        {"single GP": {"ratings": values, "mixed": values}},
        band="se",
        colour_by="variant",
        line_styles=("-", "--"),
    )
    assert [ln.get_linestyle() for ln in two.axes[0].get_lines()] == ["-", "--"]
    with pytest.raises(ValueError, match="x has shape"):
        curves.learning_curves({"single GP": {"ratings": values}}, x=budgets[:3])
    plt.close("all")


def test_a_comparisons_trial_counts_its_queries_by_kind():
    """Comparisons only: the initial demonstrations are a chain of n_initial - 1 comparisons, and every
    query is a comparison; the effort is at the comparison's cost."""
    task = tasks.TaskConfig(task="viapoint")
    cfg = LearnerConfig(task=task, reward="single", tol=0.1, pibb=pibb.PIBBConfig(n_updates=2), seed=3)
    cfg = feedback_config(cfg, "comparisons", COSTS)
    res = run_trial(cfg, ComputerExpert(task, ExpertConfig(sigma=0.004, noise="uniform")))
    m = trial_measures(res, costs=COSTS, target=0.01)
    assert (m["n_rating"], m["n_comparison"]) == (0, res.n_queries) and m["n_initial_queries"] == 7
    assert m["curve_n_queries"][0] == 7 and m["effort"] == 12.0 * res.n_queries
    mixed = feedback_config(cfg, "mixed_cost", COSTS)
    assert (mixed.feedback, mixed.query_cost) == ("mixed", (1.0, 1.2))


@pytest.mark.slow
def test_notebook_builds_the_tables_and_figures_on_the_tiny_profile(tmp_path, monkeypatch):
    import papermill  # about a second to import; only this test runs a notebook

    for var, sub in (("SARL_REPORT_DIR", "report"), ("SARL_CACHE_DIR", "cache")):
        monkeypatch.setenv(var, str(tmp_path / sub))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    values = params.resolve(params.paths.PARAMS / "ch9_feedback.yaml", "tiny")
    (tmp_path / "cwd").mkdir()
    papermill.execute_notebook(
        str(params.paths.NOTEBOOKS / "ch9_feedback.ipynb"),
        str(tmp_path / "out.ipynb"),
        parameters=values,
        kernel_name="python3",
        cwd=str(tmp_path / "cwd"),
        progress_bar=False,
        execution_timeout=1800,
    )
    tables = tmp_path / "report" / "tables"
    rows = {n: len(pd.read_csv(tables / f"table-9-{n}.csv")) for n in (1, 2, 3, 4)}
    n = len(values["feedback_variants"])
    assert rows == {1: 2 * n, 2: 2 * n, 3: 4 * len(chapter9.PAIRS), 4: 4 * n}
    figures = sorted(p.stem for p in (tmp_path / "report" / "figures").glob("fig-9-*.png"))
    assert figures == sorted(chapter9.FIGURES) and not list((tmp_path / "cwd").iterdir())
    record = chapter9.load_record(tmp_path / "report" / "results")
    assert record["costs"]["assumed"] and len(record["groups"]) == 4
