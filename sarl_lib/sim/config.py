"""Settings of the simulated arm: plant, controller, integration, IK.

Facts §1.1 (plant), §1.5 (controller), §1.6 (IK).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

from sarl_lib.config import added, check_int, check_literals, check_pair, check_real

START_JOINT = (math.pi / 6.0, 2.0 * math.pi / 3.0)
LENGTHS = (0.5, 0.5)


@dataclasses.dataclass(frozen=True, kw_only=True)
class ArmConfig:
    """Plant, controller and IK settings of the arm (facts §1.1, §1.5, §1.6).

    Pairs are (link/joint 1, link/joint 2); they accept any sequence (a JSON list, say) and are stored as
    tuples of floats.

    - ``lengths`` l, ``cogs`` r (CoG distance from the joint), ``masses`` m, ``inertias`` Iz (about the
      CoG), ``damping`` b (viscous joint damping), ``gravity`` g (acts along -y).
    - ``dt`` control period Ts, ``n_samples`` control periods per rollout.
    - ``start_joint``: initial joint state (velocities 0) and IK seed; gives the tool (0, 0.5).
    - ``kp``, ``kd``: PD gains (times the 2x2 identity) of the computed-torque controller.
    - ``ik``: ``"analytic"`` (exact, elbow branch of the start pose) or ``"jacobian_1mm"`` (the original's
      fixed 1 mm step pseudo-inverse iteration).
    - ``controller_quirk``: True = C~(1,2) uses sin(q1) as the original controller (facts §1.5).
    - ``substeps``: physics sub-steps per control period (the original: 2 RK4 sub-steps). pybullet's
      semi-implicit Euler is first order, and the weak PD (Kp = 0.1) hardly corrects the drift it causes, so
      the sub-steps matter. The default 4 keeps every tool coordinate within 0.87 mm of the exact path
      (1.03 mm as a distance, about the original IK's own 1 mm tolerance) and the viapoint error within the
      size of the original's quirks (facts §10.1), at a little over half the cost of 8: a thesis-scale
      ``make reproduce`` simulates about 50,000 rollouts, so this setting sets its wall time (the table of
      deviations and run times per setting is in docs/performance.md). The learners adapt to whichever plant
      they are given; use 8 or 16 where the physics itself matters. ``dt / substeps`` must split ``dt``
      exactly in doubles (Bullet's sub-step accumulator).
    - ``plant``: ``"pybullet"`` (:class:`~sarl_lib.sim.arm.Arm`) or ``"analytic_rk4"`` (the original's own
      integration, classical RK4 over the sub-steps, :class:`~sarl_lib.sim.analytic.AnalyticArm`; chapter
      10's plant ablation). Added after configs were stored: left out of them at its default.
    """

    lengths: tuple[float, float] = LENGTHS
    cogs: tuple[float, float] = (0.25, 0.25)
    masses: tuple[float, float] = (0.5, 0.5)
    inertias: tuple[float, float] = (0.01, 0.01)
    damping: tuple[float, float] = (3e-5, 3e-5)
    gravity: float = 9.81
    dt: float = 0.01
    n_samples: int = 800
    start_joint: tuple[float, float] = START_JOINT
    kp: float = 0.1
    kd: float = 1.0
    ik: Literal["analytic", "jacobian_1mm", "jacobian_1mm_clipped"] = "analytic"
    controller_quirk: bool = False
    substeps: int = 4
    plant: Literal["pybullet", "analytic_rk4"] = added("pybullet")

    def __post_init__(self):
        put = object.__setattr__
        for name in ("lengths", "masses", "inertias"):
            put(self, name, check_pair(name, getattr(self, name), 0.0, low_open=True))
        for name in ("cogs", "damping"):
            put(self, name, check_pair(name, getattr(self, name), 0.0))
        if any(r > l for r, l in zip(self.cogs, self.lengths)):
            raise ValueError(f"cogs must lie on the links (0 <= cog <= length), got {self.cogs!r}")
        put(self, "start_joint", check_pair("start_joint", self.start_joint))
        if abs(math.sin(self.start_joint[1])) < 1e-6:
            raise ValueError(
                f"start_joint must not be a singular pose (sin q2 = 0), got {self.start_joint!r}"
            )
        for name in ("gravity", "kp", "kd"):
            put(self, name, check_real(name, getattr(self, name), 0.0))
        put(self, "dt", check_real("dt", self.dt, 0.0, low_open=True))
        put(self, "n_samples", check_int("n_samples", self.n_samples, 2, 10**7))
        check_literals(self)
        if not isinstance(self.controller_quirk, bool):
            raise ValueError(f"controller_quirk must be a bool, got {self.controller_quirk!r}")
        put(self, "substeps", check_int("substeps", self.substeps, 1, 100))
        check_substeps(self.dt, self.substeps)


def check_substeps(dt, substeps):
    """Refuse a sub-step split of ``dt`` that is not exact in doubles.

    Bullet splits each ``stepSimulation(dt)`` into int(dt / (dt/substeps)) sub-steps and carries the
    remainder over to the next call, so an inexact split could vary the count from call to call.
    """
    h = dt / substeps
    if int(dt / h) != substeps or dt - substeps * h != 0.0:
        raise ValueError(f"substeps: dt={dt!r} does not split exactly into {substeps!r} sub-steps")
