"""Rollout time of the pybullet arm against the analytic arm (same plant, controller and sub-steps).

``rollout_ms``: median wall time of ``Arm.run`` on an 800-sample reference (IK, 800 control periods,
FK); ``rollout_ms_analytic``: the same for ``AnalyticArm.run`` (plain-float semi-implicit Euler, the
scheme pybullet uses), measured interleaved in the same process; ``rollout_ratio`` = their quotient.
"""
from __future__ import annotations

import statistics
import time

import numpy as np

from sarl_lib.sim.arm import AnalyticArm, Arm, ArmConfig

N_REPEATS = 50


def spring_damper_reference(n=800, dt=0.01, start=(0.0, 0.5), goal=(0.5, 0.3)):
    """The theta = 0 DMP path of facts §3 (critically damped, tau = 1/16): ndarray (n, 2)."""
    y, z, g = np.array(start, float), np.zeros(2), np.array(goal, float)
    out = [y.copy()]
    for _ in range(1, n):
        y, z = y + dt * 0.0625 * z, z + dt * 0.0625 * 25.0 * (6.25 * (g - y) - z)
        out.append(y.copy())
    return np.array(out)


def _seconds(fn, ref):
    start = time.perf_counter()
    fn(ref)
    return time.perf_counter() - start


def run() -> dict:
    cfg = ArmConfig()
    ref = spring_damper_reference()
    analytic = AnalyticArm(cfg)
    with Arm(cfg) as pb:
        pb.run(ref), analytic.run(ref)  # warm-up
        times_pb, times_an = [], []
        for _ in range(N_REPEATS):
            times_pb.append(_seconds(pb.run, ref))
            times_an.append(_seconds(analytic.run, ref))
    rollout_ms = 1e3 * statistics.median(times_pb)
    rollout_ms_analytic = 1e3 * statistics.median(times_an)
    return {"rollout_ms": rollout_ms, "rollout_ms_analytic": rollout_ms_analytic,
            "rollout_ratio": rollout_ms / rollout_ms_analytic}
