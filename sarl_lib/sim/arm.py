"""The arm simulated in pybullet, one DIRECT client per instance.

pybullet (Featherstone articulated body) is imported when the first :class:`Arm` is built, not with this
module, so the learner and everything above it import without it.

What pybullet does, as measured with pybullet 3.2.7 (tests/test_arm.py checks each point):

- each internal sub-step is semi-implicit (symplectic) Euler: qd <- qd + h qdd(q, qd), then q <- q + h qd;
- torques set with TORQUE_CONTROL are cleared after every ``stepSimulation`` call, but held over the
  ``numSubSteps`` internal sub-steps of one call, so one call per control period is a zero-order hold;
- the URDF joint damping is honoured under torque control, as a torque -b qd evaluated at the start of
  each ``stepSimulation`` call (so held over the sub-steps of one control period, like the controller
  torque). With b = 3e-5 this moves the tool by under 2e-8 m from damping re-evaluated every sub-step.

Only the controller may keep the original's quirk C~(1,2) = -beta sin(q1)(qd1 + qd2) (``controller_quirk``);
its gravity feed-forward is the correct one, because the plant's gravity is correct.

The closed loop (:meth:`Arm._simulate`) is the part of a rollout that cannot be vectorised: per control
period one controller evaluation and three pybullet calls (set the torques, step, read the joint states).
It is written for speed, and every choice keeps the numbers bit for bit (tests/test_arm.py holds the
rollouts to a verbatim copy of a reference loop): the controller is
:func:`sarl_lib.sim.dynamics.control_torque` written out inline, term for term in the same order (so the
same roundings; M22 = delta and C22 = b2 substituted, which are the same floats; the signs of C11 and C12
folded into the sums, as (-a) b + c == c - a b exactly); pybullet functions are bound to locals and called
positionally with tuples (keyword parsing costs more than the call); the reference is read through ``zip``
over six float lists (which reuses its tuple); the record is a flat list extended per period and turned
into an array per rollout (``np.fromiter`` with a count).

A rollout's floor is its ``stepSimulation`` calls alone (:meth:`Arm.step_only`); the set and read calls of
every period (:meth:`Arm.calls_only`) cost about 0.3 of that floor on their own, so ``rollout_floor_ratio``
cannot reach 1.3 while a period needs them. Where the time of a rollout goes, and the variants measured
against this loop, are in docs/performance.md.
"""

from __future__ import annotations

import importlib.resources
import math
import tempfile
import weakref
import xml.etree.ElementTree as ET
from pathlib import Path

from sarl_lib.sim.config import ArmConfig
from sarl_lib.sim.dynamics import plant_constants
from sarl_lib.sim.plant import Plant

__all__ = ["Arm", "ArmConfig", "urdf_text"]

_URDF = "arm2dof.urdf"
#: Joint indices of the shoulder and elbow in the URDF (the tip is joint 2, fixed).
JOINTS = (0, 1)
#: ``on_rollouts(n)`` is called after each batch of ``n`` rollouts an :class:`Arm` simulated, in the process
#: that simulated them; None calls nothing. Run accounting sets it (:func:`sarl_lib.runs.runlog.count_here`).
on_rollouts = None


def _pybullet():
    """The pybullet module, imported when the first arm is built."""
    # late: pybullet takes about 0.3 s to import and prints a build banner; the learner and every layer
    # above it import without it (an analytic or given simulator never needs it)
    import pybullet

    return pybullet


def urdf_text(cfg):
    """The packaged arm URDF, with the link parameters of ``cfg``.

    Link lengths, CoGs, masses, inertias and joint damping are written into it.
    """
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


class Arm(Plant):
    """The arm simulated in pybullet: one DIRECT client per instance.

    Close it, or use it as a context manager. Settings (each needed; see the module docstring for what
    pybullet does with them): the URDF loaded with URDF_USE_INERTIA_FROM_FILE and a fixed base; gravity (0,
    -g, 0); time step dt with numSubSteps = substeps (one ``stepSimulation`` call per control period);
    pybullet's linear and angular link damping set to 0; the default velocity motors disabled
    (VELOCITY_CONTROL with force 0); viscous damping from the URDF joint <dynamics damping>; the massless tip
    has an explicit mass 0. Each rollout resets the joint state (resetJointState), so rollouts are bit-for-bit
    repeatable.
    """

    def __init__(self, cfg):
        self.cfg = cfg
        self._k = plant_constants(cfg)
        self._pb = pb = _pybullet()
        self._cid = pb.connect(pb.DIRECT)
        self._finalizer = weakref.finalize(self, _disconnect, pb, self._cid)
        self._body = self._load()
        self._configure()

    def _load(self):
        """Load the URDF of ``cfg`` through a temporary file, removed after loading."""
        pb = self._pb
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / _URDF
            path.write_text(urdf_text(self.cfg))
            return pb.loadURDF(
                str(path), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=self._cid
            )

    def _configure(self):
        """Set gravity, time step, damping and motors; check the masses.

        The settings are those of the class docstring.
        """
        pb, cid, body, cfg = self._pb, self._cid, self._body, self.cfg
        pb.setGravity(0.0, -cfg.gravity, 0.0, physicsClientId=cid)
        pb.setTimeStep(cfg.dt, physicsClientId=cid)
        pb.setPhysicsEngineParameter(numSubSteps=cfg.substeps, physicsClientId=cid)
        for link in (-1, 0, 1, 2):
            pb.changeDynamics(body, link, linearDamping=0.0, angularDamping=0.0, physicsClientId=cid)
        pb.setJointMotorControlArray(
            body, JOINTS, pb.VELOCITY_CONTROL, forces=[0.0, 0.0], physicsClientId=cid
        )
        masses = [pb.getDynamicsInfo(body, j, physicsClientId=cid)[0] for j in (0, 1, 2)]
        if masses != [*cfg.masses, 0.0]:
            raise RuntimeError(f"pybullet link masses {masses} differ from the config {cfg.masses} + tip 0")

    def close(self):
        """Disconnect the pybullet client (idempotent)."""
        self._finalizer()

    def reset(self):
        """Put the arm in its start state, velocities 0.

        The start is ``cfg.start_joint``; raises RuntimeError once the arm is closed.
        """
        if not self._finalizer.alive:
            raise RuntimeError("Arm is closed")
        (q1, q2), pb = self.cfg.start_joint, self._pb
        pb.resetJointState(self._body, 0, q1, 0.0, physicsClientId=self._cid)
        pb.resetJointState(self._body, 1, q2, 0.0, physicsClientId=self._cid)

    def step_only(self, n_steps=None):
        """The pybullet floor of one rollout: stepping alone.

        ``n_steps`` (default ``cfg.n_samples``) ``stepSimulation`` calls from the start state and nothing
        else; the benchmark and ``make reproduce`` time it.
        """
        self.reset()
        step, cid = self._pb.stepSimulation, self._cid
        for _ in range(self.cfg.n_samples if n_steps is None else n_steps):
            step(cid)

    def calls_only(self, n_steps=None):
        """The floor of any closed loop through pybullet's Python API.

        What :meth:`step_only` does plus, per step, the two other pybullet calls of a control period (zero
        torques set before the step, the joint states read after it) and nothing else; same physics as
        :meth:`step_only` (zero torque). The benchmark times it.
        """
        self.reset()
        pb, cid, body, joints, zero = self._pb, self._cid, self._body, JOINTS, (0.0, 0.0)
        set_torques, step, get_states = pb.setJointMotorControlArray, pb.stepSimulation, pb.getJointStates
        mode = pb.TORQUE_CONTROL
        for _ in range(self.cfg.n_samples if n_steps is None else n_steps):
            set_torques(body, joints, mode, zero, zero, zero, zero, zero, cid)
            step(cid)
            get_states(body, joints, cid)

    def _simulated(self, n):
        if on_rollouts is not None:
            on_rollouts(n)

    def _simulate(self, columns):
        """Closed loop of facts §1.4 from the start state.

        Per period the controller at the measured state, then set, step, read (see
        :class:`~sarl_lib.sim.plant.Plant` and the module docstring).
        """
        self.reset()
        pb, cfg, k, cid, body = self._pb, self.cfg, self._k, self._cid, self._body
        alpha, beta, delta, b1, b2, g1, g2 = k.alpha, k.beta, k.delta, k.b1, k.b2, k.g1, k.g2
        kp, kd, quirk, cos, sin = cfg.kp, cfg.kd, cfg.controller_quirk, math.cos, math.sin
        set_torques, step, get_states = pb.setJointMotorControlArray, pb.stepSimulation, pb.getJointStates
        joints, torque_mode, unused = JOINTS, pb.TORQUE_CONTROL, (0.0, 0.0)
        (q1, q2), qd1, qd2 = cfg.start_joint, 0.0, 0.0
        out = []
        for r1, r2, rd1, rd2, rdd1, rdd2 in zip(*columns):
            bc2, bs2 = beta * cos(q2), beta * sin(q2)  # M = [[alpha + 2 bc2, delta + bc2], [., delta]]
            bs12 = beta * sin(q1) if quirk else bs2
            m12, g2q = delta + bc2, g2 * cos(q1 + q2)
            # c11 rd1 + c12 rd2 with the signs folded in: (-a) b + c == c - a b exactly, so no negations
            u1 = (
                (alpha + 2.0 * bc2) * rdd1
                + m12 * rdd2
                + (b1 - bs2 * qd2) * rd1
                - bs12 * (qd1 + qd2) * rd2
                + (g1 * cos(q1) + g2q)
                + kp * (r1 - q1)
                + kd * (rd1 - qd1)
            )
            u2 = (
                m12 * rdd1
                + delta * rdd2
                + bs2 * qd1 * rd1
                + b2 * rd2
                + g2q
                + kp * (r2 - q2)
                + kd * (rd2 - qd2)
            )
            # positional: body, joints, mode, target positions, target velocities, forces, kp, kd, client
            set_torques(body, joints, torque_mode, unused, unused, (u1, u2), unused, unused, cid)
            step(cid)
            (q1, qd1, _, _), (q2, qd2, _, _) = get_states(body, joints, cid)
            out += (q1, q2, qd1, qd2, u1, u2)
        return out


def _disconnect(pb, cid):
    if pb.isConnected(physicsClientId=cid):
        pb.disconnect(physicsClientId=cid)
