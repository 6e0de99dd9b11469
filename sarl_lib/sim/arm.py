"""The simulated arm: tool reference -> IK -> joint controller -> plant -> FK (thesis Fig. 1-4).

A planar two-link arm in the vertical x-y plane (gravity along -y, q1 measured from +x), parameters of the
original implementation (facts §1.1).  A rollout takes the Cartesian tool reference of the DMP policy,
``ndarray (800, 2)``, turns it into a joint reference by inverse kinematics (facts §1.6), tracks it with a
computed-torque controller (facts §1.5) and returns the tool positions, ``ndarray (800, 2)``; sample i is
the state after control period i (facts §1.4), the initial state is not stored.

Two plants with the same interface:

- :class:`Arm` simulates the arm in pybullet (Featherstone articulated body, one DIRECT client per instance).
- :class:`AnalyticArm` integrates the same equations of motion (facts §1.2, without the factor-2 gravity
  bug, which a physics engine cannot have) in plain Python floats.  With ``integrator="symplectic_euler"``
  it reproduces pybullet's integrator step for step (agreement to rounding), which makes it the reference
  for tests and for the benchmark; ``integrator="rk4"`` is the original's classical RK4 (facts §1.2: two
  RK4 sub-steps per period, ``substeps=2``), accurate to ~1e-9 m, to measure pybullet's integration error.

What pybullet does, as measured with pybullet 3.2.7 (tests/test_arm.py checks each point):

- each internal sub-step is semi-implicit (symplectic) Euler: qd <- qd + h qdd(q, qd), then q <- q + h qd;
- torques set with TORQUE_CONTROL are cleared after every ``stepSimulation`` call, but held over the
  ``numSubSteps`` internal sub-steps of one call, so one call per control period is a zero-order hold;
- the URDF joint damping is honoured under torque control, as a torque -b qd evaluated once at the start
  of each ``stepSimulation`` call (so held over the sub-steps of one control period, like the controller
  torque).  With b = 3e-5 this moves the tool by under 2e-8 m from damping re-evaluated every sub-step.

Only the controller may keep the original's quirk C~(1,2) = -beta sin(q1)(qd1 + qd2) (``controller_quirk``);
its gravity feed-forward is the correct one, because the plant's gravity is correct.
"""
from __future__ import annotations

import dataclasses
import importlib.resources
import math
import tempfile
import weakref
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Literal

import numpy as np
import pybullet

IK_METHODS = ("analytic", "jacobian_1mm")
INTEGRATORS = ("symplectic_euler", "rk4")
START_JOINT = (math.pi / 6.0, 2.0 * math.pi / 3.0)
LENGTHS = (0.5, 0.5)
IK_STEP = 1e-3  # facts §1.6: fixed Cartesian step and tolerance of the original IK, metres
IK_MAX_ITER = 100_000  # facts §1.6: the original raises "ik stuck" after this many iterations
_URDF = "arm2dof.urdf"


class IKStuckError(RuntimeError):
    """The 1 mm Jacobian IK did not reach its tolerance within :data:`IK_MAX_ITER` iterations (facts §1.6)."""


# ----------------------------------------------------------------------------------------------- config


def _pair(name, value, *, positive=False, nonnegative=False):
    """``value`` as a tuple of two finite floats; ValueError naming ``name`` otherwise."""
    try:
        pair = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair of numbers, got {value!r}") from None
    if len(pair) != 2 or not all(math.isfinite(v) for v in pair):
        raise ValueError(f"{name} must be a pair of finite numbers, got {value!r}")
    if positive and min(pair) <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    if nonnegative and min(pair) < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return pair


def _scalar(name, value, *, positive=False, nonnegative=False):
    """``value`` as a finite float; ValueError naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if positive and value <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    if nonnegative and value < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return float(value)


def _integer(name, value, lo, hi):
    """``value`` as an int in [lo, hi]; ValueError naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


@dataclasses.dataclass(frozen=True, kw_only=True)
class ArmConfig:
    """Plant, controller and IK settings (facts §1.1, §1.5, §1.6); pairs are (link/joint 1, link/joint 2).

    Pairs accept any sequence (a JSON list, say) and are stored as tuples of floats.

    - ``lengths`` l, ``cogs`` r (CoG distance from the joint), ``masses`` m, ``inertias`` Iz (about the
      CoG), ``damping`` b (viscous joint damping), ``gravity`` g (acts along -y).
    - ``dt`` control period Ts, ``n_samples`` control periods per rollout.
    - ``start_joint``: initial joint state (velocities 0) and IK seed; gives the tool (0, 0.5).
    - ``kp``, ``kd``: PD gains (times the 2x2 identity) of the computed-torque controller.
    - ``ik``: ``"analytic"`` (exact, elbow branch of the start pose) or ``"jacobian_1mm"`` (the original's
      fixed 1 mm step pseudo-inverse iteration).
    - ``controller_quirk``: True = C~(1,2) uses sin(q1) as the original controller (facts §1.5).
    - ``substeps``: physics sub-steps per control period (the original: 2 RK4 sub-steps).  pybullet's
      semi-implicit Euler is first order, and the weak PD (Kp = 0.1) hardly corrects the drift it causes, so
      the sub-steps matter.  Measured on the theta = 0 rollout (default config) against RK4 (exact to 1e-9 m):

      ========  ================  ==================  ============  ============
      substeps  max tool dev.     |p_300 - v|^2       plane SSE     pybullet run
      ========  ================  ==================  ============  ============
      2         1.74 mm           0.057724            0.03861       8 ms
      4         0.87 mm           0.057908            0.03463       11 ms
      8         0.44 mm           0.058001            0.03270       17 ms
      16        0.22 mm           0.058048            0.03176       30 ms
      exact     0                 0.058095            0.03083
      ========  ================  ==================  ============  ============

      The default 4 keeps the deviation below the original IK's own 1 mm tolerance and the viapoint
      error within the size of the original's quirks (facts §10.1) at two thirds of the cost of 8: a
      thesis-scale ``make reproduce`` simulates about 50,000 rollouts, so this figure sets its wall time.
      The learners adapt to whichever plant they are given; use 8 or 16 where the physics itself matters.
      ``dt / substeps`` must split ``dt`` exactly in doubles (Bullet's sub-step accumulator).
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
    ik: Literal["analytic", "jacobian_1mm"] = "analytic"
    controller_quirk: bool = False
    substeps: int = 4

    def __post_init__(self):
        put = object.__setattr__
        put(self, "lengths", _pair("lengths", self.lengths, positive=True))
        put(self, "cogs", _pair("cogs", self.cogs, nonnegative=True))
        if any(r > l for r, l in zip(self.cogs, self.lengths)):
            raise ValueError(f"cogs must lie on the links (0 <= cog <= length), got {self.cogs!r}")
        put(self, "masses", _pair("masses", self.masses, positive=True))
        put(self, "inertias", _pair("inertias", self.inertias, positive=True))
        put(self, "damping", _pair("damping", self.damping, nonnegative=True))
        put(self, "gravity", _scalar("gravity", self.gravity, nonnegative=True))
        put(self, "dt", _scalar("dt", self.dt, positive=True))
        put(self, "n_samples", _integer("n_samples", self.n_samples, 2, 10**7))
        put(self, "start_joint", _pair("start_joint", self.start_joint))
        if abs(math.sin(self.start_joint[1])) < 1e-6:
            raise ValueError(f"start_joint must not be a singular pose (sin q2 = 0), got {self.start_joint!r}")
        put(self, "kp", _scalar("kp", self.kp, nonnegative=True))
        put(self, "kd", _scalar("kd", self.kd, nonnegative=True))
        if self.ik not in IK_METHODS:
            raise ValueError(f"ik must be one of {IK_METHODS}, got {self.ik!r}")
        if not isinstance(self.controller_quirk, bool):
            raise ValueError(f"controller_quirk must be a bool, got {self.controller_quirk!r}")
        put(self, "substeps", _integer("substeps", self.substeps, 1, 100))
        _check_substeps(self.dt, self.substeps)


def _check_substeps(dt, substeps):
    """Bullet splits each ``stepSimulation(dt)`` into int(dt / (dt/substeps)) sub-steps and carries the
    remainder over to the next call; refuse a split that is not exact, whose count could vary by call."""
    h = dt / substeps
    if int(dt / h) != substeps or dt - substeps * h != 0.0:
        raise ValueError(f"substeps: dt={dt!r} does not split exactly into {substeps!r} sub-steps")


# ------------------------------------------------------------------------------------------ kinematics


def forward_kinematics(q, *, lengths=LENGTHS):
    """Tool position of joint angles (facts §1.2): x = l1 c1 + l2 c12, y = l1 s1 + l2 s12.

    q: ndarray (..., 2) joint angles [rad] -> ndarray (..., 2) tool (x, y) [m].
    """
    q = np.asarray(q, dtype=float)
    q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
    l1, l2 = lengths
    return np.stack([l1 * np.cos(q1) + l2 * np.cos(q12), l1 * np.sin(q1) + l2 * np.sin(q12)], axis=-1)


def jacobian(q, *, lengths=LENGTHS):
    """Tool Jacobian d(x, y)/d(q1, q2): ndarray (..., 2) -> ndarray (..., 2, 2), row = tool coordinate."""
    q = np.asarray(q, dtype=float)
    q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
    l1, l2 = lengths
    s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q12), np.cos(q12)
    row_x = np.stack([-l1 * s1 - l2 * s12, -l2 * s12], axis=-1)
    row_y = np.stack([l1 * c1 + l2 * c12, l2 * c12], axis=-1)
    return np.stack([row_x, row_y], axis=-2)


def ik_analytic(tool, q_seed, *, lengths=LENGTHS):
    """Exact inverse kinematics on the elbow branch of ``q_seed`` (sign of sin q2), vectorised.

    tool: ndarray (n, 2); q_seed: (2,) -> ndarray (n, 2) joint angles.  Each column is unwrapped along the
    rows starting from the seed, so the angles are continuous and near the seed's.  A point out of reach
    is clipped to the workspace boundary (stretched or folded arm pointing at it); the 1 mm IK would
    instead fail there (facts §9.5, item 14).
    """
    tool = np.asarray(tool, dtype=float).reshape(-1, 2)
    l1, l2 = lengths
    x, y = tool[:, 0], tool[:, 1]
    r2 = x * x + y * y
    outer = np.maximum((l1 + l2) ** 2 - r2, 0.0)
    inner = np.maximum(r2 - (l1 - l2) ** 2, 0.0)
    q2 = 2.0 * np.arctan2(np.sqrt(outer), np.sqrt(inner))  # in [0, pi]; well conditioned near folds
    if math.sin(q_seed[1]) < 0.0:
        q2 = -q2
    q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    q = np.column_stack([q1, q2])
    return np.unwrap(np.vstack([np.asarray(q_seed, dtype=float), q]), axis=0)[1:]


def _ik_1mm_point(q1, q2, tx, ty, l1, l2):
    """One sample of the original IK (facts §1.6), plain floats: returns (q1, q2) within 1 mm of (tx, ty)."""
    for _ in range(IK_MAX_ITER):
        c1, s1, c12, s12 = math.cos(q1), math.sin(q1), math.cos(q1 + q2), math.sin(q1 + q2)
        ex, ey = tx - (l1 * c1 + l2 * c12), ty - (l1 * s1 + l2 * s12)
        err = math.hypot(ex, ey)
        if err <= IK_STEP:
            return q1, q2
        dx, dy = IK_STEP * ex / err, IK_STEP * ey / err
        j11, j12, j21, j22 = -l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12
        det = j11 * j22 - j12 * j21
        if abs(det) > 1e-12:  # pinv of a regular 2x2 matrix is its inverse
            q1 += (j22 * dx - j12 * dy) / det
            q2 += (j11 * dy - j21 * dx) / det
        else:
            d = np.linalg.pinv(np.array([[j11, j12], [j21, j22]])) @ np.array([dx, dy])
            q1, q2 = q1 + float(d[0]), q2 + float(d[1])
    raise IKStuckError(f"ik stuck: tool target ({tx}, {ty}) not reached in {IK_MAX_ITER} iterations")


def ik_jacobian_1mm(tool, q_start, *, lengths=LENGTHS):
    """The original's warm-started 1 mm pseudo-inverse IK (facts §1.6), sample by sample.

    Row i starts from the solution of row i-1 (row 0 from ``q_start``) and steps the joints by
    pinv(J) dx with |dx| = 1 mm towards the target until the tool is within 1 mm, so many rows keep the
    previous value (a staircase).  tool: ndarray (n, 2); q_start: (2,) -> ndarray (n, 2).
    Raises :class:`IKStuckError` after 100 000 iterations on one row.
    """
    tool = np.asarray(tool, dtype=float).reshape(-1, 2)
    l1, l2 = (float(v) for v in lengths)
    q1, q2 = (float(v) for v in q_start)
    out = []
    for tx, ty in tool.tolist():
        q1, q2 = _ik_1mm_point(q1, q2, tx, ty, l1, l2)
        out.append((q1, q2))
    return np.array(out, dtype=float).reshape(-1, 2)


def joint_reference(tool_ref, cfg):
    """Joint reference of a tool reference (facts §1.6): j_1 = start joint, j_i = IK(r_i) for i >= 2.

    Velocity and acceleration are backward differences with a zero first row:
    qd = [0, diff(j)/Ts], qdd = [0, diff(qd)/Ts].
    tool_ref: ndarray (n_samples, 2) -> (q, qd, qdd), each ndarray (n_samples, 2).
    """
    tool_ref = _check_reference(tool_ref, cfg)
    start = np.asarray(cfg.start_joint, dtype=float)
    solve = ik_analytic if cfg.ik == "analytic" else ik_jacobian_1mm
    q = np.vstack([start, solve(tool_ref[1:], start, lengths=cfg.lengths)])
    qd = np.vstack([np.zeros(2), np.diff(q, axis=0) / cfg.dt])
    qdd = np.vstack([np.zeros(2), np.diff(qd, axis=0) / cfg.dt])
    return q, qd, qdd


def _check_reference(tool_ref, cfg):
    """``tool_ref`` as a finite float ndarray (n_samples, 2); ValueError otherwise."""
    tool_ref = np.asarray(tool_ref, dtype=float)
    if tool_ref.shape != (cfg.n_samples, 2):
        raise ValueError(f"tool reference must have shape ({cfg.n_samples}, 2), got {tool_ref.shape}")
    if not np.all(np.isfinite(tool_ref)):
        raise ValueError("tool reference contains NaN or inf")
    return tool_ref


# -------------------------------------------------------------------------------------------- dynamics


@dataclasses.dataclass(frozen=True)
class PlantConstants:
    """Lumped constants of the equations of motion (facts §1.1): alpha, beta, delta [kg m^2], damping
    b1, b2, and the gravity torque coefficients g1 = (m1 r1 + m2 l1) g, g2 = m2 r2 g [N m]."""

    alpha: float
    beta: float
    delta: float
    b1: float
    b2: float
    g1: float
    g2: float


def plant_constants(cfg):
    """PlantConstants of an ArmConfig: alpha = Iz1 + Iz2 + m1 r1^2 + m2 (l1^2 + r2^2) (0.2075 by default),
    beta = m2 l1 r2 (0.0625), delta = Iz2 + m2 r2^2 (0.04125) (facts §1.1)."""
    (l1, _), (r1, r2), (m1, m2), (i1, i2) = cfg.lengths, cfg.cogs, cfg.masses, cfg.inertias
    return PlantConstants(
        alpha=i1 + i2 + m1 * r1 * r1 + m2 * (l1 * l1 + r2 * r2),
        beta=m2 * l1 * r2,
        delta=i2 + m2 * r2 * r2,
        b1=cfg.damping[0],
        b2=cfg.damping[1],
        g1=(m1 * r1 + m2 * l1) * cfg.gravity,
        g2=m2 * r2 * cfg.gravity,
    )


def mass_matrix(q2, k):
    """M(q) = [[alpha + 2 beta c2, delta + beta c2], [delta + beta c2, delta]] (facts §1.2), plain floats.

    Returns (m11, m12, m22); M is symmetric.
    """
    bc2 = k.beta * math.cos(q2)
    return k.alpha + 2.0 * bc2, k.delta + bc2, k.delta


def coriolis_matrix(q1, q2, qd1, qd2, k, quirk=False):
    """C(q, qd) with the viscous damping on its diagonal (facts §1.2), plain floats.

    C = [[-beta s2 qd2 + b1, -beta s2 (qd1 + qd2)], [beta s2 qd1, b2]].  ``quirk=True`` gives the original
    controller's C~, whose (1,2) element uses sin(q1) instead of sin(q2) (facts §1.5).
    Returns (c11, c12, c21, c22).
    """
    bs2 = k.beta * math.sin(q2)
    bs12 = k.beta * math.sin(q1) if quirk else bs2
    return -bs2 * qd2 + k.b1, -bs12 * (qd1 + qd2), bs2 * qd1, k.b2


def gravity_torque(q1, q2, k):
    """G(q) = [m1 g r1 c1 + m2 g (l1 c1 + r2 c12), m2 g r2 c12] (facts §1.2 without the factor-2 bug)."""
    g2 = k.g2 * math.cos(q1 + q2)
    return k.g1 * math.cos(q1) + g2, g2


def joint_acceleration(q1, q2, qd1, qd2, u1, u2, k):
    """Forward dynamics qdd = M^-1 (u - C qd - G) (facts §1.2), plain floats -> (qdd1, qdd2)."""
    m11, m12, m22 = mass_matrix(q2, k)
    c11, c12, c21, c22 = coriolis_matrix(q1, q2, qd1, qd2, k)
    gr1, gr2 = gravity_torque(q1, q2, k)
    f1 = u1 - c11 * qd1 - c12 * qd2 - gr1
    f2 = u2 - c21 * qd1 - c22 * qd2 - gr2
    det = m11 * m22 - m12 * m12
    return (m22 * f1 - m12 * f2) / det, (m11 * f2 - m12 * f1) / det


def control_torque(q1, q2, qd1, qd2, r, rd, rdd, k, kp, kd, quirk):
    """Computed-torque feed-forward plus PD (facts §1.5), at the measured state (q, qd):

    u = M(q) rdd + C~(q, qd) rd + G(q) + kp (r - q) + kd (rd - qd).
    r, rd, rdd: joint reference, velocity and acceleration of this sample, pairs of floats -> (u1, u2).
    """
    (r1, r2), (rd1, rd2), (rdd1, rdd2) = r, rd, rdd
    m11, m12, m22 = mass_matrix(q2, k)
    c11, c12, c21, c22 = coriolis_matrix(q1, q2, qd1, qd2, k, quirk)
    gr1, gr2 = gravity_torque(q1, q2, k)
    u1 = m11 * rdd1 + m12 * rdd2 + c11 * rd1 + c12 * rd2 + gr1 + kp * (r1 - q1) + kd * (rd1 - qd1)
    u2 = m12 * rdd1 + m22 * rdd2 + c21 * rd1 + c22 * rd2 + gr2 + kp * (r2 - q2) + kd * (rd2 - qd2)
    return u1, u2


# -------------------------------------------------------------------------------------------- rollouts


@dataclasses.dataclass(frozen=True)
class ArmRollout:
    """Everything of one rollout, each ndarray (n_samples, 2); row i is after control period i (facts §1.4)
    except ``torque`` (the controller output applied during period i) and ``joint_ref`` (IK reference r_i)."""

    q: np.ndarray
    qd: np.ndarray
    torque: np.ndarray
    tool: np.ndarray
    joint_ref: np.ndarray


def _rollout(cfg, joint_ref, rows):
    """ArmRollout from the flat per-period rows (q1, q2, qd1, qd2, u1, u2), a list of n_samples tuples."""
    a = np.array(rows, dtype=float).reshape(-1, 6)
    q = a[:, 0:2]
    return ArmRollout(q=q, qd=a[:, 2:4], torque=a[:, 4:6],
                      tool=forward_kinematics(q, lengths=cfg.lengths), joint_ref=joint_ref)


class _ArmBase:
    """Shared run API: subclasses implement ``_simulate(r, rd, rdd) -> rows`` for one reset rollout."""

    cfg: ArmConfig

    def run(self, ref_tool):
        """Tool trajectory of one rollout: ndarray (n_samples, 2) reference -> (n_samples, 2) tool."""
        return self.run_full(ref_tool).tool

    def run_full(self, ref_tool):
        """One rollout from the start state, with joint states and torques: -> :class:`ArmRollout`."""
        q, qd, qdd = joint_reference(ref_tool, self.cfg)
        rows = self._simulate(q.tolist(), qd.tolist(), qdd.tolist())
        return _rollout(self.cfg, q, rows)

    def run_batch(self, refs):
        """Tool trajectories of a batch: ndarray (n, n_samples, 2) -> (n, n_samples, 2)."""
        refs = np.asarray(refs, dtype=float)
        if refs.ndim != 3:
            raise ValueError(f"refs must have shape (n, {self.cfg.n_samples}, 2), got {refs.shape}")
        out = np.empty(refs.shape, dtype=float)
        for i, ref in enumerate(refs):
            out[i] = self.run(ref)
        return out

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    def close(self):
        """Release resources (nothing for the analytic arm)."""

    def __reduce__(self):
        return type(self), (self.cfg,)


class AnalyticArm(_ArmBase):
    """The plant of facts §1.2 (correct gravity) and the controller of facts §1.5, in plain Python floats.

    ``integrator="symplectic_euler"`` (default) is pybullet's scheme: per sub-step h = dt/substeps,
    qd <- qd + h qdd, q <- q + h qd, with the controller torque and the damping torque -b qd(period start)
    held over the period; it agrees with :class:`Arm` to rounding and is the reference for tests and for
    ``rollout_ratio``.  ``integrator="rk4"`` is the original's classical RK4 over the sub-steps with the
    damping inside the dynamics (facts §1.2), used to measure the discretisation error of the first.
    """

    def __init__(self, cfg, *, integrator: Literal["symplectic_euler", "rk4"] = "symplectic_euler"):
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
        self.cfg, self.integrator = cfg, integrator
        self._k = plant_constants(cfg)
        self._k_undamped = dataclasses.replace(self._k, b1=0.0, b2=0.0)

    def __reduce__(self):
        return _make_analytic, (self.cfg, self.integrator)

    def _simulate(self, r, rd, rdd):
        """Closed loop of facts §1.4 from the start state; lists of (2,) rows -> list of 6-tuples."""
        cfg, k = self.cfg, self._k
        kp, kd, quirk = cfg.kp, cfg.kd, cfg.controller_quirk
        step = self._step_euler if self.integrator == "symplectic_euler" else self._step_rk4
        (q1, q2), qd1, qd2 = cfg.start_joint, 0.0, 0.0
        rows = []
        for ri, rdi, rddi in zip(r, rd, rdd):
            u1, u2 = control_torque(q1, q2, qd1, qd2, ri, rdi, rddi, k, kp, kd, quirk)
            q1, q2, qd1, qd2 = step(q1, q2, qd1, qd2, u1, u2)
            rows.append((q1, q2, qd1, qd2, u1, u2))
        return rows

    def _step_euler(self, q1, q2, qd1, qd2, u1, u2):
        """One control period of semi-implicit Euler sub-steps, damping torque frozen at the period start."""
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
        """One control period of classical RK4 sub-steps with u held (zero-order hold), facts §1.2."""
        k, n = self._k, self.cfg.substeps
        h = self.cfg.dt / n
        for _ in range(n):
            a1, a2 = joint_acceleration(q1, q2, qd1, qd2, u1, u2, k)
            b1, b2 = joint_acceleration(q1 + 0.5 * h * qd1, q2 + 0.5 * h * qd2,
                                        qd1 + 0.5 * h * a1, qd2 + 0.5 * h * a2, u1, u2, k)
            v1, v2 = qd1 + 0.5 * h * a1, qd2 + 0.5 * h * a2
            c1, c2 = joint_acceleration(q1 + 0.5 * h * v1, q2 + 0.5 * h * v2,
                                        qd1 + 0.5 * h * b1, qd2 + 0.5 * h * b2, u1, u2, k)
            w1, w2 = qd1 + 0.5 * h * b1, qd2 + 0.5 * h * b2
            e1, e2 = joint_acceleration(q1 + h * w1, q2 + h * w2, qd1 + h * c1, qd2 + h * c2, u1, u2, k)
            x1, x2 = qd1 + h * c1, qd2 + h * c2
            q1 += h / 6.0 * (qd1 + 2.0 * v1 + 2.0 * w1 + x1)
            q2 += h / 6.0 * (qd2 + 2.0 * v2 + 2.0 * w2 + x2)
            qd1 += h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + e1)
            qd2 += h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + e2)
        return q1, q2, qd1, qd2


def _make_analytic(cfg, integrator):
    return AnalyticArm(cfg, integrator=integrator)


# ---------------------------------------------------------------------------------------------- pybullet


def urdf_text(cfg):
    """The packaged arm URDF with the link lengths, CoGs, masses, inertias and damping of ``cfg``."""
    root = ET.fromstring(importlib.resources.files("sarl_lib.sim").joinpath(_URDF).read_text())
    for i, name in enumerate(("link1", "link2")):
        inertial = root.find(f"./link[@name='{name}']/inertial")
        inertial.find("origin").set("xyz", f"{cfg.cogs[i]!r} 0 0")
        inertial.find("mass").set("value", repr(cfg.masses[i]))
        for axis in ("ixx", "iyy", "izz"):
            inertial.find("inertia").set(axis, repr(cfg.inertias[i]))
    for i, name in enumerate(("shoulder", "elbow")):
        root.find(f"./joint[@name='{name}']/dynamics").set("damping", repr(cfg.damping[i]))
    root.find("./joint[@name='elbow']/origin").set("xyz", f"{cfg.lengths[0]!r} 0 0")
    root.find("./joint[@name='tool']/origin").set("xyz", f"{cfg.lengths[1]!r} 0 0")
    return ET.tostring(root, encoding="unicode")


class Arm(_ArmBase):
    """The arm simulated in pybullet: one DIRECT client per instance (close it, or use ``with``).

    Settings (each needed; see the module docstring for what pybullet does with them): the URDF loaded
    with URDF_USE_INERTIA_FROM_FILE and a fixed base; gravity (0, -g, 0); time step dt with
    numSubSteps = substeps (one ``stepSimulation`` call per control period); pybullet's linear and
    angular link damping set to 0; the default velocity motors disabled (VELOCITY_CONTROL with force 0);
    viscous damping from the URDF joint <dynamics damping>; the massless tip has an explicit mass 0.
    Each rollout resets the joint state (resetJointState), so rollouts are bit-for-bit repeatable.
    """

    def __init__(self, cfg):
        self.cfg = cfg
        self._k = plant_constants(cfg)
        self._cid = pybullet.connect(pybullet.DIRECT)
        self._finalizer = weakref.finalize(self, _disconnect, self._cid)
        self._body = self._load()
        self._configure()

    def _load(self):
        """Load the URDF of ``cfg`` (written to a temporary file, removed right after loading)."""
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / _URDF
            path.write_text(urdf_text(self.cfg))
            return pybullet.loadURDF(str(path), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                                     physicsClientId=self._cid)

    def _configure(self):
        """Gravity, time step, damping and motors as listed in the class docstring; checks the masses."""
        cid, body, cfg = self._cid, self._body, self.cfg
        pybullet.setGravity(0.0, -cfg.gravity, 0.0, physicsClientId=cid)
        pybullet.setTimeStep(cfg.dt, physicsClientId=cid)
        pybullet.setPhysicsEngineParameter(numSubSteps=cfg.substeps, physicsClientId=cid)
        for link in (-1, 0, 1, 2):
            pybullet.changeDynamics(body, link, linearDamping=0.0, angularDamping=0.0, physicsClientId=cid)
        pybullet.setJointMotorControlArray(body, [0, 1], pybullet.VELOCITY_CONTROL, forces=[0.0, 0.0],
                                           physicsClientId=cid)
        masses = [pybullet.getDynamicsInfo(body, j, physicsClientId=cid)[0] for j in (0, 1, 2)]
        if masses != [*cfg.masses, 0.0]:
            raise RuntimeError(f"pybullet link masses {masses} differ from the config {cfg.masses} + tip 0")

    def close(self):
        """Disconnect the pybullet client (idempotent)."""
        self._finalizer()

    def _simulate(self, r, rd, rdd):
        """Closed loop of facts §1.4 from the start state; lists of (2,) rows -> list of 6-tuples."""
        if not self._finalizer.alive:
            raise RuntimeError("Arm is closed")
        cfg, k, cid, body = self.cfg, self._k, self._cid, self._body
        kp, kd, quirk = cfg.kp, cfg.kd, cfg.controller_quirk
        joints, torque_mode = [0, 1], pybullet.TORQUE_CONTROL
        set_torques, step, get_states = (pybullet.setJointMotorControlArray, pybullet.stepSimulation,
                                         pybullet.getJointStates)
        (q1, q2), qd1, qd2 = cfg.start_joint, 0.0, 0.0
        pybullet.resetJointState(body, 0, q1, 0.0, physicsClientId=cid)
        pybullet.resetJointState(body, 1, q2, 0.0, physicsClientId=cid)
        rows = []
        for ri, rdi, rddi in zip(r, rd, rdd):
            u1, u2 = control_torque(q1, q2, qd1, qd2, ri, rdi, rddi, k, kp, kd, quirk)
            set_torques(body, joints, torque_mode, forces=(u1, u2), physicsClientId=cid)
            step(physicsClientId=cid)
            (q1, qd1, _, _), (q2, qd2, _, _) = get_states(body, joints, physicsClientId=cid)
            rows.append((q1, q2, qd1, qd2, u1, u2))
        return rows


def _disconnect(cid):
    if pybullet.isConnected(physicsClientId=cid):
        pybullet.disconnect(physicsClientId=cid)
