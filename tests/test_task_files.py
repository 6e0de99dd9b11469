"""Tasks as data (params/tasks/*.yaml, sarl_lib.tasks.load_task): the thesis's two tasks as files.

The files must hold the constants of sarl_lib.tasks (the thesis's numbers, facts §2) and give the hand-coded
returns bit for bit; the closed forms of a new viapoint are checked on hand-built trajectories; a bad file
fails naming its key.
"""

from __future__ import annotations

import subprocess
from types import SimpleNamespace

import numpy as np
import pytest

from sarl_lib import config, paths, tasks
from sarl_lib.runs import own_task, params
from sarl_lib.thesis import DataFileError

THESIS = {
    "viapoint": tasks.TaskConfig(task="viapoint"),
    "viapoint_viaplane": tasks.TaskConfig(task="viapoint_viaplane"),
}


@pytest.mark.parametrize("name", sorted(THESIS))
def test_the_thesis_task_files_hold_the_constants(name):
    spec, cfg = tasks.load_task(name), THESIS[name]
    assert spec.viapoints == ((*tasks.VIAPOINT, tasks.VIAPOINT_SAMPLE),)
    assert spec.segments == tasks.SEGMENTS
    assert spec.plane == (None if name == "viapoint" else (tasks.PLANE_X, *tasks.PLANE_SAMPLES))
    assert (spec.w_point, spec.w_plane) == (cfg.w_point, cfg.w_plane)
    if name == "viapoint_viaplane":
        assert (spec.singularity_penalty, spec.singularity_radius) == (cfg.singularity_penalty, 0.9)
    else:
        assert spec.singularity_penalty == 0.0  # VPSingleSegmentExpert: no penalty


@pytest.mark.parametrize("name", sorted(THESIS))
def test_the_thesis_task_files_give_the_hand_coded_returns_bit_for_bit(name):
    rng = np.random.default_rng(23)
    trajs = rng.uniform(-0.7, 0.7, size=(64, 800, 2))  # some reach past 0.9 m, some segments do not
    spec, cfg = tasks.load_task(name), THESIS[name]
    assert np.array_equal(tasks.spec_return(trajs, spec), tasks.true_return(trajs, cfg))
    assert np.array_equal(tasks.spec_segment_returns(trajs, spec), tasks.true_segment_returns(trajs, cfg))
    assert tasks.spec_return(trajs[0], spec) == tasks.true_return(trajs[0], cfg)


def test_a_config_naming_a_task_file_uses_its_viapoint():
    traj = np.tile([0.1, 0.2], (800, 1))
    traj[399] = (0.33, 0.56)  # the new task's viapoint sample: distance 0.05 m
    cfg = tasks.TaskConfig(task="viapoint", spec="viapoint_400")
    assert tasks.true_return(traj, cfg) == pytest.approx(-(0.05**2), abs=1e-15)
    # at the thesis's sample 300 the tool rests at (0.1, 0.2): ||(0.2, 0.4)||^2 = 0.2
    assert tasks.true_return(traj, THESIS["viapoint"]) == pytest.approx(-0.2, abs=1e-15)
    seg = tasks.true_segment_returns(traj, cfg)
    assert seg[1] == pytest.approx(-(0.05**2), abs=1e-15) and seg[[0, 2, 3]].tolist() == [0.0, 0.0, 0.0]


def test_the_default_config_is_stored_as_before():
    """Cache keys and session files hold TaskConfig.to_dict(): no spec key unless one is named."""
    assert config.to_dict(THESIS["viapoint"]) == {
        "task": "viapoint",
        "w_point": 1.0,
        "w_plane": 1.0,
        "singularity_penalty": 10.0,
        "singularity_radius": 0.9,
    }
    assert config.to_dict(tasks.TaskConfig(task="viapoint", spec="viapoint_400"))["spec"] == "viapoint_400"


GOOD = """title: t
viapoints:
  - {x: 0.3, y: 0.6, sample: 400}
plane: null
segments: [[1, 200], [201, 400], [401, 600], [601, 800]]
weights: {point: 1.0, plane: 1.0}
singularity: null
"""


@pytest.mark.parametrize(
    "old, new, message",
    [
        (
            "sample: 400",
            "sample: 801",
            "viapoints[0].sample: must be a whole sample number in 1..800, got 801",
        ),
        (
            "sample: 400",
            "sample: 400.0",
            "viapoints[0].sample: must be a whole sample number in 1..800, got 400.0",
        ),
        ("{x: 0.3, y: 0.6, sample: 400}", "{x: 0.3, sample: 400}", "viapoints[0]: missing key 'y'"),
        ("[201, 400], [401, 600]", "[201, 400], [402, 600]", "segments[2]: must start at sample 401"),
        ("[601, 800]]", "[601, 799]]", "segments: must cover samples 1..800"),
        ("plane: null", "plane: {x: 0.5, first: 700, last: 601}", "plane.last: must not be before"),
        ("weights: {point: 1.0, plane: 1.0}", "weights: {point: -1.0, plane: 1.0}", "weights.point: must be"),
        ("singularity: null", "singularity: {penalty: 10.0}", "singularity: missing key 'radius'"),
        ("title: t", "title: t\nviapiont: 1", "unknown key 'viapiont'"),
    ],
)
def test_a_bad_task_file_is_refused_naming_the_key(tmp_path, old, new, message):
    assert old in GOOD
    path = tmp_path / "mine.yaml"
    path.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(
        DataFileError, match=message.replace("[", r"\[").replace("]", r"\]").replace(".", r"\.")
    ):
        tasks.load_task(path)
    (tmp_path / "ok.yaml").write_text(GOOD)
    assert tasks.load_task(tmp_path / "ok.yaml").viapoints == ((0.3, 0.6, 400),)


def test_a_missing_or_misnamed_task_is_refused():
    with pytest.raises(DataFileError, match="params/tasks/no_such_task.yaml: file not found"):
        tasks.TaskConfig(task="viapoint", spec="no_such_task")
    with pytest.raises(DataFileError, match="task name must be"):
        tasks.load_task("../thesis")


def test_the_runner_summarises_the_distance_to_each_viapoint_at_its_sample():
    spec = tasks.load_task("viapoint_400")
    runs = []
    for offset in (0.03, 0.05):  # p_400 = v + (offset, 0): distances 0.03 and 0.05 m
        traj = np.zeros((800, 2))
        traj[399] = (0.3 + offset, 0.6)
        runs.append(SimpleNamespace(final_traj=traj, n_queries=10, n_rollouts=28))
    got = own_task.summary(spec, runs)
    assert got["viapoint_1_distance_m"]["mean"] == pytest.approx(0.04, abs=1e-12)
    assert got["viapoint_1_distance_m"]["std"] == pytest.approx(0.01, abs=1e-12)
    assert (got["n_trials"], got["n_queries_mean"], got["n_rollouts_mean"]) == (2, 10.0, 28.0)
    assert "plane_sse_m2" not in got


@pytest.mark.slow
def test_the_example_task_runs_with_both_learners_from_its_file_alone(tmp_path, monkeypatch, capsys):
    """docs/your-own-task.md's command, on the tiny profile, into a scratch report folder and cache."""
    monkeypatch.setenv("SARL_REPORT_DIR", str(tmp_path / "report"))
    monkeypatch.setenv("SARL_CACHE_DIR", str(tmp_path / "cache"))
    assert own_task.main(["viapoint_400", "--profile", "tiny"]) == 0
    out = capsys.readouterr().out
    assert "single GP: viapoint 1 distance m" in out and "multi GP: viapoint 1 distance m" in out
    written = (tmp_path / "report" / "own-tasks" / "viapoint_400-tiny.json").read_text()
    assert '"task": "viapoint_400"' in written


def test_task_files_are_data_not_runs():
    """Neither the run list nor make reproduce's notebook list holds params/tasks/ (make's own database)."""
    assert (paths.PARAMS / "tasks" / "viapoint_400.yaml").exists()
    assert not [r for r in params.runs() if r.notebook == "tasks" or "tasks" in r.params_file.parts]
    db = subprocess.run(
        ["make", "-pnq", "-o", ".venv/.installed", "help"], cwd=paths.ROOT, capture_output=True, text=True
    ).stdout
    (chapters,) = [line for line in db.splitlines() if line.startswith("CHAPTERS :=")]
    assert "ch1_introduction" in chapters and "tasks" not in chapters
