"""What a profile's run costs before it starts: trials x updates, in CPU-hours on this machine.

A profile's work is its **trials x updates**: over every run resolved for it (:mod:`sarl_lib.runs.params`),
``(n_trials + baseline_n_trials) x n_updates`` (one trial where a run has ``n_updates`` but no ``n_trials``,
as chapter 5's learner runs; chapter 10's :func:`sarl_lib.runs.chapter10.planned_trials`; nothing where it
has no ``n_updates``). A run with a ``scheduler`` address is
left out: its trials run on the cluster. Each trial-update costs :func:`cost_per_trial_update` CPU-seconds:
the CPU time (wall time x cores) per trial-update of the latest run recorded in
``report/logs/reproduce.jsonl`` that measured trials (:func:`measured`), else
:data:`DEFAULT_CPU_S_PER_TRIAL_UPDATE`. A run's hours are its CPU-seconds over its workers (``n_jobs``: -1
is every core; a run without ``n_jobs`` is one process). The estimate is of a cold trial cache: trials
already cached are read back in seconds.

``python -m sarl_lib.runs.params resolve-all --estimate REPORT [--confirm]`` (under ``make reproduce``,
before the first notebook) prints the estimate when the run would take more than :data:`PRINT_HOURS`, and
past :data:`CONFIRM_HOURS` stops (:data:`EXIT_UNCONFIRMED`) unless confirmed, saying the estimate and how to
confirm (``make reproduce PROFILE=P CONFIRM=1``): :func:`announce`. The thesis-scale profile (``full``,
about 17 minutes on 2 cores) stays below both and prints nothing.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

from sarl_lib.runs import chapter10, runlog

#: CPU-seconds per trial-update without a measured run: the ``full`` profile's 11,221 trial-updates took
#: 969-1,158 s cold on 2 cores (docs/performance.md, "Whole runs").
DEFAULT_CPU_S_PER_TRIAL_UPDATE = 0.2
#: A recorded run measures the trials' cost only from this many trial-updates on: below, its time is mostly
#: every notebook's fixed cost (kernel start, figures, tables; the quick profile's 560 took 150-200 s).
MIN_MEASURED_TRIAL_UPDATES = 5_000
#: Above this estimate (hours) the run prints it before it starts ...
PRINT_HOURS = 1.0
#: ... and above this it starts only when confirmed (``make reproduce CONFIRM=1``).
CONFIRM_HOURS = 24.0
#: Exit status of a run stopped for confirmation.
EXIT_UNCONFIRMED = 3


@dataclass(frozen=True)
class Estimate:
    """A profile's trials x updates and their cost on this machine.

    Attributes
    ----------
    profile : the profile's name.
    trial_updates : its trials x updates over ``runs`` runs (the module docstring says which).
    cpu_s_per_trial_update : the cost of one, in CPU-seconds, and ``basis``: where that figure comes from.
    cpu_hours : trial_updates x cpu_s_per_trial_update, in hours; ``hours``: the same over each run's workers.
    """

    profile: str
    trial_updates: int
    runs: int
    cpu_s_per_trial_update: float
    basis: str
    cpu_hours: float
    hours: float

    def text(self) -> str:
        """One line: the work, its cost per trial-update and where that comes from, the hours."""
        days = f" ({self.hours / 24:,.0f} days)" if self.hours > 48 else ""
        return (
            f"PROFILE={self.profile} has {self.trial_updates:,} trials x updates over {self.runs} runs: "
            f"about {self.cpu_hours:,.1f} CPU-hours at {self.cpu_s_per_trial_update:.3g} CPU-s each "
            f"({self.basis}), about {self.hours:,.1f} hours{days} on this machine (a cold trial cache)"
        )


def _workers(values: dict[str, Any], cores: int) -> int:
    n_jobs = values.get("n_jobs")
    if n_jobs is None:
        return 1
    return cores if n_jobs == -1 else max(1, min(int(n_jobs), cores))


def trial_updates(runs: Iterable[dict[str, Any]], cores: int) -> tuple[int, int, float]:
    """``(trial_updates, runs counted, trial-updates per worker)`` of resolved runs (module docstring)."""
    total, counted, per_worker = 0, 0, 0.0
    for values in runs:
        if values.get("scheduler") or "n_updates" not in values:
            continue
        if "flagged_cells" in values:  # chapter 10: its ablations on the cells they affect
            trials = chapter10.planned_trials(values)
        else:
            trials = values.get("n_trials", 1) + values.get("baseline_n_trials", 0)
        work = trials * values["n_updates"]
        total += work
        counted += 1
        per_worker += work / _workers(values, cores)
    return total, counted, per_worker


def measured(records: list[dict[str, Any]], work: dict[str, int], cores: int) -> tuple[float, str] | None:
    """``(CPU-s per trial-update, basis)`` from the latest record that measured trials, or None.

    A record of ``report/logs/reproduce.jsonl`` measured trials when it ran on as many cores as this machine
    has, rebuilt every notebook, computed at least half its trials (the rest read from the cache) and its
    profile holds at least :data:`MIN_MEASURED_TRIAL_UPDATES` trial-updates today (``work``: trial-updates by
    profile; a profile since removed is skipped)."""
    for rec in reversed(records):
        try:
            computed, cached = int(rec["trials_computed"]), int(rec["trials_cached"])
            rebuilt_all = len(rec["notebooks_rebuilt"]) == int(rec["notebooks"]) > 0
            wall, profile = float(rec["wall_time_s"]), str(rec["profile"])
            same_cores = rec.get("cpu_count") == cores
        except (KeyError, TypeError, ValueError):
            continue
        if not (same_cores and rebuilt_all and computed > 0 and computed >= cached):
            continue
        if work.get(profile, 0) >= MIN_MEASURED_TRIAL_UPDATES:
            when = rec.get("started_at", "?")
            return wall * cores / work[
                profile
            ], f"measured: the PROFILE={profile} run of {when}, {wall:,.0f} s"
    return None


def cost_per_trial_update(
    records: list[dict[str, Any]], work: dict[str, int], cores: int
) -> tuple[float, str]:
    """``(CPU-s per trial-update, basis)`` on this machine: :func:`measured`, else the default."""
    found = measured(records, work, cores)
    if found:
        return found
    return (
        DEFAULT_CPU_S_PER_TRIAL_UPDATE,
        "the default: the full profile's cost on 2 cores, no large run recorded",
    )


def estimate(
    profile: str,
    resolved: dict[str, list[dict[str, Any]]],
    report: Path | None = None,
    cores: int | None = None,
) -> Estimate:
    """The :class:`Estimate` of ``profile``.

    ``resolved`` holds every profile's resolved runs (by profile name; the measured cost needs the recorded
    run's profile too); the records are read from ``report`` (default ``report/``); ``cores`` defaults to
    this machine's."""
    cores = cores or os.cpu_count() or 1
    work, counted, per_worker = trial_updates(resolved[profile], cores)
    by_profile = {name: trial_updates(found, cores)[0] for name, found in resolved.items()}
    cost, basis = cost_per_trial_update(runlog.reproduce_runs(report), by_profile, cores)
    return Estimate(profile, work, counted, cost, basis, work * cost / 3600, per_worker * cost / 3600)


def announce(est: Estimate, confirmed: bool = False) -> int:
    """Print ``est`` past :data:`PRINT_HOURS`; past :data:`CONFIRM_HOURS` unconfirmed, say so on stderr.

    Returns 0 (go on) or :data:`EXIT_UNCONFIRMED` (stop: nothing is started)."""
    if est.hours > CONFIRM_HOURS and not confirmed:
        print(
            f"error: {est.text()}; that is more than {CONFIRM_HOURS:g} hours, so nothing was started: run "
            f"`make reproduce PROFILE={est.profile} CONFIRM=1` to start it anyway",
            file=sys.stderr,
        )
        return EXIT_UNCONFIRMED
    if est.hours > PRINT_HOURS:
        print(f"estimate: {est.text()}", flush=True)
    return 0
