"""``make chapter CH=...``: one chapter rebuilt by the reproduce rules, then its page and the index.

On the tiny report of the test session (``conftest.tiny_report``): with nothing changed it says "up to
date" and writes nothing (the report's own profile is used when PROFILE is not given, so no other chapter
goes stale); ``FORCE=1`` runs the notebook again and rewrites its HTML page and the index, with the same
table bytes; CH names a chapter (``ch3``, ``ch6``: all its runs) or a run (``ch6_experiments/<run>``); a CH
that names no run is refused with the list of runs.
"""

from __future__ import annotations

import os
import subprocess

import pytest

from sarl_lib import paths


def _make_chapter(*args: str, report=None, ratings=None, cache=None) -> subprocess.CompletedProcess:
    env = {**os.environ}
    for key in ("SARL_REPORT_DIR", "SARL_RATINGS_DIR", "PROFILE"):
        env.pop(key, None)
    if cache is not None:
        env["SARL_CACHE_DIR"] = str(cache)
    where = [f"REPORT={report}"] if report else []
    where += [f"RATINGS={ratings}"] if ratings else []
    return subprocess.run(
        ["make", "--no-print-directory", "chapter", *args, *where],
        cwd=paths.ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=3600,
    )


def test_a_chapter_that_names_no_run_is_refused(tmp_path):
    done = _make_chapter("CH=ch99", report=tmp_path / "report")
    assert done.returncode == 2
    said = done.stdout + done.stderr
    assert "CH=ch99 names no run; runs: " in said
    listed = said.split("runs: ", 1)[1].split("\n", 1)[0].split()
    assert {"ch1_introduction", "ch6_experiments/viapoint_computer", "ch9_feedback"} <= set(listed)
    done = _make_chapter(report=tmp_path / "report")
    assert done.returncode == 2 and "make chapter needs CH=" in done.stdout + done.stderr
    assert not (tmp_path / "report").exists()


@pytest.mark.slow  # the tiny reproduce of the test session, and one notebook run again
def test_up_to_date_then_forced_rebuilds_the_page_and_the_index(tiny_report):
    report = tiny_report.report
    kw = dict(report=report, ratings=tiny_report.ratings, cache=tiny_report.cache)
    index, notebook = report / "index.html", report / "ch3_reward_learning.ipynb"
    page = report / "notebooks" / "ch3_reward_learning.html"
    tables = {p.name: p.read_bytes() for p in (report / "tables").glob("*")}
    before = {p: p.stat().st_mtime_ns for p in (index, notebook, page)}
    for ch in ("ch3", "ch6", "ch6_experiments/viapoint_computer"):
        done = _make_chapter(f"CH={ch}", **kw)
        assert done.returncode == 0, done.stdout + done.stderr
        assert f"make chapter CH={ch}: up to date" in done.stdout and "profile tiny" in done.stdout
    assert {p: p.stat().st_mtime_ns for p in before} == before
    done = _make_chapter("CH=ch3", "FORCE=1", **kw)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "ch3 reward_learning" in done.stdout + done.stderr and "rebuilt" in done.stdout
    assert all(p.stat().st_mtime_ns > before[p] for p in before)
    assert {p.name: p.read_bytes() for p in (report / "tables").glob("*")} == tables


@pytest.mark.slow  # both learners on the task (tiny profile), the notebook run once
def test_your_own_task_runs_from_its_file_through_make_chapter(tmp_path, monkeypatch):
    """``make chapter CH=tasks/viapoint_400`` runs notebooks/own_task.ipynb on the task file alone: the
    executed notebook, its figure and the summary, whose numbers are those the runner computes (same cache);
    a task file that does not exist is refused naming it, before any notebook runs."""
    import json

    from sarl_lib.runs import own_task

    report, cache = tmp_path / "report", tmp_path / "cache"
    done = _make_chapter("CH=tasks/viapoint_400", "PROFILE=tiny", report=report, cache=cache)
    assert done.returncode == 0, done.stdout + done.stderr
    assert (report / "tasks" / "viapoint_400.ipynb").exists()
    assert (report / "figures" / "own-task-viapoint_400.png").stat().st_size > 10_000
    written = json.loads((report / "own-tasks" / "viapoint_400-tiny.json").read_text())
    monkeypatch.setenv("SARL_CACHE_DIR", str(cache))
    direct = own_task.run("viapoint_400", "tiny")
    assert written == json.loads(json.dumps(direct))
    done = _make_chapter("CH=tasks/no_such_task", "PROFILE=tiny", report=report, cache=cache)
    assert done.returncode != 0 and "no_such_task" in done.stdout + done.stderr
    assert not (report / "tasks" / "no_such_task.ipynb").exists()
