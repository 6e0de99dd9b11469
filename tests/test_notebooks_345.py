"""The chapter 3-5 notebooks, executed headless by papermill on the tiny profile (as tests/test_notebooks.py
does for chapters 1-2, whose chapter list is its own).

Each runs in a kernel started in a scratch folder (not the repository: paths come from sarl_lib.paths),
with the report and the trial cache redirected to scratch folders, so the real report/ is untouched.
"""
from __future__ import annotations

import json

import pandas as pd
import papermill
import pytest

from sarl_lib import params

pytestmark = pytest.mark.slow

CHAPTERS = {
    "ch3_reward_learning": {
        "figures": ["ch3-segment-features", "ch3-return-vs-features"],
        "tables": ["ch3-example-features", "ch3-feature-correlations"],
    },
    "ch4_active_reward_learning": {
        "figures": ["ch4-gp-fit", "fig-4-2-epd"],
        "tables": ["ch4-gp-search", "ch4-gp-hyperparameters", "ch4-gp-bounds", "ch4-epd-batch"],
    },
    "ch5_segmented_arl": {
        "figures": ["fig-5-1-segmentation", "ch5-segment-epd", "ch5-epd-multi", "ch5-convergence-single",
                    "ch5-convergence-multi", "ch5-reward-surfaces-multi", "ch5-final-trajectories"],
        "tables": ["ch5-model-layouts", "ch5-table-6-2-one-run"],
    },
}


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    root = tmp_path_factory.mktemp("notebooks345")
    mp = pytest.MonkeyPatch()
    mp.setenv("SARL_REPORT_DIR", str(root / "report"))
    mp.setenv("SARL_CACHE_DIR", str(root / "cache"))
    mp.setenv("MPLBACKEND", "Agg")
    yield root
    mp.undo()


@pytest.fixture(scope="module")
def execute(scratch):
    """Execute a chapter once per session (memoised); returns its resolved parameters."""
    done: dict[str, dict] = {}

    def run_chapter(chapter: str) -> dict:
        if chapter not in done:
            run = next(r for r in params.runs() if r.stem == chapter)
            values = params.resolve(run.params_file, "tiny")
            kernel_cwd = scratch / "elsewhere"
            kernel_cwd.mkdir(exist_ok=True)
            out = scratch / "report" / f"{chapter}.ipynb"
            out.parent.mkdir(parents=True, exist_ok=True)
            papermill.execute_notebook(str(run.notebook_path), str(out), parameters=values,
                                       kernel_name="python3", cwd=str(kernel_cwd), progress_bar=False,
                                       execution_timeout=300, start_timeout=120)
            done[chapter] = values
        return done[chapter]

    return run_chapter


@pytest.mark.parametrize("chapter", sorted(CHAPTERS))
def test_chapter_runs_headless(chapter, scratch, execute):
    values = execute(chapter)
    kernel_cwd = scratch / "elsewhere"
    report = scratch / "report"
    for name in CHAPTERS[chapter]["figures"]:
        assert (report / "figures" / f"{name}.png").stat().st_size > 10_000, name
        assert (report / "figures" / f"{name}.pdf").exists(), name
    for name in CHAPTERS[chapter]["tables"]:
        table = pd.read_csv(report / "tables" / f"{name}.csv")
        assert len(table) > 0, name
        assert (report / "tables" / f"{name}.md").read_text().count("|") > 4, name
    prov = json.loads((report / f"{chapter}.provenance.json").read_text())
    assert prov["parameters"] == values
    assert prov["environment_lock_sha256"] and prov["versions"]["numpy"]
    assert not list(kernel_cwd.iterdir()), "the notebook wrote into its working folder"
    assert not any(report.glob("**/*.tmp")), "a temporary file was left behind"


def test_ch5_table_holds_the_thesis_numbers_beside_the_run(scratch, execute):
    values = execute("ch5_segmented_arl")
    table = pd.read_csv(scratch / "report" / "tables" / "ch5-table-6-2-one-run.csv").set_index("measure")
    columns = params.thesis_values("table-6-2")["columns"]
    for kind, label in (("single_gp", "single GP"), ("multi_gp", "multi GP")):
        assert table.loc["Distance viapoint [m]", f"{label}: Table 6-2 mean"] == columns[kind]["viapoint_distance_mean"]
        assert table.loc["Expert queries (initial included)", f"{label}: Table 6-2 mean"] == columns[kind]["n_queries_mean"]
        assert table.loc["Initial expert queries", f"{label}: this run"] == \
            values["n_initial"] * (1 if kind == "single_gp" else 4)
    prov = json.loads((scratch / "report" / "ch5_segmented_arl.provenance.json").read_text())
    assert set(prov["seeds"]) == {"ch5 single GP", "ch5 multi GP"}


def test_ch4_search_table_compares_both_methods_on_every_data_set(scratch, execute):
    execute("ch4_active_reward_learning")
    table = pd.read_csv(scratch / "report" / "tables" / "ch4-gp-search.csv")
    counts = table.groupby("dataset")["method"].agg(lambda m: tuple(sorted(set(m))))
    assert all(v == ("lbfgsb", "trust-region-cvxpy") for v in counts)
    assert (table["lml - best of data set"] <= 1e-12).all()
    assert (table[table["method"] == "lbfgsb"]["n_qp_solves"] == 0).all()
