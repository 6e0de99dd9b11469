"""The rollouts a run simulated, counted where they are simulated, for the run's pybullet floor.

Only what was simulated counts (a trial read from the cache costs nothing), wherever it was simulated
(trial workers, a notebook's own rollouts).  The design:

- ``make reproduce`` first runs ``python -m sarl_lib.sim.floor start <log>``, which times one rollout's
  ``stepSimulation`` calls alone in a fresh process, before anything else of the run starts, and (re)writes
  the run's log ``report/logs/rollouts.jsonl`` with one ``{"event": "start", ...}`` line
  (:func:`write_start`); it then runs the notebooks with ``SARL_ROLLOUT_LOG=<log>`` in their environment,
  which the papermill kernels and the trial workers they start inherit;
- every pybullet :class:`~sarl_lib.sim.arm.Arm`, in whichever process, appends one
  ``{"event": "rollouts", "n": N, "pid": P}`` line per batch it simulated (:func:`count_rollouts`: one
  ``O_APPEND`` write of a short line, atomic between processes, about 10 us against ~10 ms per rollout;
  nothing happens when the variable is unset, as in tests and benchmarks);
- each notebook's executor (``sarl_lib.runs.execute run``) times a short sample of the floor before its
  kernel starts and appends a ``{"event": "sample", ...}`` line (:func:`write_sample`), so the run is timed at
  13 more moments, most of them under its own load (which only slows a sample down);
- after the last notebook, ``python -m sarl_lib.sim.floor end <log>`` times the floor again and appends an
  ``{"event": "end", ...}`` line (:func:`write_end`): the run's floor is the lowest of all these timings
  (a floor is a lower bound, and a host slowed at both ends of a run once read 8.8 ms at the start and at
  the end where the loop takes 6.5 ms, which would let a run look closer to its floor than it was);
- at the end, :func:`run_summary` (called by ``sarl_lib.runs.provenance.record_reproduce``) adds the
  lines up into the floor fields of the run's record in ``report/logs/reproduce.jsonl``:
  ``floor_s = rollouts_simulated x floor_per_rollout_s / workers`` and ``floor_ratio = wall / floor_s``.

Trials on remote dask workers are counted only if those workers have the variable.  The analytic plant
is not counted: it is not pybullet.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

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
    """(Re)write the run's log at ``path`` with its start line (the floor of one rollout in seconds, the
    workers, the time, ``extra`` fields); returns the line as a dict."""
    rec = {
        "event": "start",
        "time": time.time(),
        "floor_per_rollout_s": float(floor_per_rollout_s),
        "workers": int(workers),
        **extra,
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(rec) + "\n")
    return rec


def write_end(path, *, floor_per_rollout_s, **extra):
    """Append the floor timed again after the run (``{"event": "end", ...}``) to the run's log at ``path``;
    returns the line as a dict."""
    rec = {"event": "end", "time": time.time(), "floor_per_rollout_s": float(floor_per_rollout_s), **extra}
    with Path(path).open("a") as fh:
        fh.write(json.dumps(rec) + "\n")
    return rec


def write_sample(path, *, floor_per_rollout_s, **extra):
    """Append a floor timed during the run (``{"event": "sample", ...}``, one ``O_APPEND`` write) to the run's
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


def read_log(path):
    """The records of a run's log, in order; unreadable lines are skipped, a missing log gives []."""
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
    """The floor fields of the run that started at ``started`` (epoch seconds) and took ``wall_time_s``:
    ``rollouts_simulated``, ``floor_per_rollout_s`` (the lowest of the start, sample and end timings; the start
    and end ones are kept as ``floor_per_rollout_start_s`` and ``floor_per_rollout_end_s``, the samples'
    lowest as ``floor_per_rollout_samples_s`` and their number as ``floor_samples``), ``workers``,
    ``floor_s`` and ``floor_ratio``; all None when the log has no start line of this run, ``floor_ratio`` None
    when nothing was simulated."""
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
