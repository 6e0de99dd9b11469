"""Rollout time of the pybullet arm against the analytic arm and against pybullet's own stepping.

All timings are medians over interleaved repeats in this process, on one pybullet client, of the CPU time of
this thread (``time.thread_time``): on an idle machine that is the wall time; on a shared one it leaves out
the time slices other processes take (wall-time medians there measure the scheduler, not the code).

* ``rollout_ms``: ``Arm.run`` on an 800-sample reference (IK, 800 control periods, FK);
* ``rollout_ms_analytic``: ``AnalyticArm.run`` on it (plain-float semi-implicit Euler, the scheme pybullet
  uses); ``rollout_ratio`` = rollout_ms / rollout_ms_analytic;
* ``rollout_floor_ms``: the rollout's 800 ``stepSimulation`` calls alone (``Arm.step_only``), the floor no
  Python around pybullet can go below; ``rollout_floor_ratio`` = rollout_ms / rollout_floor_ms (target
  <= 1.3);
* ``rollout_floor_ratio_batch10``: the same for ``Arm.run_batch`` of 10 references (a PI^BB batch) against
  10 floors;
* ``rollout_calls_ms``: the rollout's 800 control periods of pybullet calls alone (``Arm.calls_only``: set
  zero torques, step, read the joint states), the floor of any closed loop through pybullet's Python API;
  ``rollout_calls_floor_ratio`` = rollout_calls_ms / rollout_floor_ms is the part of
  ``rollout_floor_ratio`` no Python around the calls can remove (see :mod:`sarl_lib.sim.arm`).
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from sarl_lib.sim import AnalyticArm, Arm, ArmConfig

N_REPEATS = 50
BATCH = 10


def spring_damper_reference(n=800, dt=0.01, start=(0.0, 0.5), goal=(0.5, 0.3)):
    """The theta = 0 DMP path of facts §3 (critically damped, tau = 1/16): ndarray (n, 2)."""
    y, z, g = np.array(start, float), np.zeros(2), np.array(goal, float)
    out = [y.copy()]
    for _ in range(1, n):
        y, z = y + dt * 0.0625 * z, z + dt * 0.0625 * 25.0 * (6.25 * (g - y) - z)
        out.append(y.copy())
    return np.array(out)


def _batch_reference(ref):
    """BATCH references near ``ref`` (a slow sine bump of a few cm each): ndarray (BATCH, 800, 2)."""
    t = np.linspace(0.0, np.pi, len(ref))[:, None]
    amp = np.random.default_rng(0).uniform(-0.03, 0.03, size=(BATCH, 1, 2))
    return ref[None] + amp * np.sin(t)[None]


def _seconds(fn, *args):
    start = time.thread_time()
    fn(*args)
    return time.thread_time() - start


def run() -> dict:
    cfg = ArmConfig()
    ref = spring_damper_reference()
    batch = _batch_reference(ref)
    analytic = AnalyticArm(cfg)
    with Arm(cfg) as pb:
        calls = {
            "pb": (pb.run, ref),
            "analytic": (analytic.run, ref),
            "floor": (pb.step_only,),
            "batch": (pb.run_batch, batch),
            "calls": (pb.calls_only,),
        }
        for fn, *args in calls.values():  # warm-up
            fn(*args)
        times = {name: [] for name in calls}
        for _ in range(N_REPEATS):
            for name, (fn, *args) in calls.items():
                times[name].append(_seconds(fn, *args))
    ms = {name: 1e3 * statistics.median(t) for name, t in times.items()}
    return {
        "rollout_ms": ms["pb"],
        "rollout_ms_analytic": ms["analytic"],
        "rollout_ratio": ms["pb"] / ms["analytic"],
        "rollout_floor_ms": ms["floor"],
        "rollout_floor_ratio": ms["pb"] / ms["floor"],
        "rollout_floor_ratio_batch10": ms["batch"] / (BATCH * ms["floor"]),
        "rollout_calls_ms": ms["calls"],
        "rollout_calls_floor_ratio": ms["calls"] / ms["floor"],
    }
