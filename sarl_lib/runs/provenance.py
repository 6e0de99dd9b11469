"""What produced a chapter: commit, tree state, lock hash, library versions, seeds, solver, wall time.

papermill records the parameters and cell timings but not these. A chapter notebook calls
:func:`start` in its first code cell and :meth:`Provenance.write` in its last; the JSON lands beside the
executed notebook (``report/<chapter>.provenance.json``), written atomically.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import importlib.metadata
import json
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sarl_lib import boxqp, files, paths
from sarl_lib.runs import params, runlog

#: Distributions whose versions are recorded.
PACKAGES = ("numpy", "scipy", "cvxpy", "pybullet", "matplotlib", "pandas", "papermill", "joblib", "dask")


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(
            ["git", *args], cwd=paths.ROOT, capture_output=True, text=True, timeout=30, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def git_state() -> dict[str, Any]:
    """``commit`` (None outside a git checkout) and ``dirty`` (tracked files modified; untracked ignored)."""
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": None if status is None else bool(status)}


def file_sha256(path: Path) -> str | None:
    path = Path(path)
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.exists() else None


def versions(packages: tuple[str, ...] = PACKAGES) -> dict[str, str | None]:
    """Installed version of each distribution (None if it is not installed)."""
    out = {}
    for name in packages:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def cvxpy_solver() -> str | None:
    """The solver the cvxpy trust-region search names explicitly (``sarl_lib.boxqp.QP_SOLVER``), if any."""
    return getattr(boxqp, "QP_SOLVER", None)


def collect(**extra: Any) -> dict[str, Any]:
    """A provenance record of this process (plus ``extra`` entries such as seeds and parameters)."""
    return {
        **git_state(),
        "environment_lock_sha256": file_sha256(paths.LOCK),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "versions": versions(),
        "cvxpy_solver": cvxpy_solver(),
        "env": {k: os.environ.get(k) for k in ("PYTHONHASHSEED", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")},
        **extra,
    }


@dataclass
class Provenance:
    """Started by :func:`start`; collects seeds and experiment records; :meth:`write` finishes it."""

    chapter: str
    parameters: dict[str, Any]
    started: float = field(default_factory=time.perf_counter)
    started_at: str = field(
        default_factory=lambda: _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    )
    seeds: dict[str, Any] = field(default_factory=dict)
    experiments: dict[str, Any] = field(default_factory=dict)

    def add_trials(self, trials: Any) -> None:
        """Record an experiment's seeds, cache use and wall time (a :class:`sarl_lib.runs.trials.Trials`)."""
        self.seeds[trials.name] = {"master_seed": trials.master_seed, "trial_seeds": list(trials.seeds)}
        self.experiments[trials.name] = {
            "n_trials": len(trials),
            "n_computed": trials.n_computed,
            "n_cached": trials.n_cached,
            "wall_time_s": round(trials.wall_time, 3),
            "config": trials.config,
        }

    def record(self) -> dict[str, Any]:
        return collect(
            chapter=self.chapter,
            started_at=self.started_at,
            wall_time_s=round(time.perf_counter() - self.started, 3),
            parameters=self.parameters,
            seeds=self.seeds,
            experiments=self.experiments,
        )

    def write(self, path: Path | None = None) -> Path:
        """Write the record as JSON (default ``report/<chapter>.provenance.json``) atomically."""
        path = Path(path or paths.report_dir() / f"{self.chapter}.provenance.json")
        return files.atomic_write(
            path, json.dumps(self.record(), indent=2, sort_keys=False, default=str) + "\n"
        )


def start(chapter: str, parameters: dict[str, Any]) -> Provenance:
    """Begin the provenance record of ``chapter`` run with ``parameters`` (the notebook's parameters).

    The notebook's own pybullet rollouts count into the run's log from here on
    (:func:`sarl_lib.runs.runlog.count_here`)."""
    runlog.count_here()
    return Provenance(chapter=chapter, parameters=dict(parameters))


def record_reproduce(started: float, profile: str, report: Path | None = None) -> dict[str, Any]:
    """The record of one ``make reproduce``, appended to ``report/logs/reproduce.jsonl``.

    The run started at ``started`` (seconds since the epoch); the record holds its wall time, the notebooks
    it (re)built, the trials they computed or read from the cache, commit and lock hash, and the run's
    pybullet floor (:func:`floor_fields`).

    Appended as one JSON line to ``report/logs/reproduce.jsonl`` (every run, so a cold full run's time is kept
    after later no-change runs; the file is rewritten whole by :func:`sarl_lib.files.atomic_write`, so a full
    disk leaves no half line) and written as ``report/reproduce.provenance.json`` (the latest). The notebooks
    counted are the runs' targets (:func:`sarl_lib.runs.params.executed`).
    """
    report = Path(report or paths.report_dir())
    notebooks = params.executed(report)
    rebuilt = [p for p in notebooks if p.stat().st_mtime >= started - 1.0]
    computed = cached = 0
    for nb in rebuilt:
        prov = nb.with_name(nb.stem + ".provenance.json")
        try:
            exps = json.loads(prov.read_text()).get("experiments", {})
        except (OSError, ValueError):
            continue
        computed += sum(e.get("n_computed", 0) for e in exps.values())
        cached += sum(e.get("n_cached", 0) for e in exps.values())
    rec = {
        **git_state(),
        "environment_lock_sha256": file_sha256(paths.LOCK),
        "profile": profile,
        "started_at": _dt.datetime.fromtimestamp(started, _dt.timezone.utc).isoformat(timespec="seconds"),
        "wall_time_s": round(time.time() - started, 1),
        "cpu_count": os.cpu_count(),
        "notebooks": len(notebooks),
        "notebooks_rebuilt": [p.relative_to(report).as_posix() for p in rebuilt],
        "trials_computed": computed,
        "trials_cached": cached,
    }
    rec.update(floor_fields(report, started, rec["wall_time_s"]))
    history = report / "logs" / "reproduce.jsonl"
    earlier = history.read_bytes() if history.is_file() else b""
    if earlier and not earlier.endswith(b"\n"):
        earlier += b"\n"  # a line cut short by hand: the new record starts on its own line
    files.atomic_write(history, earlier + (json.dumps(rec, sort_keys=True) + "\n").encode("utf-8"))
    files.atomic_write(report / "reproduce.provenance.json", json.dumps(rec, indent=2) + "\n")
    return rec


def floor_fields(report: Path, started: float, wall_time_s: float) -> dict[str, Any]:
    """The run's pybullet floor (``rollouts_simulated``, ``floor_per_rollout_s``, ``workers``, ``floor_s``,
    ``floor_ratio``) from its rollout log ``report/logs/rollouts.jsonl`` (:mod:`sarl_lib.runs.runlog`)."""
    return runlog.run_summary(Path(report) / "logs" / "rollouts.jsonl", started, wall_time_s)


if __name__ == "__main__":  # pragma: no cover - handy for a look
    json.dump(collect(), sys.stdout, indent=2)
