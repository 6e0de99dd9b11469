"""The chapter notebooks (1-5), executed headless by papermill on the tiny profile.

Each runs in a kernel started in a scratch folder (not the repository: paths come from sarl_lib.paths),
with the report and the trial cache redirected to scratch folders, so the real report/ is untouched.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import papermill
import pytest

from sarl_lib import paths
from sarl_lib.runs import params

pytestmark = pytest.mark.slow

CHAPTERS = {
    "ch1_introduction": {
        "figures": ["fig-1-1-detour", "fig-1-2-viapoint-task", "fig-1-3-viaplane-task"],
        "tables": ["ch1-detour", "ch1-initial-policy"],
    },
    "ch2_policy_learning": {
        "figures": [
            "ch2-learning-curves",
            "ch2-learning-curves-viapoint-distance",
            "ch2-trajectories-viapoint",
            "ch2-trajectories-viapoint_viaplane",
        ],
        "tables": ["table-6-1", "pibb-baseline"],
    },
    "ch3_reward_learning": {
        "figures": ["ch3-segment-features", "ch3-return-vs-features"],
        "tables": ["ch3-example-features", "ch3-feature-correlations"],
    },
    "ch4_active_reward_learning": {
        "figures": ["ch4-gp-fit", "fig-4-2-epd"],
        "tables": ["ch4-gp-search", "ch4-gp-hyperparameters", "ch4-gp-bounds", "ch4-epd-batch"],
    },
    "ch5_segmented_arl": {
        "figures": [
            "fig-5-1-segmentation",
            "ch5-segment-epd",
            "ch5-epd-multi",
            "ch5-convergence-single",
            "ch5-convergence-multi",
            "ch5-reward-surfaces-multi",
            "ch5-final-trajectories",
        ],
        "tables": ["ch5-model-layouts", "ch5-table-6-2-one-run"],
    },
}


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    root = tmp_path_factory.mktemp("notebooks")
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
            papermill.execute_notebook(
                str(run.notebook_path),
                str(out),
                parameters=values,
                kernel_name="python3",
                cwd=str(kernel_cwd),
                progress_bar=False,
                execution_timeout=300,
                start_timeout=120,
            )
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


def test_ch2_tables_hold_the_thesis_numbers_beside_the_run(scratch, execute):
    execute("ch2_policy_learning")
    table = pd.read_csv(scratch / "report" / "tables" / "pibb-baseline.csv").set_index("measure")
    thesis = params.thesis_values()
    assert (
        table.loc["Average distance viapoint", "viapoint: thesis Table 6-2"]
        == thesis["table-6-2"]["columns"]["pibb"]["viapoint_distance_mean"]
    )
    assert (
        table.loc[
            "Average SSE viaplane (samples 600-800, the original's summary)",
            "viapoint + viaplane: thesis Table 6-4",
        ]
        == thesis["table-6-4"]["columns"]["pibb"]["viaplane_sse_mean"]
    )
    assert (
        table.loc["Trials", "viapoint: this run"]
        == params.resolve(paths.PARAMS / "ch2_policy_learning.yaml", "tiny")["n_trials"]
    )
    t61 = pd.read_csv(scratch / "report" / "tables" / "table-6-1.csv").set_index("parameter")
    assert t61.loc["n_new", "this run"] == 5 and t61.loc["h", "this run"] == 10


def test_ch5_table_holds_the_thesis_numbers_beside_the_run(scratch, execute):
    values = execute("ch5_segmented_arl")
    table = pd.read_csv(scratch / "report" / "tables" / "ch5-table-6-2-one-run.csv").set_index("measure")
    columns = params.thesis_values("table-6-2")["columns"]
    for kind, label in (("single_gp", "single GP"), ("multi_gp", "multi GP")):
        assert (
            table.loc["Average distance viapoint", f"{label}: Table 6-2"]
            == columns[kind]["viapoint_distance_mean"]
        )
        assert (
            table.loc["Average number expert queries", f"{label}: Table 6-2"]
            == columns[kind]["n_queries_mean"]
        )
        assert table.loc["Initial number expert queries", f"{label}: this run"] == values["n_initial"] * (
            1 if kind == "single_gp" else 4
        )
        assert np.isnan(table.loc["Standard deviation distance viapoint", f"{label}: this run"])  # one run
    prov = json.loads((scratch / "report" / "ch5_segmented_arl.provenance.json").read_text())
    assert set(prov["seeds"]) == {"ch5 single GP", "ch5 multi GP"}


def test_ch4_search_table_compares_both_methods_on_every_data_set(scratch, execute):
    execute("ch4_active_reward_learning")
    table = pd.read_csv(scratch / "report" / "tables" / "ch4-gp-search.csv")
    counts = table.groupby("dataset")["method"].agg(lambda m: tuple(sorted(set(m))))
    assert all(v == ("lbfgsb", "trust-region-cvxpy") for v in counts)
    assert (table["lml - best of data set"] <= 1e-12).all()
    assert (table[table["method"] == "lbfgsb"]["n_qp_solves"] == 0).all()
