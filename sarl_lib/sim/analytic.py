"""The reference plant: the equations of motion in plain Python floats.

The equations of motion of facts §1.2. It has no factor-2 gravity bug (a physics engine cannot have it).  With
``integrator="symplectic_euler"`` it reproduces pybullet's integrator step for step (agreement to rounding),
which makes it the reference for tests and for the benchmark; ``integrator="rk4"`` is the original's classical
RK4 (facts §1.2: two RK4 sub-steps per period, ``substeps=2``), accurate to ~1e-9 m, to measure pybullet's
integration error.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

from sarl_lib.config import check_choice
from sarl_lib.sim.dynamics import control_torque, joint_acceleration, plant_constants
from sarl_lib.sim.plant import Plant

INTEGRATORS = ("symplectic_euler", "rk4")


class AnalyticArm(Plant):
    """The plant and controller integrated in plain Python floats.

    The plant of facts §1.2 (correct gravity) and the controller of facts §1.5.
    ``integrator="symplectic_euler"`` (default) is pybullet's scheme: per sub-step h = dt/substeps, qd <- qd +
    h qdd, q <- q + h qd, with the controller torque and the damping torque -b qd(period start) held over the
    period; it agrees with :class:`~sarl_lib.sim.arm.Arm` to rounding and is the reference for tests and for
    ``rollout_ratio``.  ``integrator="rk4"`` is the original's classical RK4 over the sub-steps with the
    damping inside the dynamics (facts §1.2), used to measure the discretisation error of the first.
    """

    def __init__(self, cfg, *, integrator: Literal["symplectic_euler", "rk4"] = "symplectic_euler"):
        check_choice("integrator", integrator, INTEGRATORS)
        self.cfg, self.integrator = cfg, integrator
        self._k = plant_constants(cfg)
        self._k_undamped = dataclasses.replace(self._k, b1=0.0, b2=0.0)

    def __reduce__(self):
        return _make_analytic, (self.cfg, self.integrator)

    def _simulate(self, columns):
        """Closed loop of facts §1.4 from the start state (see :class:`~sarl_lib.sim.plant.Plant`)."""
        cfg, k = self.cfg, self._k
        kp, kd, quirk = cfg.kp, cfg.kd, cfg.controller_quirk
        step = self._step_euler if self.integrator == "symplectic_euler" else self._step_rk4
        (q1, q2), qd1, qd2 = cfg.start_joint, 0.0, 0.0
        out = []
        for r1, r2, rd1, rd2, rdd1, rdd2 in zip(*columns):
            u1, u2 = control_torque(q1, q2, qd1, qd2, (r1, r2), (rd1, rd2), (rdd1, rdd2), k, kp, kd, quirk)
            q1, q2, qd1, qd2 = step(q1, q2, qd1, qd2, u1, u2)
            out += (q1, q2, qd1, qd2, u1, u2)
        return out

    def _step_euler(self, q1, q2, qd1, qd2, u1, u2):
        """One control period of semi-implicit Euler sub-steps.

        The damping torque is frozen at the period start, as pybullet's.
        """
        k, n = self._k_undamped, self.cfg.substeps
        h = self.cfg.dt / n
        u1 -= self._k.b1 * qd1
        u2 -= self._k.b2 * qd2
        for _ in range(n):
            a1, a2 = joint_acceleration(q1, q2, qd1, qd2, u1, u2, k)
            qd1 += h * a1
            qd2 += h * a2
            q1 += h * qd1
            q2 += h * qd2
        return q1, q2, qd1, qd2

    def _step_rk4(self, q1, q2, qd1, qd2, u1, u2):
        """One control period of classical RK4 sub-steps (facts §1.2).

        The torque u is held over the period (zero-order hold).
        """
        k, n = self._k, self.cfg.substeps
        h = self.cfg.dt / n
        accel = joint_acceleration
        for _ in range(n):
            a1, a2 = accel(q1, q2, qd1, qd2, u1, u2, k)
            b1, b2 = accel(
                q1 + 0.5 * h * qd1, q2 + 0.5 * h * qd2, qd1 + 0.5 * h * a1, qd2 + 0.5 * h * a2, u1, u2, k
            )
            v1, v2 = qd1 + 0.5 * h * a1, qd2 + 0.5 * h * a2
            c1, c2 = accel(
                q1 + 0.5 * h * v1, q2 + 0.5 * h * v2, qd1 + 0.5 * h * b1, qd2 + 0.5 * h * b2, u1, u2, k
            )
            w1, w2 = qd1 + 0.5 * h * b1, qd2 + 0.5 * h * b2
            e1, e2 = accel(q1 + h * w1, q2 + h * w2, qd1 + h * c1, qd2 + h * c2, u1, u2, k)
            x1, x2 = qd1 + h * c1, qd2 + h * c2
            q1 += h / 6.0 * (qd1 + 2.0 * v1 + 2.0 * w1 + x1)
            q2 += h / 6.0 * (qd2 + 2.0 * v2 + 2.0 * w2 + x2)
            qd1 += h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + e1)
            qd2 += h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + e2)
        return q1, q2, qd1, qd2


def _make_analytic(cfg, integrator):
    return AnalyticArm(cfg, integrator=integrator)
