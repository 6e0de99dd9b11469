"""One run at a time per report folder, and only its real targets counted and published.

- the lock of ``sarl_lib.runs.lock``, two processes at once: the second is refused at once naming the holder;
  a SIGKILLed holder frees it and its record is taken over with a line saying so (and the temporary files it
  left are removed); a killed wrapper whose run goes on keeps it held; the command's exit code and SIGTERM
  pass through;
- the same through ``make reproduce PROFILE=tiny``: two runs into one folder, the second stops within
  seconds naming the first;
- the notebooks counted (the run record) and published (the HTML pages) are the runs' targets only: no
  temporary, failed or dot-file notebook.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import pytest
from conftest import make_reproduce

from sarl_lib import files
from sarl_lib.report import pages
from sarl_lib.runs import lock, params, provenance

PY = sys.executable


def _wrapped(report: Path, what: str, *command: str, **popen) -> subprocess.Popen:
    """``python -m sarl_lib.runs.lock REPORT --what WHAT -- COMMAND`` in a new session."""
    return subprocess.Popen(
        [PY, "-m", "sarl_lib.runs.lock", str(report), "--what", what, "--", *command],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        **popen,
    )


def _holder(report: Path, timeout: float = 60) -> dict:
    """The record in the report's lock file, once a holder has written it."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        path = report / lock.LOCK_NAME
        text = path.read_text() if path.exists() else ""
        if text.strip():
            return json.loads(text)
        time.sleep(0.05)
    raise AssertionError(f"no holder recorded in {report / lock.LOCK_NAME}")


def _second(report: Path) -> tuple[subprocess.CompletedProcess, float]:
    start = time.monotonic()
    proc = subprocess.run(
        [PY, "-m", "sarl_lib.runs.lock", str(report), "--", PY, "-c", "print('the second run ran')"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    return proc, time.monotonic() - start


def _waiting_child(go: Path, code: int = 0) -> list[str]:
    """A command that waits for the file ``go`` and exits with ``code``; a SIGTERM ends it with 143."""
    return [
        PY,
        "-c",
        f"import os, time\nwhile not os.path.exists({str(go)!r}): time.sleep(0.05)\nraise SystemExit({code})",
    ]


def test_a_second_run_into_the_same_folder_is_refused_at_once_naming_the_holder(tmp_path):
    report = tmp_path / "report"
    first = _wrapped(report, "make reproduce PROFILE=tiny", *_waiting_child(tmp_path / "go", code=7))
    held = _holder(report)
    assert held["pid"] == first.pid and held["command"] == "make reproduce PROFILE=tiny"
    second, seconds = _second(report)
    assert second.returncode == lock.BUSY and seconds < 10, (second, seconds)
    assert "the second run ran" not in second.stdout
    said = second.stderr
    for needle in (f"pid {first.pid}", f"started {held['started']}", "make reproduce PROFILE=tiny", "kill"):
        assert needle in said, said
    (tmp_path / "go").touch()
    assert first.wait(timeout=60) == 7, "the command's exit code passes through"
    assert (report / lock.LOCK_NAME).read_text() == "", "a clean end empties the record"
    third, _ = _second(report)
    assert (
        third.returncode == 0 and "the second run ran" in third.stdout and "taking over" not in third.stderr
    )
    print(f"\nlock: the second run was refused in {seconds:.2f} s naming pid {first.pid}")


def test_a_killed_holder_frees_the_lock_and_the_next_run_takes_it_over(tmp_path):
    report = tmp_path / "report"
    first = _wrapped(report, "the killed run", *_waiting_child(tmp_path / "never"))
    held = _holder(report)
    left = report / "tables" / ".table-6-2.csv.0a1b2c3d.tmp"  # what a writer killed mid-write leaves
    left.parent.mkdir()
    left.write_text("half a tab")
    os.killpg(first.pid, signal.SIGKILL)  # the wrapper and its command, as a kill -9 of the run
    first.wait(timeout=60)
    second, _ = _second(report)
    assert second.returncode == 0 and "the second run ran" in second.stdout, second
    said = second.stderr
    assert f"taking over the lock of {report}/ from pid {held['pid']}" in said and "the killed run" in said, (
        said
    )
    assert "without releasing it" in said and "removed 1 temporary files" in said and not left.exists(), said


def test_the_lock_stays_held_while_the_command_of_a_killed_wrapper_runs(tmp_path):
    """The command inherits the lock: killing the wrapper alone does not let a second run in beside the
    first's make; the refusal names the processes still holding it."""
    report = tmp_path / "report"
    first = _wrapped(report, "orphaned run", *_waiting_child(tmp_path / "go"))
    held = _holder(report)
    deadline = time.monotonic() + 30
    while not (children := _children(first.pid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    os.kill(first.pid, signal.SIGKILL)
    first.wait(timeout=60)
    second, _ = _second(report)
    assert second.returncode == lock.BUSY, second
    assert f"pid {held['pid']}" in second.stderr and "that process is gone" in second.stderr, second.stderr
    assert f"kill {children[0]}" in second.stderr, second.stderr
    (tmp_path / "go").touch()
    deadline = time.monotonic() + 30
    while _alive(children[0]) and time.monotonic() < deadline:
        time.sleep(0.05)
    third, _ = _second(report)
    assert third.returncode == 0 and "taking over" in third.stderr, third


def test_sigterm_to_the_holder_reaches_its_command(tmp_path):
    report = tmp_path / "report"
    handler = (
        "import signal, time\nsignal.signal(signal.SIGTERM, lambda *a: exit(5))\n"
        "print('up', flush=True)\ntime.sleep(60)"
    )
    first = _wrapped(report, "terminated run", PY, "-c", handler)
    _holder(report)
    assert first.stdout.readline().strip() == "up"
    os.kill(first.pid, signal.SIGTERM)
    assert first.wait(timeout=30) == 5 and (report / lock.LOCK_NAME).read_text() == ""


def _children(pid: int) -> list[int]:
    try:
        return [int(p) for p in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}/stat").exists() and Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"


def test_two_make_reproduce_into_one_folder_the_second_stops_naming_the_first(tmp_path):
    report = tmp_path / "report"
    runs = [make_reproduce(report, tmp_path / "cache")]
    try:
        held = _holder(report, timeout=300)
        start = time.monotonic()
        runs.append(make_reproduce(report, tmp_path / "cache"))
        said, _ = runs[1].communicate(timeout=120)
        seconds = time.monotonic() - start
        assert runs[1].returncode != 0 and seconds < 60, (seconds, said)
        assert f"is in use by pid {held['pid']}, started {held['started']}" in said, said
        assert f"make reproduce PROFILE=tiny REPORT={report}" in said, said
        assert ": started" not in said, "the second run started a notebook"
    finally:
        for run in runs:
            if run.poll() is None:
                os.killpg(run.pid, signal.SIGINT)
        for run in runs:
            run.communicate(timeout=600)
    print(f"\nmake reproduce: the second run stopped after {seconds:.1f} s naming pid {held['pid']}")


@pytest.mark.slow
def test_a_run_leaves_no_temporary_file_and_every_file_has_the_umask_mode(tiny_report):
    """Every file of a ``make reproduce`` and its trial cache has the mode of the umask (0644 under 022),
    the only dot-file left is the empty lock, and the run record counts the runs' notebooks."""
    umask = os.umask(0o022)
    os.umask(umask)
    report, cache = tiny_report.report, tiny_report.cache
    found = [p for folder in (report, cache) for p in folder.rglob("*") if p.is_file()]
    modes = {str(p): oct(p.stat().st_mode & 0o777) for p in found}
    assert set(modes.values()) == {oct(0o666 & ~umask)}, modes
    dots = [p.relative_to(report).as_posix() for p in report.rglob(".*") if p.is_file()]
    assert dots == [lock.LOCK_NAME] and (report / lock.LOCK_NAME).read_text() == "", dots
    assert not list(report.rglob("*.failed.ipynb")) and not list(report.rglob("*partial*"))
    run = json.loads((report / "logs" / "reproduce.jsonl").read_text().splitlines()[-1])
    assert run["notebooks"] == len(params.runs()) == len(pages.notebooks(report))
    print(f"\na tiny run: {len(found)} files, all {oct(0o666 & ~umask)}; no temporary file left")


# -- what is counted and published ---------------------------------------------------------------------------
def _notebook(path: Path, text: str = "a finished run") -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell(text)])
    nbformat.write(nb, path)
    return path


def test_only_the_runs_targets_are_counted_and_published(tmp_path):
    report = tmp_path / "report"
    real = [
        _notebook(report / "ch1_introduction.ipynb"),
        _notebook(report / "ch6_experiments/viapoint_human.ipynb"),
    ]
    stray = [
        _notebook(report / ".ch7_conclusions.partial.ipynb"),  # the old executor's temporary name
        _notebook(report / ".ch7_conclusions.ipynb.0a1b2c3d.tmp.ipynb"),  # the executor's temporary file
        _notebook(report / "logs" / "ch2_policy_learning.failed.ipynb"),  # a failed run's cells
        _notebook(report / "logs" / "ch6_experiments" / "viaplane_human.failed.ipynb"),
        _notebook(report / "ch6_experiments" / ".viaplane_human.partial.ipynb"),
        _notebook(report / "params" / "ch1_introduction.ipynb"),
    ]
    old_page = report / "notebooks" / ".ch7_conclusions.partial.html"  # left by every run of the old code
    old_page.parent.mkdir(parents=True)
    old_page.write_text("<html>a temporary notebook's page</html>")
    assert params.executed(report) == real
    rec = provenance.record_reproduce(time.time() - 60, "tiny", report=report)
    assert rec["notebooks"] == 2 and sorted(rec["notebooks_rebuilt"]) == [
        "ch1_introduction.ipynb",
        "ch6_experiments/viapoint_human.ipynb",
    ]
    published = pages.write_pages(report)
    assert sorted(published) == ["ch1_introduction", "ch6_experiments/viapoint_human"]
    assert sorted(
        p.relative_to(report / "notebooks").as_posix() for p in (report / "notebooks").rglob("*.html")
    ) == [
        "ch1_introduction.html",
        "ch6_experiments/viapoint_human.html",
    ]
    assert all(p.exists() for p in stray), "nothing of the run's is deleted, it is only not counted"
    assert not [p for p in report.rglob("*") if files.is_temporary(p) and p.suffix == ".html"]


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600)])
def test_the_run_record_and_pages_get_the_umask_mode(tmp_path, umask, mode):
    report = tmp_path / "report"
    _notebook(report / "ch1_introduction.ipynb")
    old = os.umask(umask)
    try:
        provenance.record_reproduce(time.time(), "tiny", report=report)
        pages.write_pages(report)
    finally:
        os.umask(old)
    for path in (
        report / "logs" / "reproduce.jsonl",
        report / "reproduce.provenance.json",
        report / "notebooks" / "ch1_introduction.html",
    ):
        assert (path.stat().st_mode & 0o777) == mode, f"{path}: {oct(path.stat().st_mode)}"
