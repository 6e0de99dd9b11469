"""The pybullet floor of a run: its rollouts' physics steps alone.

A rollout's floor is its ``n_samples`` ``stepSimulation`` calls with nothing around them
(:meth:`~sarl_lib.sim.arm.Arm.step_only`, timed by :func:`stepping_seconds`). A run's floor is
``rollouts x floor_per_rollout / workers`` and its ``floor_ratio`` is wall time / floor: how far the whole
run (Python around the physics, GP searches, notebooks, figures) is from the physics alone on all cores.
How the rollouts of a run are counted and the fields recorded: :mod:`sarl_lib.runs.runlog`.

The floor is a lower bound, so it is timed as one: the *fastest* of many stepping-only rollouts run for at
least :data:`MIN_SECONDS` (a deterministic CPU-bound loop is only ever slowed down by what else the machine
does), once before the run's first notebook and once after its last, and for :data:`SAMPLE_SECONDS` before
each notebook (:func:`sample_log`); the run's floor is the lowest of them. A short median would mislead on
a shared machine, where other work slows some repeats down.

``python -m sarl_lib.runs.floor start <log.jsonl>`` (the first step of ``make reproduce``) times the floor
in a fresh process, before anything else of the run starts, and (re)writes the run's log with it;
``python -m sarl_lib.runs.floor end <log.jsonl>`` (after the last notebook) times it again and appends it.
"""

from __future__ import annotations

import ctypes
import os
import statistics
import sys
import time

from sarl_lib.runs.runlog import LOG_ENV, write_end, write_sample, write_start
from sarl_lib.sim.arm import Arm, ArmConfig

#: At least this many timed repeats of the stepping-only rollout (after one warm-up) ...
REPEATS = 21
#: ... and at least this many seconds of them.
MIN_SECONDS = 1.0


def stepping_times(arm, repeats=REPEATS, min_seconds=MIN_SECONDS, clock=time.perf_counter):
    """Seconds of each timed stepping-only rollout.

    Seconds of each ``arm.step_only()`` (one rollout's ``stepSimulation`` calls alone) over at least
    ``repeats`` timed runs and ``min_seconds`` of them, after one warm-up; a list of floats."""
    arm.step_only()
    times, begun = [], clock()
    while len(times) < repeats or clock() - begun < min_seconds:
        start = clock()
        arm.step_only()
        times.append(clock() - start)
    return times


def stepping_seconds(arm, repeats=REPEATS, min_seconds=MIN_SECONDS, clock=time.perf_counter):
    """The floor of one rollout: the fastest of :func:`stepping_times`."""
    return min(stepping_times(arm, repeats, min_seconds, clock))


def workers():
    """Cores this process may run on (the trial pools use all of them)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _timed(cfg):
    cfg = cfg or ArmConfig()
    with Arm(cfg) as arm:
        times = stepping_times(arm)
    return cfg, {
        "floor_per_rollout_s": min(times),
        "median_s": statistics.median(times),
        "repeats": len(times),
    }


def start_log(path, cfg=None):
    """Time the floor and (re)write the run's log with it.

    Time the floor of one rollout of ``cfg`` (default ArmConfig) and (re)write the run's log at
    ``path`` with its start line (:func:`~sarl_lib.runs.runlog.write_start`); returns that line as a dict."""
    cfg, timed = _timed(cfg)
    return write_start(path, **timed, stepping_calls=cfg.n_samples, substeps=cfg.substeps, workers=workers())


def end_log(path, cfg=None):
    """Time the floor again after the run and log it.

    Time the floor again after the run and append it to the run's log at ``path``
    (:func:`~sarl_lib.runs.runlog.write_end`); returns that line as a dict."""
    _, timed = _timed(cfg)
    return write_end(path, **timed)


#: Seconds of repeats of one in-run sample (:func:`sample_log`): short, since each notebook waits for it.
SAMPLE_SECONDS = 0.3


def sample_log(path=None, cfg=None, seconds=SAMPLE_SECONDS):
    """Time a short sample of the floor and log it.

    Time a short sample of the floor (the fastest of ``seconds`` of repeats) and append it to the run's
    log at ``path`` (default ``$SARL_ROLLOUT_LOG``; nothing happens when neither is set); returns the line
    as a dict, or None."""
    path = path or os.environ.get(LOG_ENV)
    if not path:
        return None
    cfg = cfg or ArmConfig()
    with Arm(cfg) as arm:
        times = stepping_times(arm, repeats=5, min_seconds=seconds)
    return write_sample(path, floor_per_rollout_s=min(times), repeats=len(times))


def import_quietly():
    """Import pybullet without its build-time banner.

    Import pybullet with file descriptors 1 and 2 on /dev/null: its build-time banner is written by C
    stdio at import (to stderr), below ``sys.stdout`` and ``sys.stderr``, and would be the only stray line
    of a quiet ``make reproduce``."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved, null = (os.dup(1), os.dup(2)), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        # late: importing pybullet with stdout and stderr on /dev/null is what this function is for
        import pybullet  # noqa: F401

        ctypes.CDLL(None).fflush(None)  # C stdio's buffers go to /dev/null too, not out at exit
    finally:
        for fd, copy in zip((1, 2), saved):
            os.dup2(copy, fd)
            os.close(copy)
        os.close(null)


def main(argv):
    if len(argv) != 2 or argv[0] not in ("start", "end"):
        print("usage: python -m sarl_lib.runs.floor start|end <log.jsonl>", file=sys.stderr)
        return 2
    import_quietly()
    rec = (start_log if argv[0] == "start" else end_log)(argv[1])
    if argv[0] == "start":
        print(
            f"pybullet floor: {1e3 * rec['floor_per_rollout_s']:.2f} ms per rollout "
            f"({rec['stepping_calls']} stepSimulation calls, fastest of {rec['repeats']}), "
            f"{rec['workers']} workers"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
