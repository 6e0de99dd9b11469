"""Wall time of ``make reproduce PROFILE=quick`` from a cold cache, and of the second, no-change run.

Both runs build into a scratch report folder with a scratch trial cache (``REPORT=``, ``SARL_CACHE_DIR``), so
the real ``report/`` and ``.cache/`` are untouched. ``reproduce_quick_s``: the cold run;
``reproduce_quick_nochange_s``: the same command again (Make finds nothing to do: the issue's goal for the
full profile is <= 30 s); ``reproduce_quick_trials``: the trials the cold run computed;
``reproduce_quick_floor_ratio``: the cold run's wall time over its pybullet floor (rollouts it simulated x one
rollout's stepping alone / workers, as recorded in its ``logs/reproduce.jsonl``; :mod:`sarl_lib.runs.runlog`).
The full profile's figures are in ``report/logs/reproduce.jsonl`` after a ``make reproduce``.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

from sarl_lib import paths


def _make(report: Path, cache: Path) -> float:
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MAKELEVEL", "MFLAGS")}
    start = time.perf_counter()
    proc = subprocess.run(
        ["make", "-s", "reproduce", "PROFILE=quick", f"REPORT={report}", f"SARL_CACHE_DIR={cache}"],
        cwd=paths.ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    seconds = time.perf_counter() - start
    if proc.returncode != 0:  # the run's own lines only when it failed: the bench prints name: value lines
        raise RuntimeError(f"make reproduce PROFILE=quick failed ({proc.returncode}):\n{proc.stdout[-3000:]}")
    return seconds


def run() -> dict[str, float]:
    with tempfile.TemporaryDirectory(prefix="sarl-bench-reproduce-") as tmp:
        report, cache = Path(tmp) / "report", Path(tmp) / "cache"
        cold = _make(report, cache)
        again = _make(report, cache)
        runs = [json.loads(line) for line in (report / "logs" / "reproduce.jsonl").read_text().splitlines()]
    return {
        "reproduce_quick_s": round(cold, 1),
        "reproduce_quick_nochange_s": round(again, 1),
        "reproduce_quick_trials": runs[0]["trials_computed"],
        "reproduce_quick_floor_ratio": runs[0].get("floor_ratio"),
    }
