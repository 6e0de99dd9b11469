"""The rollouts a run simulated, counted where they are simulated.

Only what was simulated counts (a trial read from the cache costs nothing), wherever it was simulated
(trial workers, a notebook's own rollouts). The run's log ``report/logs/rollouts.jsonl`` holds, in order:

- one ``{"event": "start", ...}`` line (:func:`write_start`): ``python -m sarl_lib.runs.floor start <log>``,
  the first step of ``make reproduce``, times one rollout's ``stepSimulation`` calls alone in a fresh
  process before anything else of the run starts; the notebooks then run with ``SARL_ROLLOUT_LOG=<log>``
  in their environment, which the papermill kernels and the trial workers they start inherit;
- one ``{"event": "rollouts", "n": N, "pid": P}`` line per batch a pybullet arm simulated, in whichever
  process (:func:`count_rollouts`, one ``O_APPEND`` write of a short line, atomic between processes);
  :func:`count_here` makes the arms of a process report to it (:data:`sarl_lib.sim.arm.on_rollouts`),
  called by every notebook's :func:`sarl_lib.runs.provenance.start` and every trial's worker body
  (:func:`sarl_lib.runs.parallel.run_one`); nothing is written while the variable is unset (tests,
  benchmarks);
- one ``{"event": "sample", ...}`` line per notebook (:func:`write_sample`), timed by its executor
  (``sarl_lib.runs.execute run``) before its kernel starts, most of them under the run's own load (which
  only slows a sample down);
- one ``{"event": "end", ...}`` line (:func:`write_end`), timed by ``python -m sarl_lib.runs.floor end
  <log>`` after the last notebook.

The run's floor is the lowest of all these timings: a floor is a lower bound, and a host slowed at both ends
of a run would otherwise make the run look closer to its floor than it was. :func:`run_summary` (called by
``sarl_lib.runs.provenance.record_reproduce``) adds the lines up into the floor fields of the run's record
in ``report/logs/reproduce.jsonl``: ``floor_s = rollouts_simulated x floor_per_rollout_s / workers`` and
``floor_ratio = wall / floor_s``.

Trials on remote dask workers are counted only if those workers have the variable. The analytic plant is
not counted: it is not pybullet.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

from sarl_lib import files, paths
from sarl_lib.sim import arm

LOG_ENV = "SARL_ROLLOUT_LOG"
_EMPTY = {
    "rollouts_simulated": None,
    "floor_per_rollout_s": None,
    "floor_per_rollout_start_s": None,
    "floor_per_rollout_end_s": None,
    "floor_per_rollout_samples_s": None,
    "floor_samples": None,
    "workers": None,
    "floor_s": None,
    "floor_ratio": None,
}


def write_start(path, *, floor_per_rollout_s, workers, **extra):
    """(Re)write the run's log with its start line.

    (Re)write the run's log at ``path`` with its start line (the floor of one rollout in seconds, the
    workers, the time, ``extra`` fields); returns the line as a dict."""
    rec = {
        "event": "start",
        "time": time.time(),
        "floor_per_rollout_s": float(floor_per_rollout_s),
        "workers": int(workers),
        **extra,
    }
    files.atomic_write(path, json.dumps(rec) + "\n")
    return rec


def write_end(path, *, floor_per_rollout_s, **extra):
    """Append the floor timed after the run to the log.

    Append the floor timed again after the run (``{"event": "end", ...}``) to the run's log at ``path``;
    returns the line as a dict."""
    rec = {"event": "end", "time": time.time(), "floor_per_rollout_s": float(floor_per_rollout_s), **extra}
    with Path(path).open("a") as fh:
        fh.write(json.dumps(rec) + "\n")
    return rec


def write_sample(path, *, floor_per_rollout_s, **extra):
    """Append a floor timed during the run to the log.

    Append a floor timed during the run (``{"event": "sample", ...}``, one ``O_APPEND`` write) to the run's
    log at ``path``; returns the line as a dict."""
    rec = {
        "event": "sample",
        "time": time.time(),
        "floor_per_rollout_s": float(floor_per_rollout_s),
        "pid": os.getpid(),
        **extra,
    }
    _append(path, rec)
    return rec


def _append(path, rec):
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, (json.dumps(rec) + "\n").encode())
    finally:
        os.close(fd)


def count_rollouts(n, path=None):
    """Append that ``n`` rollouts were simulated to the run's log (``$SARL_ROLLOUT_LOG``; no-op if unset)."""
    path = path or os.environ.get(LOG_ENV)
    if not path or n <= 0:
        return
    _append(path, {"event": "rollouts", "n": int(n), "pid": os.getpid()})


def count_here():
    """Count the pybullet rollouts this process simulates from now on (:func:`count_rollouts`)."""
    arm.on_rollouts = count_rollouts


def read_log(path):
    """The records of a run's log, in order.

    Unreadable lines are skipped, a missing log gives []."""
    try:
        lines = Path(path).read_text().splitlines()
    except OSError:
        return []
    records = []
    for line in lines:
        try:
            records.append(json.loads(line))
        except ValueError:
            continue
    return records


def run_summary(path, started, wall_time_s):
    """The floor fields of the run that started at ``started`` and took ``wall_time_s``.

    ``started`` in epoch seconds. Fields: ``rollouts_simulated``, ``floor_per_rollout_s`` (the lowest of the
    start, sample and end timings; the start and end ones are kept as ``floor_per_rollout_start_s`` and
    ``floor_per_rollout_end_s``, the samples' lowest as ``floor_per_rollout_samples_s`` and their number as
    ``floor_samples``), ``workers``, ``floor_s`` and ``floor_ratio``; all None when the log has no start line
    of this run, ``floor_ratio`` None when nothing was simulated."""
    records = read_log(path)
    head = records[0] if records and records[0].get("event") == "start" else None
    if head is None or head.get("time", 0.0) < started - 1.0:  # no log, or one left by an earlier run
        return dict(_EMPTY)
    rollouts = sum(int(r.get("n", 0)) for r in records[1:] if r.get("event") == "rollouts")
    ends = [r["floor_per_rollout_s"] for r in records[1:] if r.get("event") == "end"]
    end = ends[-1] if ends else None
    samples = [
        float(r["floor_per_rollout_s"])
        for r in records[1:]
        if r.get("event") == "sample" and float(r.get("floor_per_rollout_s", 0.0)) > 0.0
    ]
    per_rollout = min([head["floor_per_rollout_s"], *samples, *([] if end is None else [end])])
    floor_s = rollouts * per_rollout / head["workers"]
    return {
        "rollouts_simulated": rollouts,
        "floor_per_rollout_s": round(per_rollout, 6),
        "floor_per_rollout_start_s": round(head["floor_per_rollout_s"], 6),
        "floor_per_rollout_end_s": None if end is None else round(end, 6),
        "floor_per_rollout_samples_s": round(min(samples), 6) if samples else None,
        "floor_samples": len(samples),
        "workers": head["workers"],
        "floor_s": round(floor_s, 3),
        "floor_ratio": round(wall_time_s / floor_s, 3) if floor_s > 0 else None,
    }


def reproduce_runs(report: Path | None = None) -> list[dict[str, Any]]:
    """Every recorded ``make reproduce`` (``report/logs/reproduce.jsonl``), oldest first."""
    path = Path(report or paths.report_dir()) / "logs" / "reproduce.jsonl"
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:
            continue
    return out
