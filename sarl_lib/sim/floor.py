"""The pybullet floor of a run: what its rollouts would cost if stepping the physics were all they did.

A rollout's floor is its ``n_samples`` ``stepSimulation`` calls with nothing around them
(:meth:`~sarl_lib.sim.arm.Arm.step_only`, timed by :func:`stepping_seconds`).  A run's floor is
``rollouts x floor_per_rollout / workers`` and its ``floor_ratio`` is wall time / floor: how far the whole
run (Python around the physics, GP searches, notebooks, figures) is from the physics alone on all cores.
How the rollouts of a run are counted and the fields recorded: :mod:`sarl_lib.sim.runlog`.

``python -m sarl_lib.sim.floor start <log.jsonl>`` (the first step of ``make reproduce``) times the floor in
a fresh process, before anything else of the run starts, and (re)writes the run's log with it.
"""
from __future__ import annotations

import os
import statistics
import sys
import time

from sarl_lib.sim.runlog import write_start
from sarl_lib.sim.arm import Arm, ArmConfig

#: Timed repeats of the stepping-only rollout at the start of a run (after one warm-up), median taken.
REPEATS = 21


def stepping_seconds(arm, repeats=REPEATS, clock=time.perf_counter):
    """Median seconds of ``arm.step_only()`` (one rollout's ``stepSimulation`` calls alone) over
    ``repeats`` timed runs after one warm-up."""
    arm.step_only()
    times = []
    for _ in range(repeats):
        start = clock()
        arm.step_only()
        times.append(clock() - start)
    return statistics.median(times)


def workers():
    """Cores this process may run on (the trial pools use all of them)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def start_log(path, cfg=None):
    """Time the floor of one rollout of ``cfg`` (default ArmConfig) and (re)write the run's log at
    ``path`` with its start line (:func:`~sarl_lib.sim.runlog.write_start`); returns that line as a dict."""
    cfg = cfg or ArmConfig()
    with Arm(cfg) as arm:
        seconds = stepping_seconds(arm)
    return write_start(path, floor_per_rollout_s=seconds, stepping_calls=cfg.n_samples,
                              substeps=cfg.substeps, repeats=REPEATS, workers=workers())


def main(argv):
    if len(argv) != 2 or argv[0] != "start":
        print("usage: python -m sarl_lib.sim.floor start <log.jsonl>", file=sys.stderr)
        return 2
    rec = start_log(argv[1])
    print(f"pybullet floor: {1e3 * rec['floor_per_rollout_s']:.2f} ms per rollout "
          f"({rec['stepping_calls']} stepSimulation calls), {rec['workers']} workers")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
