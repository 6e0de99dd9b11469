"""A fresh checkout in a folder whose path has a space: venv, recipes and the estimate step (issue 22).

One copy of this checkout's files (what a clone of the working tree holds: tracked and new files, no
``report/``, ``.cache`` or ``.venv``) under ``<tmp>/with space/x``, with its own ``make venv`` (about a
minute with a warm uv cache), shared by the tests below.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

from sarl_lib import paths
from sarl_lib.runs import params

pytestmark = pytest.mark.slow


def _make(checkout: Path, *args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    """``make args`` in ``checkout``; past ``timeout`` its process group is killed and the test fails."""
    env = {k: v for k, v in os.environ.items() if k not in ("SARL_REPORT_DIR", "SARL_CACHE_DIR", "MAKEFLAGS")}
    cmd = ["make", "--no-print-directory", *args]
    proc = subprocess.Popen(
        cmd,
        cwd=checkout,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f"{' '.join(cmd)} still ran after {timeout:g} s: {out[-1000:]}{err[-1000:]}")
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


@pytest.fixture(scope="module")
def checkout(tmp_path_factory) -> Path:
    """The copy, its venv built; a 'huge' profile whose chapter-8 block makes the run weeks long."""
    root = tmp_path_factory.mktemp("checkout") / "with space" / "x"
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=paths.ROOT,
        capture_output=True,
        check=True,
    ).stdout.split(b"\0")
    for name in filter(None, (n.decode() for n in listed)):
        if (paths.ROOT / name).is_file():
            (root / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(paths.ROOT / name, root / name)
    built = _make(root, "venv")
    assert built.returncode == 0, built.stdout[-2000:] + built.stderr[-2000:]
    shutil.copy2(root / "params" / "profiles" / "tiny.yaml", root / "params" / "profiles" / "huge.yaml")
    with (root / "params" / "ch8_beyond.yaml").open("a") as fh:
        fh.write("huge:\n  n_trials: 10000\n  n_updates: 1000\n")
    return root


def test_every_absolute_path_of_a_recipe_is_one_word(checkout):
    """``make -n`` prints the recipes as the shell gets them: the checkout's path stays one argument."""
    dry = _make(checkout, "-n", "reproduce", "PROFILE=tiny")
    assert dry.returncode == 0, dry.stderr[-2000:]
    words = [shlex.split(line) for line in dry.stdout.splitlines() if str(checkout) in line]
    assert words, dry.stdout[-2000:]
    for line in words:
        for word in line:
            assert "space" not in word or str(checkout) in word, (word, line)
    cwds = [line[line.index("--cwd") + 1] for line in words if "--cwd" in line]
    logs = [w for line in words for w in line if w.startswith("SARL_ROLLOUT_LOG=")]
    assert len(cwds) == len(params.runs()) and set(cwds) == {str(checkout)}
    assert logs == [f"SARL_ROLLOUT_LOG={checkout}/report/logs/rollouts.jsonl"]


def test_a_run_past_a_day_stops_before_anything_is_built(checkout):
    stopped = _make(checkout, "reproduce", "PROFILE=huge", timeout=120)
    assert stopped.returncode != 0
    assert "error: PROFILE=huge has " in stopped.stderr
    assert "run `make reproduce PROFILE=huge CONFIRM=1` to start it anyway" in stopped.stderr
    report = checkout / "report"
    assert not list(report.rglob("*.ipynb")) and not (report / "params").exists()  # before any notebook
    checked = _make(checkout, "check-params", "PROFILE=huge", timeout=120)  # checking asks nothing
    assert checked.returncode == 0 and "estimate" not in checked.stdout + checked.stderr, checked.stderr


def test_a_confirmed_run_builds_its_chapters_in_the_checkout(checkout):
    """With CONFIRM=1 the run starts; with one run file (chapter 1, tiny settings under 'huge') it builds that
    chapter through the quoted recipes, records its rollouts in the run's log, and stops only where the
    report's other tables are missing."""
    run = _make(checkout, "reproduce", "PROFILE=huge", "CONFIRM=1", "RUN_FILES=params/ch1_introduction.yaml")
    said = run.stdout + run.stderr
    assert "estimate: PROFILE=huge has " in run.stdout, said[-3000:]
    assert "Error 127" not in said and "command not found" not in said, said[-3000:]
    assert (checkout / "report" / "ch1_introduction.ipynb").is_file(), said[-3000:]
    record = json.loads((checkout / "report" / "logs" / "reproduce.jsonl").read_text().splitlines()[-1])
    assert record["profile"] == "huge" and record["rollouts_simulated"] > 0, record  # the log's path held
    assert run.returncode != 0 and "make reproduce left no table-6-" in said, said[-3000:]
