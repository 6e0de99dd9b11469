"""Chapter 6 records and tables beside the thesis (sarl_lib.report), the conclusions, the index page, and the
parameter files of the chapter-6 experiments against the facts they come from."""

from __future__ import annotations

import json

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from conftest import finished_session

from sarl_lib import paths, thesis
from sarl_lib.rating import sessions
from sarl_lib.report import (
    chapter6,
    chapter7,
    chapter9,
    cli,
    conclusions,
    index,
    prose,
    records,
    stats,
    tables,
)
from sarl_lib.runs import cache, measures, params, trials
from sarl_lib.runs.chapter6 import recorded_sessions

THESIS = params.thesis_values()


def _trial(seed, distance, sse, queries, n_initial, *, segments=None, rollouts=258):
    return {
        "seed": seed,
        "viapoint_distance": distance,
        "viaplane_sse": sse * 0.98,
        "viaplane_sse_summary": sse,
        "n_queries": queries,
        "n_initial_queries": n_initial,
        "n_active_queries": queries - n_initial,
        "active_by_segment": segments,
        "n_rollouts": rollouts,
        "initial_viapoint_distance": 0.24,
        "final_true_return": -(distance**2),
        "final_model_return": -(distance**2) + 1e-3,
        "final_p300": [0.3, 0.6],
    }


def _method(source, trials):
    return {
        "source": source,
        "config": {"pibb": {"n_updates": 49}},
        "expert": None,
        "sessions": [],
        "trials": trials,
        "summary": measures.measures_summary(trials),
    }


def fake_record(
    experiment,
    *,
    single=(0.015, 0.01, 20),
    multi=(0.02, 0.008, 40),
    pibb=(7.5e-4, 1e-4),
    n=4,
    source=None,
    w_plane=1.0,
):
    """A record like a chapter-6 run's: n trials per method spread around the given means."""
    sec = thesis.SECTIONS[experiment]
    source = source or ("simulated" if sec.human else "computer")
    spread = np.linspace(-1, 1, n)
    sd, ss, sq = single
    md, ms, mq = multi
    methods = {
        "single": _method(
            source,
            [
                _trial(i, sd * (1 + 0.3 * s), ss * (1 + 0.3 * s), int(sq + 3 * s), 8)
                for i, s in enumerate(spread)
            ],
        ),
        "multi": _method(
            source,
            [
                _trial(
                    i,
                    md * (1 + 0.3 * s),
                    ms * (1 + 0.3 * s),
                    int(mq + 3 * s),
                    32,
                    segments=[0, int(mq + 3 * s) - 32, 0, 0],
                )
                for i, s in enumerate(spread)
            ],
        ),
        "pibb": _method(
            "true",
            [_trial(i, pibb[0] * (1 + 0.3 * s), pibb[1], 0, 0, rollouts=250) for i, s in enumerate(spread)],
        ),
    }
    return records.experiment_record(
        experiment, {"profile": "full", "n_updates": 49, "w_plane": w_plane, "sigma_single": 0.3}, methods
    )


# -- tables --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("experiment", sorted(thesis.SECTIONS))
def test_results_table_has_the_thesis_rows_and_two_columns_per_method(experiment):
    record = fake_record(experiment)
    table, flags = tables.results_table(record)
    values = THESIS[record["table"]]
    assert list(table["measure"]) == [r[0] for r in values["rows"]]
    assert len(table.columns) == 2 + 2 * len(records.METHODS)
    for method in records.METHODS:
        label = records.column_label(method, record["methods"][method]["source"])
        thesis_col = f"{records.METHOD_LABELS[method]}: thesis"
        assert f"{label}: reproduced" in table and thesis_col in table
        expected = [values["columns"][records.THESIS_COLUMNS[method]][key] for _, _, key in values["rows"]]
        assert list(table[thesis_col]) == expected
    if thesis.SECTIONS[experiment].human:
        assert all(
            "simulated rater" in c
            for c in table.columns
            if c.startswith(("single", "multi")) and "reproduced" in c
        )


def test_reproduced_values_and_the_viaplane_sse_of_the_original_summary():
    record = fake_record("viaplane_computer", single=(0.04, 5e-3, 45))
    table, _ = tables.results_table(record)
    row = table.set_index("measure")
    s = record["methods"]["single"]["summary"]
    assert row.loc["Average distance viapoint", "single GP: reproduced"] == s["viapoint_distance_mean"]
    assert (
        row.loc["Average SSE viaplane", "single GP: reproduced"] == s["viaplane_sse_summary_mean"]
    )  # 600-800
    assert (
        row.loc["Standard deviation SSE viaplane", "single GP: reproduced"] == s["viaplane_sse_summary_std"]
    )
    assert row.loc["Initial number expert queries", "multi GP: reproduced"] == 32
    assert row.loc["Average number expert queries", "PI^BB RL: reproduced"] == 0


def test_flags_mark_means_outside_the_thesis_spread_only():
    # single GP mean distance 0.015 +- 0.0121 in the thesis: 0.03 is outside, multi's 0.02 inside 0.023 +-
    # 0.0208
    record = fake_record("viapoint_computer", single=(0.03, 0, 20), multi=(0.02, 0, 40))
    _, flags = tables.results_table(record)
    assert flags[("Average distance viapoint", "single")] == "outside"
    assert flags[("Average distance viapoint", "multi")] == "within"
    assert flags[("Standard deviation distance viapoint", "single")] == ""  # std rows are not flagged
    assert flags[("Initial number expert queries", "multi")] == "within"
    assert flags[("Average number expert queries", "pibb")] == "within"  # 0 +- 0
    out = tables.flagged(record)
    assert {(f["measure"], f["method"]) for f in out} >= {("Average distance viapoint", "single GP")}
    md = tables.marked_table(*tables.results_table(record), record)
    assert (
        md.set_index("measure")
        .loc["Average distance viapoint", "single GP: reproduced"]
        .endswith(tables.FLAG)
    )
    assert (
        not md.set_index("measure")
        .loc["Average distance viapoint", "multi GP: reproduced"]
        .endswith(tables.FLAG)
    )


def test_human_tables_flag_only_the_baseline_by_the_computer_tables_spread():
    record = fake_record("viapoint_human", pibb=(0.01, 0.0))  # Table 6-2: PI^BB 7.5e-4 +- 4.9e-4
    _, flags = tables.results_table(record)
    assert flags[("Distance viapoint", "pibb")] == "outside"
    assert flags[("Distance viapoint", "single")] == ""  # one trial in the thesis: no spread


def test_flag_status():
    assert tables.flag_status(1.5, 1.0, 0.5) == "within"
    assert tables.flag_status(1.6, 1.0, 0.5) == "outside"
    assert tables.flag_status(0.0, 0.0, 0.0) == "within"
    assert tables.flag_status(float("nan"), 1.0, 0.5) == ""
    assert tables.flag_status(1.0, 1.0, None) == ""


def test_tables_and_records_are_byte_identical_for_equal_results(tmp_path):
    for folder in ("a", "b"):
        record = fake_record("viaplane_var_computer")
        records.save_record(record, tmp_path / folder)
        tables.save_results_table(record, tmp_path / folder)
    for name in ("viaplane_var_computer.json", "table-6-6.csv", "table-6-6.md"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    csv = (tmp_path / "a" / "table-6-6.csv").read_text()
    assert tables.FLAG not in csv  # numbers only
    assert pd.read_csv(tmp_path / "a" / "table-6-6.csv").shape == (7, 8)


def test_record_json_is_strict_and_round_trips(tmp_path):
    record = fake_record("viapoint_human", n=1)  # one trial: std NaN
    path = records.save_record(record, tmp_path)
    text = path.read_text()
    assert "NaN" not in text
    loaded = records.load_records(tmp_path)["viapoint_human"]
    assert loaded["methods"]["single"]["summary"]["viapoint_distance_std"] is None
    table, _ = tables.results_table(loaded)
    assert table.shape == (3, 8)


def test_caption_labels_the_simulated_rater():
    caption = tables.table_caption(fake_record("viaplane_human"))
    assert "SIMULATED" in caption and "600-800" in caption
    assert "SIMULATED" not in tables.table_caption(fake_record("viaplane_computer"))


def test_experiment_record_needs_every_method():
    with pytest.raises(ValueError, match="pibb"):
        records.experiment_record("viapoint_computer", {}, {"single": {}, "multi": {}})


def test_typical_trial_is_the_median_distance():
    trials = [{"viapoint_distance": d} for d in (0.3, 0.1, 0.2, 0.4)]
    assert records.typical_trial(trials) == 2  # lower median 0.2
    assert records.typical_trial(trials[:1]) == 0


# -- conclusions -----------------------------------------------------------------------------------------
def all_records(**overrides):
    recs = {name: fake_record(name) for name in thesis.SECTIONS}
    recs.update(overrides)
    return recs


def test_conclusions_checks_every_claim_with_a_verdict():
    table = conclusions.conclusions(all_records())
    assert list(table["#"]) == list(range(1, len(table) + 1)) and len(table) >= 10
    assert set(table["verdict"]) <= {
        "holds",
        "partly",
        "does not hold",
        "not testable",
        "missing",
        "see tables",
    }
    assert (table.set_index("#").loc[[11, 12], "verdict"] == "not testable").all()  # simulated rater
    by_claim = table.set_index("claim")["verdict"]
    # the fake SARL trials use 258 rollouts: 8 initial + 250
    assert by_claim["Fewer than 250 rollouts for every experiment"] == "partly"
    assert by_claim["PI^BB on the programmed return tracks better than either SARL method"] == "holds"
    assert (
        by_claim[
            "Viapoint task: the single GP is as accurate with significantly fewer queries than the multi GP"
        ]
        == "holds"
    )


def test_conclusions_say_when_a_claim_fails_or_a_run_is_missing():
    many = fake_record("viaplane_computer", single=(0.02, 5e-3, 70), multi=(0.02, 5e-3, 80))
    table = conclusions.conclusions(
        all_records(viaplane_computer=many, viaplane_var_computer=many, viapoint_computer=many)
    )
    assert (
        table.set_index("claim").loc["The number of expert queries rarely exceeds 50", "verdict"]
        == "does not hold"
    )
    partial = conclusions.conclusions({"viapoint_computer": fake_record("viapoint_computer")})
    assert (partial["verdict"] == "missing").sum() >= 5


def test_conclusion_on_variance_features_names_a_changed_plane_weight():
    recs = all_records(viaplane_var_computer=fake_record("viaplane_var_computer", w_plane=2.0))
    row = conclusions.conclusions(recs).set_index("#").loc[9]
    assert "1 -> 2" in row["measured"]


def test_welch_t():
    assert stats.welch([1, 2, 3], [1, 2, 3]) == (0.0, 1.0)
    assert stats.welch([10, 11, 12], [1, 2, 3])[0] > 5
    assert all(np.isnan(stats.welch([1], [1, 2])))
    assert all(np.isnan(stats.welch([2, 2, None], [2, 2])))  # no spread; a stored NaN (null) is left out


# -- discrepancies, index -----------------------------------------------------------------------------
def test_discrepancy_list_decides_every_point():
    table = prose.discrepancy_table()
    assert len(table) >= 15
    assert set(table["project follows"]) <= {"thesis", "original code", "both agree", "neither"}
    assert table["point"].is_unique and (table["how"].str.len() > 10).all()


def test_index_shows_every_table_and_figure_with_the_flags(tmp_path):
    rep = tmp_path / "report"
    recs = all_records(viapoint_computer=fake_record("viapoint_computer", single=(0.03, 0, 20)))
    for rec in recs.values():
        records.save_record(rec, rep / "results")
        tables.save_results_table(rec, rep / "tables")
    t61 = tables.table_6_1(__import__("sarl_lib.pibb", fromlist=["x"]).PIBBConfig(), THESIS["table-6-1"])
    tables.save_table(t61, "table-6-1", folder=rep / "tables")
    tables.save_table(pd.DataFrame({"a": [1.0]}), "ch3-something", folder=rep / "tables")
    (rep / "figures").mkdir()
    for name in ("fig-6-3-trajectories-single", "fig-1-2-viapoint-task", "ch5-segment-epd"):
        (rep / "figures" / f"{name}.png").write_bytes(b"\x89PNG")
    page = index.write_index(rep).read_text()
    for needle in (
        "Table 6-1",
        "table-6-2",
        "table-6-7",
        "ch3-something",
        "fig-6-3-trajectories-single.png",
        "fig-1-2-viapoint-task.png",
        "ch5-segment-epd.png",
        "class='outside",
        "SIMULATED",
        "Query loop",
        "replication-at-a-glance.png",
        "id='verdicts'".replace("'", '"'),
    ):
        assert needle in page, needle
    # the summary first, each table with its own figures, chapters 1-5 after chapter 6, decisions and
    # provenance last
    order = [
        page.index(s)
        for s in (
            'id="summary"',
            'id="contents"',
            'id="table-6-2"',
            "fig-6-3-trajectories-single.png",
            'id="table-6-3"',
            "fig-1-2",
            "ch5-segment",
            'id="conclusions"',
            'id="decisions"',
            'id="provenance"',
        )
    ]
    assert order == sorted(order)
    assert "not the thesis's settings" not in page  # profile full
    assert (rep / "figures" / "replication-at-a-glance.png").stat().st_size > 10_000
    # chapter 9's tables are required too
    assert cli.missing_tables(rep / "tables") == [
        f"{stem}.{ext}" for stem in chapter9.TABLE_STEMS for ext in ("csv", "md")
    ]
    for stem in chapter9.TABLE_STEMS:
        tables.save_table(pd.DataFrame({"a": [1.0]}), stem, folder=rep / "tables")
    assert cli.missing_tables(rep / "tables") == []
    (rep / "tables" / "table-6-7.md").unlink()
    assert cli.missing_tables(rep / "tables") == ["table-6-7.md"]


# -- the parameter files of chapter 6 -----------------------------------------------------------------
#: Facts §0: protocol -> (tol, sigma, noise) of the computer experts; manual protocols: tol.
COMPUTER_FACTS = {
    "viapoint_single": (1e-1, 0.004, "uniform"),
    "viapoint_multi": (1e-1, 0.004, "gaussian"),
    "viapoint_advancedx_single": (8e-3, 0.004, "gaussian"),
    "viapoint_advancedx_multi": (1e-2, 0.0032, "gaussian"),
    "viapoint_advancedx_var_single": (1e-2, 0.004, "gaussian"),
    "viapoint_advancedx_var_multi": (1e-2, 0.0032, "gaussian"),
}


def ch6_runs():
    return [r for r in params.runs() if r.notebook == "ch6_experiments"]


def test_one_params_file_per_section_of_chapter_6():
    assert sorted(r.name for r in ch6_runs()) == sorted(thesis.SECTIONS)
    for run in ch6_runs():
        values = params.resolve(run.params_file)
        sec = thesis.SECTIONS[run.name]
        assert values["experiment"] == run.name
        assert "task" not in values and "variance_features" not in values  # the experiment decides them
        assert THESIS[sec.table]["task"] == sec.task
        assert values["expert"] == ("simulated_human" if sec.human else "computer")


@pytest.mark.parametrize("profile", params.profiles())
def test_chapter_6_baselines_are_chapter_2s_runs(profile):
    ch2 = params.resolve(paths.PARAMS / "ch2_policy_learning.yaml", profile)
    for run in ch6_runs():
        v = params.resolve(run.params_file, profile)
        assert (
            v["baseline_master_seed"],
            v["baseline_n_trials"],
            v["baseline_w_plane"],
            v["baseline_w_point"],
        ) == (ch2["master_seed"], ch2["n_trials"], ch2["w_plane"], ch2["w_point"]), run.name
        assert v["n_updates"] == ch2["n_updates"], run.name


def test_computer_experiments_use_the_original_protocols_settings():
    for run in ch6_runs():
        v = params.resolve(run.params_file)
        if v["expert"] != "computer":
            continue
        assert v["n_trials"] == 20 and v["n_initial"] == 8 and v["n_updates"] == 49
        for kind in ("single", "multi"):
            tol, sigma, noise = COMPUTER_FACTS[v[f"protocol_{kind}"]]
            assert (v[f"tol_{kind}"], v[f"sigma_{kind}"], v[f"noise_{kind}"]) == (tol, sigma, noise), (
                run.name,
                kind,
            )


def test_human_experiments_use_the_manual_protocols():
    for run in ch6_runs():
        v = params.resolve(run.params_file)
        if v["expert"] == "computer":
            continue
        assert v["n_trials"] == 1 and v["use_sessions"]
        for kind in ("single", "multi"):
            p = sessions.MANUAL_PROTOCOLS[v[f"protocol_{kind}"]]
            sec = thesis.SECTIONS[run.name]
            assert (p.task, p.reward, p.variance_features, p.tol) == (
                sec.task,
                kind,
                sec.variance_features,
                v[f"tol_{kind}"],
            ), (run.name, kind)


def test_a_bad_experiment_parameter_is_refused_naming_the_file(tmp_path):
    bad = tmp_path / "ch6_experiments" / "x.yaml"
    bad.parent.mkdir()
    text = (paths.PARAMS / "ch6_experiments" / "viapoint_computer.yaml").read_text()
    bad.write_text(text.replace("expert: computer", "expert: robot"))
    with pytest.raises(params.ParamsError, match=r"x\.yaml: expert = 'robot' must be one of 'computer'"):
        params.resolve(bad, notebook=paths.NOTEBOOKS / "ch6_experiments.ipynb")
    bad.write_text(text.replace("  n_initial: 8", "  n_initial: 8\n  n_intial: 8"))
    with pytest.raises(params.ParamsError, match="unknown key 'n_intial'"):
        params.resolve(bad, notebook=paths.NOTEBOOKS / "ch6_experiments.ipynb")


def test_resolve_all_rewrites_only_what_changed(tmp_path):
    first = params.resolve_all("tiny", tmp_path)
    assert sorted(first) == sorted(r.stem for r in params.runs())
    assert params.resolve_all("tiny", tmp_path) == []
    assert len(params.resolve_all("quick", tmp_path)) == len(first)
    assert (tmp_path / "ch6_experiments" / "viapoint_computer.yaml").exists()


# -- sessions ------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_recorded_sessions_of_the_protocol_with_the_runs_settings_are_found(tmp_path):
    cfg = finished_session(tmp_path / "alice.jsonl", "viapoint_single")
    finished_session(tmp_path / "bob.jsonl", "viapoint_single", n_updates=2)
    finished_session(tmp_path / "carol.jsonl", "viapoint_multi")
    like = sessions.manual_config("viapoint_single", seed=0, n_updates=1)
    found, notes = recorded_sessions("viapoint_single", like, tmp_path)
    assert [p.name for p in found] == ["alice.jsonl"]
    assert len(notes) == 1 and "bob.jsonl" in notes[0]
    result = sessions.session_results(found[0])
    record = records.method_record(
        [result], source="human", config=cfg.to_dict(), expert=None, sessions=["alice.jsonl"]
    )
    assert record["trials"][0]["n_queries"] == result.n_queries


# -- real trials: byte-identical tables with one and two workers ----------------------------------------
@pytest.mark.slow
def test_tables_are_byte_identical_with_one_and_two_workers(tmp_path):
    from sarl_lib import pibb, tasks
    from sarl_lib.experts import ExpertConfig, make_expert
    from sarl_lib.learner import LearnerConfig

    task = tasks.TaskConfig(task="viapoint")
    specs = [
        trials.Spec(
            LearnerConfig(task=task, reward=kind, n_initial=4, pibb=pibb.PIBBConfig(n_updates=2)),
            make_expert(task, ExpertConfig(sigma=0.004)),
            2,
            11,
            kind,
        )
        for kind in ("single", "multi")
    ]
    specs.append(trials.Spec(trials.baseline_config("viapoint", n_updates=2), None, 2, 11, "pibb"))
    texts = []
    for n_jobs in (1, 2):
        done = trials.run_many(specs, n_jobs=n_jobs, cache=False, progress=False)
        methods = {
            s.name: records.method_record(
                t.results,
                source="true" if s.name == "pibb" else "computer",
                config=s.cfg.to_dict(),
                expert=cache.config_dict(s.expert),
            )
            for s, t in zip(specs, done)
        }
        record = records.experiment_record("viapoint_computer", {"profile": "test", "n_updates": 2}, methods)
        folder = tmp_path / str(n_jobs)
        records.save_record(record, folder)
        tables.save_results_table(record, folder)
        texts.append({p.name: p.read_bytes() for p in sorted(folder.iterdir())})
    assert texts[0] == texts[1]
    assert (
        json.loads(texts[0]["viapoint_computer.json"])["methods"]["multi"]["trials"][0]["n_initial_queries"]
        == 16
    )


def test_every_thesis_number_is_a_number():
    for name, table in THESIS.items():
        for col, values in table.get("columns", {}).items():
            for key, value in values.items():
                assert isinstance(value, (int, float)) and not isinstance(value, bool), (
                    name,
                    col,
                    key,
                    value,
                )


# -- the notebooks, headless on the tiny profile -------------------------------------------------------------
@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    """Two chapter-6 runs (a computer expert with variance features, a simulated human with reward surfaces)
    and chapter 7 over them, in scratch report and cache folders."""
    import papermill

    from sarl_lib import pibb

    root = tmp_path_factory.mktemp("ch67")
    mp = pytest.MonkeyPatch()
    mp.setenv("SARL_REPORT_DIR", str(root / "report"))
    mp.setenv("SARL_CACHE_DIR", str(root / "cache"))
    mp.setenv("MPLBACKEND", "Agg")
    cwd = root / "elsewhere"
    cwd.mkdir()
    t61 = tables.table_6_1(
        pibb.PIBBConfig(
            n_updates=params.resolve(paths.PARAMS / "ch2_policy_learning.yaml", "tiny")["n_updates"]
        ),
        THESIS["table-6-1"],
    )
    tables.save_table(t61, "table-6-1")  # chapter 2's table, as `make reproduce` leaves it
    values = {}
    for stem, extra in (
        ("ch6_experiments/viaplane_var_computer", {}),
        ("ch6_experiments/viapoint_human", {}),
        ("ch7_conclusions", {"require_all": False}),
    ):
        run = next(r for r in params.runs() if r.stem == stem)
        values[stem] = {**params.resolve(run.params_file, "tiny"), **extra}
        out = root / "report" / f"{stem}.ipynb"
        out.parent.mkdir(parents=True, exist_ok=True)
        papermill.execute_notebook(
            str(run.notebook_path),
            str(out),
            parameters=values[stem],
            kernel_name="python3",
            cwd=str(cwd),
            progress_bar=False,
            execution_timeout=600,
            start_timeout=120,
        )
    yield root, values
    mp.undo()


@pytest.mark.slow
def test_chapter_6_and_7_notebooks_write_tables_figures_records_and_the_index(executed):
    root, values = executed
    rep = root / "report"
    for name in (
        "table-6-6",
        "table-6-3",
        "ch6-viaplane_var_computer-details",
        "ch7-conclusions",
        "discrepancies",
        "ch7-outside-thesis-spread",
    ):
        assert (rep / "tables" / f"{name}.csv").exists() and (rep / "tables" / f"{name}.md").exists(), name
    figures = [
        f"fig-6-{n}-{k}"
        for n, k in (
            (23, "trajectories-single"),
            (24, "trajectories-multi"),
            (25, "convergence-single"),
            (26, "convergence-multi"),
            (8, "trajectories-single"),
            (9, "trajectories-multi"),
            (10, "convergence-single"),
            (11, "convergence-multi"),
            (12, "reward-surfaces-multi"),
        )
    ]
    for name in figures + ["ch6-viapoint_human-learning-curves"]:
        assert (rep / "figures" / f"{name}.png").stat().st_size > 10_000, name
    assert not (rep / "figures" / "fig-6-27-reward-surfaces-multi.png").exists()
    saved = records.load_records(rep / "results")
    assert set(saved) == {"viaplane_var_computer", "viapoint_human"}
    assert saved["viapoint_human"]["methods"]["single"]["source"] == "simulated"
    assert "n_jobs" not in saved["viapoint_human"]["parameters"]
    table = pd.read_csv(rep / "tables" / "table-6-3.csv")
    assert "single GP (simulated rater): reproduced" in table.columns
    assert "SIMULATED" in (rep / "tables" / "table-6-3.md").read_text()
    prov = json.loads((rep / "ch6_experiments" / "viapoint_human.provenance.json").read_text())
    assert prov["parameters"] == values["ch6_experiments/viapoint_human"]
    assert {"viapoint_human single GP", "viapoint_human multi GP", "PI^BB viapoint"} <= set(
        prov["experiments"]
    )
    page = (rep / "index.html").read_text()
    assert "table-6-6" in page and "fig-6-12-reward-surfaces-multi.png" in page and "ch7_conclusions" in page
    assert not list((root / "elsewhere").iterdir()), "a notebook wrote into its working folder"
    assert not any(rep.glob("**/*.tmp"))


# -- one beside-the-thesis table, the prose file, the page's pieces ----------------------------------------
def test_beside_thesis_puts_each_reproduced_value_beside_the_thesiss_and_flags_by_its_spread():
    rows = (tables.Row("distance", "m", "d_mean", "d_mean"), tables.Row("only ours", "-", "extra", None))
    cols = [
        tables.Column(
            "a", "a: ours", "a: thesis", {"d_mean": 0.5, "extra": 3}, {"d_mean": 0.3}, {"d_mean": 0.1}
        ),
        tables.Column("b", "b: ours", "b: thesis", {"d_mean": 0.35}, {"d_mean": 0.3}, {"d_mean": 0.1}),
    ]
    table, flags = tables.beside_thesis(rows, cols)
    assert list(table.columns) == ["measure", "unit", "a: ours", "a: thesis", "b: ours", "b: thesis"]
    assert table["a: ours"].tolist() == [0.5, 3.0] and table["a: thesis"].iloc[0] == 0.3
    assert np.isnan(table["a: thesis"].iloc[1]) and np.isnan(table["b: ours"].iloc[1])
    assert flags == {
        ("distance", "a"): "outside",
        ("only ours", "a"): "",
        ("distance", "b"): "within",
        ("only ours", "b"): "",
    }


def test_the_pibb_baseline_table_of_chapter_2_uses_the_same_builder():
    summary = {
        "viapoint_distance_mean": 1e-3,
        "viapoint_distance_std": 2e-4,
        "viaplane_sse_summary_mean": 2e-4,
        "n_rollouts": 250,
        "n_trials": 20,
    }
    col = tables.Column(
        "v",
        "viapoint: this run",
        "viapoint: thesis Table 6-4",
        summary,
        THESIS["table-6-4"]["columns"]["pibb"],
    )
    table, _ = tables.beside_thesis(tables.BASELINE_ROWS, [col])
    row = table.set_index("measure")
    assert (
        row.loc[
            "Average SSE viaplane (samples 600-800, the original's summary)", "viapoint: thesis Table 6-4"
        ]
        == THESIS["table-6-4"]["columns"]["pibb"]["viaplane_sse_mean"]
    )
    assert np.isnan(
        row.loc["Average SSE viaplane (samples 601-800, the expert's)", "viapoint: thesis Table 6-4"]
    )
    assert row.loc["Trials", "viapoint: this run"] == 20


def test_versus_thesis_and_thesis_stds():
    ratio, z = tables.versus_thesis(2.0, 1.0, 4, 1.0, 2.0, 16)  # se = sqrt(1/4 + 4/16) = sqrt(0.5)
    assert ratio == 2.0 and z == pytest.approx(1 / np.sqrt(0.5), rel=1e-12)
    assert tables.in_thesis_stds(0.4, 0.3, 0.05) == pytest.approx(2.0)
    assert np.isnan(tables.in_thesis_stds(1.0, 1.0, 0.0))


def test_every_check_has_its_claim_in_the_prose_file_and_back():

    assert [c.key for c in conclusions.CHECKS] == list(prose.claims())
    assert "{" not in "".join(c.rule for c in prose.claims().values())  # every {number} filled
    assert prose.claim("accuracy").rule.startswith("every mean <= 0.0418 m")


def test_verdict_counts_add_up_to_the_checks_in_a_fixed_order():
    counts = conclusions.verdict_counts(conclusions.conclusions(all_records()))
    assert sum(counts.values()) == len(conclusions.CHECKS) and counts["not testable"] == 2
    assert list(counts) == [
        v
        for v in ("holds", "partly", "does not hold", "not testable", "see tables", "missing")
        if v in counts
    ]
    assert conclusions.verdict_counts(records={}) == {"missing": len(conclusions.CHECKS)}
    assert cli.verdict_line({"holds": 5, "partly": 3}) == "5 holds, 3 partly"


def test_a_broken_prose_file_is_refused_naming_the_file_and_the_entry(tmp_path):

    text = (paths.PARAMS / "conclusions.yaml").read_text()
    (tmp_path / "conclusions.yaml").write_text(
        text.replace("    thesis: 6-2, 7-2\n", "    where: 6-2, 7-2\n", 1)
    )
    with pytest.raises(
        prose.ProseError,
        match=r"conclusions\.yaml: conclusions\.rollouts must have exactly the fields "
        r"claim, thesis, rule; missing \['thesis'\], unknown \['where'\]",
    ):
        prose.claims(tmp_path)
    (tmp_path / "conclusions.yaml").write_text(text.replace("  follows: thesis\n", "  follows: nobody\n", 1))
    with pytest.raises(prose.ProseError, match=r"discrepancies\[0\]\.follows = 'nobody' must be one of"):
        prose.claims(tmp_path)


def test_one_number_format_per_column_with_significant_digits():
    from sarl_lib.report.html import column_format

    fixed = column_format([0.015, 8, 20.5, float("nan")])
    assert [fixed(v) for v in (0.015, 8, 20.5, 3.8, float("nan"))] == ["0.0150", "8", "20.5", "3.80", ""]
    sci = column_format([7.5e-4, 0, 0.0121])
    assert [sci(v) for v in (7.5e-4, 0, 0.0121, 20.5)] == ["7.50e-4", "0", "1.21e-2", "2.05e1"]
    assert column_format(["a"])("a") == "a"


def test_results_html_marks_flags_with_a_dagger_and_leaves_equal_counts_plain():
    from sarl_lib.report.html import results_html

    record = fake_record("viapoint_computer", single=(0.03, 0, 20), multi=(0.02, 0, 40))
    table, flags = tables.results_table(record)
    cols = [
        (
            m,
            f"{records.column_label(m, record['methods'][m]['source'])}: reproduced",
            f"{records.METHOD_LABELS[m]}: thesis",
        )
        for m in records.METHODS
    ]
    page = str(results_html(table, flags, cols))
    assert page.count(tables.FLAG) == list(flags.values()).count("outside") >= 1
    assert "<td class='outside num'>3.00e-2 †</td>" in page
    # Initial number expert queries: 8 = 8 and 32 = 32 are "within" but not coloured; PI^BB's 0 = 0 neither
    assert "<td class='within num'>8</td>" not in page and "<td class='num'>8</td>" in page
    assert page.count("class='within") == sum(
        1
        for (m, k), s in flags.items()
        if s == "within"
        and table.set_index("measure").loc[m, [c for c in cols if c[0] == k][0][1]]
        != table.set_index("measure").loc[m, [c for c in cols if c[0] == k][0][2]]
    )


def test_inline_markup_of_the_prose():
    from sarl_lib.report.html import inline

    assert (
        str(inline("PI^BB needs fewer *during* learning, m^2, `x<1`"))
        == "PI<sup>BB</sup> needs fewer <em>during</em> learning, m², <code>x&lt;1</code>"
    )
    assert str(inline("a * b * c")) == "a * b * c"


def test_the_banner_names_a_profile_other_than_full():
    from sarl_lib.report.index import banner

    assert banner(["full"]) == ""
    assert "Profile tiny: not the thesis's settings" in banner(["tiny"])


def test_glance_points_pair_every_mean_with_the_thesiss_and_mark_the_simulated_rater():
    from sarl_lib.report import glance

    recs = all_records()
    pts = glance.points(recs)
    distance, sse, queries = (pts[t] for t, *_ in glance.PANELS)
    assert (
        len(distance) == 6 * 3 and len(sse) == 4 * 3 and len(queries) == 6 * 2
    )  # PI^BB asks nothing: left out
    first = distance[0]
    assert first.label == "6-2 single GP" and not first.simulated
    assert first.ours == recs["viapoint_computer"]["methods"]["single"]["summary"]["viapoint_distance_mean"]
    assert (first.thesis, first.thesis_std) == (1.5e-2, 1.21e-2)
    human = [p for p in distance if p.label.startswith("6-3 ")]
    assert [p.simulated for p in human] == [True, True, False] and np.isnan(human[0].thesis_std)
    assert [p.method for p in distance[:3]] == ["single", "multi", "pibb"]


def test_glance_figure_draws_each_method_in_its_report_colour_and_the_simulated_rows_hollow():
    from matplotlib.colors import to_hex

    from sarl_lib.figures import style
    from sarl_lib.report import glance

    fig = glance.glance_figure(all_records())
    ax = fig.axes[0]  # viapoint distance
    points = [l for l in ax.get_lines() if l.get_marker() in ("o", "s")]
    ours = [l for l in points if l.get_marker() == "o"]
    thesis = [l for l in points if l.get_marker() == "s"]
    assert {to_hex(l.get_color()) for l in thesis} == {style.METHOD_COLOURS["thesis"].lower()}
    by_label = {l.get_label(): to_hex(l.get_color()) for l in ours}
    assert by_label == {
        f"reproduced: {lab}": style.METHOD_COLOURS[m].lower()
        for m, lab in (("single", "single GP"), ("multi", "multi GP"), ("pibb", "PI$^{BB}$ RL"))
    }
    hollow = [l for l in ours if l.get_markerfacecolor() == "white"]
    simulated = [p for p in glance.points(all_records())[glance.PANELS[0][0]] if p.simulated]
    assert len(hollow) == len(simulated) == 6  # the two SARL rows of Tables 6-3, 6-5, 6-7: a simulated rater
    assert fig.get_size_inches()[0] == style.WIDTH
    plt.close(fig)


def test_what_the_run_shows_quotes_the_record_and_the_thesis():
    record = fake_record("viaplane_computer", single=(0.04, 5e-3, 45))
    text = chapter6.run_shows(record, ("a.jsonl: not used",))
    s = record["methods"]["single"]["summary"]
    f = tables.format_number
    assert (
        f"viapoint distance {f(s['viapoint_distance_mean'])} ± {f(s['viapoint_distance_std'])} m (thesis "
        "0.0418 ± 0.0509)" in text
    )
    assert "Table 6-4" in text and "Sessions not used: a.jsonl: not used" in text
    human = chapter6.run_shows(fake_record("viapoint_human", n=1))
    assert "ONE simulated-rater trial per method" in human


def test_what_the_reproduction_shows_counts_the_verdicts_and_the_computer_table_flags():
    recs = all_records(viapoint_computer=fake_record("viapoint_computer", single=(0.03, 0, 20)))
    conc, outside = conclusions.conclusions(recs), tables.all_flagged(recs)
    text = chapter7.reproduction_shows(recs, conc, outside, "full")
    counts = conclusions.verdict_counts(conc)
    assert all(f"{n} {v}" in text for v, n in counts.items())
    n_computer = int(outside["table"].isin(["table-6-2", "table-6-4", "table-6-6"]).sum())
    assert f"{n_computer} reproduced mean(s) of the computer-expert Tables" in text and "SIMULATED" in text


def test_short_measure_names_of_the_summary():
    from sarl_lib.report.index import short_measure

    assert [
        short_measure(m)
        for m in (
            "Average distance viapoint",
            "Distance viapoint",
            "SSE viaplane",
            "Average number expert queries",
            "other",
        )
    ] == ["distance", "distance", "SSE", "queries", "other"]
