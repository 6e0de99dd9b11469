"""Equations of motion of the arm and its computed-torque controller.

Facts §1.1, §1.2 (plant) and §1.5 (controller). Plain Python floats throughout: at two joints, per-sample
numpy arrays cost far more than the arithmetic. :func:`control_torque` is the controller every plant applies;
the pybullet arm writes the same expression inline (see :mod:`sarl_lib.sim.arm`) and the tests hold the two
equal bit for bit.
"""

from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class PlantConstants:
    """Lumped constants of the equations of motion (facts §1.1).

    alpha, beta, delta [kg m^2], damping b1, b2, and the gravity torque coefficients
    g1 = (m1 r1 + m2 l1) g, g2 = m2 r2 g [N m].
    """

    alpha: float
    beta: float
    delta: float
    b1: float
    b2: float
    g1: float
    g2: float


def plant_constants(cfg):
    """The :class:`PlantConstants` of an ArmConfig (facts §1.1).

    alpha = Iz1 + Iz2 + m1 r1^2 + m2 (l1^2 + r2^2) (0.2075 by default), beta = m2 l1 r2 (0.0625),
    delta = Iz2 + m2 r2^2 (0.04125).
    """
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
    """Mass matrix M(q) of facts §1.2, in plain floats.

    M = [[alpha + 2 beta c2, delta + beta c2], [delta + beta c2, delta]]. Returns (m11, m12, m22); M is
    symmetric.
    """
    bc2 = k.beta * math.cos(q2)
    return k.alpha + 2.0 * bc2, k.delta + bc2, k.delta


def coriolis_matrix(q1, q2, qd1, qd2, k, quirk=False):
    """Coriolis matrix C(q, qd), viscous damping on its diagonal (facts §1.2).

    C = [[-beta s2 qd2 + b1, -beta s2 (qd1 + qd2)], [beta s2 qd1, b2]].  ``quirk=True`` gives the original
    controller's C~, whose (1,2) element uses sin(q1) instead of sin(q2) (facts §1.5).
    Returns (c11, c12, c21, c22).
    """
    bs2 = k.beta * math.sin(q2)
    bs12 = k.beta * math.sin(q1) if quirk else bs2
    return -bs2 * qd2 + k.b1, -bs12 * (qd1 + qd2), bs2 * qd1, k.b2


def gravity_torque(q1, q2, k):
    """Gravity torque G(q) of facts §1.2, without the factor-2 bug.

    G = [m1 g r1 c1 + m2 g (l1 c1 + r2 c12), m2 g r2 c12].
    """
    g2 = k.g2 * math.cos(q1 + q2)
    return k.g1 * math.cos(q1) + g2, g2


def joint_acceleration(q1, q2, qd1, qd2, u1, u2, k):
    """Forward dynamics: the joint accelerations under torques u (facts §1.2).

    qdd = M^-1 (u - C qd - G); plain floats in, ``(qdd1, qdd2)`` out.
    """
    m11, m12, m22 = mass_matrix(q2, k)
    c11, c12, c21, c22 = coriolis_matrix(q1, q2, qd1, qd2, k)
    gr1, gr2 = gravity_torque(q1, q2, k)
    f1 = u1 - c11 * qd1 - c12 * qd2 - gr1
    f2 = u2 - c21 * qd1 - c22 * qd2 - gr2
    det = m11 * m22 - m12 * m12
    return (m22 * f1 - m12 * f2) / det, (m11 * f2 - m12 * f1) / det


def control_torque(q1, q2, qd1, qd2, r, rd, rdd, k, kp, kd, quirk):
    """Computed-torque feed-forward plus PD at the measured state (facts §1.5).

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
