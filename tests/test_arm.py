"""Tests of sarl_lib.sim: kinematics, IK, dynamics, controller, pybullet plant vs the analytic plant, and the
original's verification numbers (facts §10.1)."""

from __future__ import annotations

import json
import math
import pickle
import subprocess
import sys
import time

import numpy as np
import pybullet
import pytest

from sarl_lib.runs import floor, runlog
from sarl_lib.sim import AnalyticArm, Arm, ArmConfig, dynamics, kinematics

VIAPOINT = np.array([0.3, 0.6])
CORRECT_GRAVITY = dynamics.gravity_torque


def dmp_theta0(n=800, dt=0.01, start=(0.0, 0.5), goal=(0.5, 0.3)):
    """The original's DMP reference with theta = 0 (facts §3): explicit Euler, y_k uses the old z.

    Local helper (sarl_lib.dmp is another module): tau = 0.5/8, alpha_z = 25, beta_z = 6.25, f = 0.
    -> ndarray (n, 2).
    """
    tau, az, bz = 0.0625, 25.0, 6.25
    y, z, g = np.array(start, float), np.zeros(2), np.array(goal, float)
    out = [y.copy()]
    for _ in range(1, n):
        zd = tau * (az * (bz * (g - y) - z))
        y, z = y + dt * tau * z, z + dt * zd
        out.append(y.copy())
    return np.array(out)


def min_jerk(n=800, dt=0.01, duration=6.0, start=(0.0, 0.5), goal=(0.5, 0.3)):
    """Minimum-jerk straight line from start to goal in ``duration`` seconds, then at rest: (n, 2)."""
    s = np.clip(np.arange(n) * dt / duration, 0.0, 1.0)
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    return np.asarray(start) + np.outer(s, np.subtract(goal, start))


@pytest.fixture(scope="module")
def pb_arm():
    with Arm(ArmConfig()) as a:
        yield a


# ------------------------------------------------------------------------------------------- config


def test_config_defaults_match_the_original():
    cfg = ArmConfig()
    k = dynamics.plant_constants(cfg)
    assert (k.alpha, k.beta, k.delta) == pytest.approx((0.2075, 0.0625, 0.04125), abs=1e-15)  # facts §1.1
    np.testing.assert_allclose(
        kinematics.forward_kinematics(cfg.start_joint), [0.0, 0.5], atol=1e-15
    )  # facts §1.3
    assert (cfg.kp, cfg.kd, cfg.dt, cfg.n_samples, cfg.damping) == (0.1, 1.0, 0.01, 800, (3e-5, 3e-5))


def test_config_accepts_json_lists_and_stays_hashable():
    cfg = ArmConfig(lengths=[0.5, 0.5], start_joint=[math.pi / 6, 2 * math.pi / 3])
    assert cfg == ArmConfig() and hash(cfg) == hash(ArmConfig())


@pytest.mark.parametrize(
    "field, value",
    [
        ("lengths", (0.5, -0.1)),
        ("lengths", (0.5,)),
        ("cogs", (0.6, 0.25)),
        ("masses", (0.0, 0.5)),
        ("inertias", (0.01, float("nan"))),
        ("damping", (-1e-5, 0.0)),
        ("gravity", -9.81),
        ("dt", 0.0),
        ("n_samples", 1),
        ("n_samples", 800.0),
        ("start_joint", (0.5, 0.0)),
        ("kp", -0.1),
        ("kd", "1"),
        ("ik", "pybullet"),
        ("controller_quirk", 1),
        ("substeps", 0),
        ("substeps", 2.0),
    ],
)
def test_bad_config_value_raises_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ArmConfig(**{field: value})


def test_substeps_that_do_not_split_dt_exactly_are_refused():
    with pytest.raises(ValueError, match="substeps"):
        ArmConfig(substeps=55)  # 0.01 / (0.01 / 55) rounds below 55: pybullet then does 54 sub-steps


# --------------------------------------------------------------------------------------- kinematics


def random_joints(n, rng):
    """Joint angles on the start pose's elbow branch, away from the singular poses: (n, 2)."""
    return np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(0.2, np.pi - 0.2, n)])


def test_jacobian_matches_finite_differences():
    q = random_joints(20, np.random.default_rng(1))
    eps = 1e-6
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = eps
        fd = (kinematics.forward_kinematics(q + dq) - kinematics.forward_kinematics(q - dq)) / (2 * eps)
        np.testing.assert_allclose(kinematics.jacobian(q)[:, :, j], fd, atol=1e-9)


def test_forward_kinematics_known_poses():
    np.testing.assert_allclose(
        kinematics.forward_kinematics([[0.0, 0.0], [np.pi / 2, -np.pi / 2]]),
        [[1.0, 0.0], [0.5, 0.5]],
        atol=1e-15,
    )


def test_analytic_ik_round_trips_exactly():
    q = random_joints(500, np.random.default_rng(2))
    tool = kinematics.forward_kinematics(q)
    q_ik = np.vstack([kinematics.ik_analytic(t[None], qi) for t, qi in zip(tool, q)])  # seeded at the answer
    np.testing.assert_allclose(q_ik, q, atol=1e-12)
    np.testing.assert_allclose(
        kinematics.forward_kinematics(kinematics.ik_analytic(tool, q[0])), tool, atol=1e-12
    )


def test_analytic_ik_stays_on_the_start_branch_and_is_continuous():
    ref = dmp_theta0()
    q = kinematics.ik_analytic(ref[1:], ArmConfig().start_joint)
    assert np.all(q[:, 1] > 0.0)  # elbow branch of q2 = 2 pi / 3
    assert np.max(np.abs(np.diff(q, axis=0))) < 0.01
    np.testing.assert_allclose(q[0], ArmConfig().start_joint, atol=1e-12)  # the DMP's ref[1] is its start
    # a seed shifted by 2 pi gives the same pose, unwrapped next to the seed
    shifted = kinematics.ik_analytic(ref[1:], np.add(ArmConfig().start_joint, (2 * np.pi, 0.0)))
    np.testing.assert_allclose(shifted - q, np.tile([2 * np.pi, 0.0], (len(q), 1)), atol=1e-12)


def test_analytic_ik_clips_unreachable_points_to_the_boundary():
    q = kinematics.ik_analytic(np.array([[0.0, 2.0]]), (0.5, 1.0))
    np.testing.assert_allclose(q, [[np.pi / 2, 0.0]], atol=1e-12)


def test_one_mm_ik_is_within_one_mm_and_a_staircase():
    ref = dmp_theta0()
    q = kinematics.ik_jacobian_1mm(ref[1:], ArmConfig().start_joint)
    err = np.linalg.norm(kinematics.forward_kinematics(q) - ref[1:], axis=1)
    assert err.max() <= 1e-3
    assert err.max() > 5e-4  # the tolerance is 1 mm, not exact (facts §1.6)
    stays = np.all(np.diff(q, axis=0) == 0.0, axis=1).mean()
    assert stays == pytest.approx(0.44, abs=0.01)  # facts §1.6: 44 % of the samples keep the previous value


def test_one_mm_ik_gets_stuck_out_of_reach():
    with pytest.raises(kinematics.IKStuckError, match="ik stuck"):
        kinematics.ik_jacobian_1mm(np.array([[1.5, 0.0]]), ArmConfig().start_joint)


def test_clipped_one_mm_ik_reaches_what_the_arm_can_and_points_at_the_rest():
    # The target a chapter-10 plant trial met (facts §9.5 item 14: the original's run failed there): 1.1 mm
    # beyond the stretched arm (0.5 + 0.5 m). Reachable points are left exactly as they are.
    far = np.array([[0.20599520963310192, 0.979731187514356]])
    with pytest.raises(kinematics.IKStuckError):
        kinematics.ik_jacobian_1mm(far, ArmConfig().start_joint)
    ref = dmp_theta0()
    assert np.array_equal(kinematics.clip_to_reach(ref), ref)
    inside = kinematics.clip_to_reach(np.array([[1.5, 0.0], [0.0, 0.0], [0.0, 1e-4]]))
    assert np.allclose(np.hypot(*inside.T), [1.0 - 1e-3, 0.0, 1e-3])  # the origin has no direction to keep
    clipped = kinematics.clip_to_reach(far)
    assert np.hypot(*clipped[0]) == pytest.approx(1.0 - 1e-3, abs=1e-12)  # 1 mm inside the stretched arm
    q = kinematics.ik_jacobian_1mm(clipped, ArmConfig().start_joint)
    tool = kinematics.forward_kinematics(q)[0]
    assert np.linalg.norm(tool - clipped[0]) <= 1e-3  # the IK's own 1 mm tolerance
    assert abs(math.atan2(tool[1], tool[0]) - math.atan2(far[0, 1], far[0, 0])) < 2e-3  # pointing at it
    q_ref, _, _ = kinematics.joint_reference(
        np.vstack([ref[:-1], far]), ArmConfig(ik="jacobian_1mm_clipped")
    )  # the option clips; ik="jacobian_1mm" would raise here
    assert np.all(np.isfinite(q_ref))


@pytest.mark.parametrize("ik", ["analytic", "jacobian_1mm"])
def test_joint_reference_backward_differences(ik):
    cfg = ArmConfig(ik=ik)
    ref = dmp_theta0()
    q, qd, qdd = kinematics.joint_reference(ref, cfg)
    assert q.shape == qd.shape == qdd.shape == (800, 2)
    np.testing.assert_array_equal(q[0], cfg.start_joint)
    np.testing.assert_array_equal(qd[0], 0.0)
    np.testing.assert_array_equal(qdd[0], 0.0)
    np.testing.assert_allclose(qd[1:], np.diff(q, axis=0) / 0.01, rtol=1e-15)
    np.testing.assert_allclose(qdd[1:], np.diff(qd, axis=0) / 0.01, rtol=1e-15)
    assert np.linalg.norm(kinematics.forward_kinematics(q) - ref, axis=1).max() <= (
        1e-3 if ik != "analytic" else 1e-12
    )


def test_joint_reference_refuses_bad_shapes_and_nan():
    with pytest.raises(ValueError, match="shape"):
        kinematics.joint_reference(np.zeros((799, 2)), ArmConfig())
    bad = dmp_theta0()
    bad[5, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        kinematics.joint_reference(bad, ArmConfig())


# ----------------------------------------------------------------------------------------- dynamics


def lagrangian_terms(q, qd, cfg):
    """Kinetic energy and potential energy of the two links from their CoG motion: independent of the
    closed-form M and G.  q, qd: (2,) -> (T, V)."""
    (l1, _), (r1, r2), (m1, m2), (i1, i2) = cfg.lengths, cfg.cogs, cfg.masses, cfg.inertias
    p1 = r1 * np.array([np.cos(q[0]), np.sin(q[0])])
    p2 = l1 * np.array([np.cos(q[0]), np.sin(q[0])]) + r2 * np.array(
        [np.cos(q[0] + q[1]), np.sin(q[0] + q[1])]
    )
    v1 = r1 * qd[0] * np.array([-np.sin(q[0]), np.cos(q[0])])
    v2 = l1 * qd[0] * np.array([-np.sin(q[0]), np.cos(q[0])]) + r2 * (qd[0] + qd[1]) * np.array(
        [-np.sin(q[0] + q[1]), np.cos(q[0] + q[1])]
    )
    kinetic = 0.5 * (m1 * v1 @ v1 + m2 * v2 @ v2 + i1 * qd[0] ** 2 + i2 * (qd[0] + qd[1]) ** 2)
    return kinetic, cfg.gravity * (m1 * p1[1] + m2 * p2[1])


def test_mass_matrix_and_gravity_follow_from_the_energies():
    cfg = ArmConfig(masses=(0.7, 0.4), cogs=(0.2, 0.3), inertias=(0.02, 0.005))
    k = dynamics.plant_constants(cfg)
    rng = np.random.default_rng(3)
    for q, qd in zip(random_joints(10, rng), rng.normal(size=(10, 2))):
        m11, m12, m22 = dynamics.mass_matrix(q[1], k)
        kinetic, _ = lagrangian_terms(q, qd, cfg)
        assert 0.5 * qd @ np.array([[m11, m12], [m12, m22]]) @ qd == pytest.approx(kinetic, rel=1e-12)
        grad = [
            (lagrangian_terms(q + d, qd, cfg)[1] - lagrangian_terms(q - d, qd, cfg)[1]) / 2e-6
            for d in np.eye(2) * 1e-6
        ]
        np.testing.assert_allclose(dynamics.gravity_torque(q[0], q[1], k), grad, atol=1e-8)


def test_equations_of_motion_match_pybullet_inverse_dynamics(pb_arm):
    """pybullet's own M(q) and inverse dynamics (which leaves out joint damping) vs facts §1.2."""
    k = dynamics.plant_constants(pb_arm.cfg)
    rng = np.random.default_rng(4)
    for q, qd, qdd in zip(random_joints(10, rng), rng.normal(size=(10, 2)), rng.normal(size=(10, 2))):
        q, qd, qdd = q.tolist(), qd.tolist(), qdd.tolist()
        m11, m12, m22 = dynamics.mass_matrix(q[1], k)
        pb_m = pybullet.calculateMassMatrix(pb_arm._body, q, physicsClientId=pb_arm._cid)
        np.testing.assert_allclose(pb_m, [[m11, m12], [m12, m22]], atol=1e-14)
        c11, c12, c21, c22 = dynamics.coriolis_matrix(q[0], q[1], qd[0], qd[1], k)
        g1, g2 = dynamics.gravity_torque(q[0], q[1], k)
        tau = [
            m11 * qdd[0] + m12 * qdd[1] + (c11 - k.b1) * qd[0] + c12 * qd[1] + g1,
            m12 * qdd[0] + m22 * qdd[1] + c21 * qd[0] + (c22 - k.b2) * qd[1] + g2,
        ]
        pb_tau = pybullet.calculateInverseDynamics(pb_arm._body, q, qd, qdd, physicsClientId=pb_arm._cid)
        np.testing.assert_allclose(pb_tau, tau, atol=1e-13)


def test_controller_quirk_changes_only_c12():
    k = dynamics.plant_constants(ArmConfig())
    right = dynamics.coriolis_matrix(0.3, 1.2, 0.5, -0.7, k)
    quirk = dynamics.coriolis_matrix(0.3, 1.2, 0.5, -0.7, k, quirk=True)
    assert right[0] == quirk[0] and right[2:] == quirk[2:]
    assert quirk[1] == pytest.approx(-0.0625 * math.sin(0.3) * (0.5 - 0.7), rel=1e-15)


def test_controller_holds_the_start_pose_with_gravity_alone():
    cfg = ArmConfig()
    k = dynamics.plant_constants(cfg)
    q1, q2 = cfg.start_joint
    u = dynamics.control_torque(q1, q2, 0.0, 0.0, (q1, q2), (0.0, 0.0), (0.0, 0.0), k, cfg.kp, cfg.kd, False)
    assert u == dynamics.gravity_torque(q1, q2, k)


# ------------------------------------------------------------------------------------ plants compared


@pytest.mark.parametrize("quirk, ik", [(False, "analytic"), (True, "jacobian_1mm")])
def test_pybullet_equals_the_symplectic_euler_reference(quirk, ik):
    """Same scheme (pybullet's semi-implicit Euler, torque and damping held over the period), so only
    rounding separates them (measured 1e-15 m).  1e-12 m is far below any physics slip: dropping the
    3e-5 damping alone moves the tool 9e-8 m, one sub-step more or less moves it ~2e-4 m."""
    cfg = ArmConfig(controller_quirk=quirk, ik=ik)
    ref = min_jerk()
    with Arm(cfg) as a:
        full = a.run_full(ref)
    ref_full = AnalyticArm(cfg).run_full(ref)
    assert np.max(np.abs(full.tool - ref_full.tool)) <= 1e-12
    assert np.max(np.abs(full.qd - ref_full.qd)) <= 1e-10
    np.testing.assert_array_equal(full.joint_ref, ref_full.joint_ref)
    np.testing.assert_array_equal(full.torque[0], ref_full.torque[0])  # same start state, same controller
    assert np.max(np.abs(full.torque - ref_full.torque)) <= 1e-10
    undamped = AnalyticArm(ArmConfig(controller_quirk=quirk, ik=ik, damping=(0.0, 0.0))).run(ref)
    assert np.max(np.abs(full.tool - undamped)) > 1e-8  # the test would see a lost damping term


@pytest.mark.parametrize("quirk", [False, True])
def test_pybullet_loop_applies_exactly_the_controller_of_dynamics(quirk):
    """The pybullet loop writes the controller inline for speed; at every period the torque it applied must
    be dynamics.control_torque at the state it had measured, bit for bit (the same floats, same order)."""
    cfg = ArmConfig(controller_quirk=quirk)
    k = dynamics.plant_constants(cfg)
    with Arm(cfg) as a:
        full = a.run_full(dmp_theta0())
    _, qd_ref, qdd_ref = kinematics.joint_reference(dmp_theta0(), cfg)
    q = np.vstack([cfg.start_joint, full.q[:-1]]).tolist()  # state measured before period i
    qd = np.vstack([np.zeros(2), full.qd[:-1]]).tolist()
    expected = [
        dynamics.control_torque(*qi, *qdi, r, rd, rdd, k, cfg.kp, cfg.kd, quirk)
        for qi, qdi, r, rd, rdd in zip(q, qd, full.joint_ref.tolist(), qd_ref.tolist(), qdd_ref.tolist())
    ]
    np.testing.assert_array_equal(full.torque, np.array(expected))


def test_pybullet_urdf_follows_a_non_default_config():
    """Link lengths, CoGs, masses, inertias and damping all reach pybullet (same 1e-12 m bound as above)."""
    lengths = (0.6, 0.4)
    start = tuple(kinematics.ik_analytic(np.array([[0.0, 0.5]]), (0.5, 2.0), lengths=lengths)[0].tolist())
    cfg = ArmConfig(
        lengths=lengths,
        cogs=(0.2, 0.3),
        masses=(0.7, 0.4),
        inertias=(0.02, 0.005),
        damping=(1e-3, 2e-3),
        gravity=9.0,
        start_joint=start,
        kp=0.5,
        kd=2.0,
        substeps=4,
    )
    ref = min_jerk()
    with Arm(cfg) as a:
        tool = a.run(ref)
    assert np.max(np.abs(tool - AnalyticArm(cfg).run(ref))) <= 1e-12
    assert np.max(np.abs(tool - ref)) < 0.01


def test_euler_discretisation_error_is_first_order_and_small_at_the_default():
    """pybullet's integrator is first order: its tool deviation from an accurate RK4 solution halves
    when the sub-steps double (measured 0.87 mm at 4, 0.44 mm at 8 on the theta = 0 rollout)."""
    ref = dmp_theta0()
    exact = AnalyticArm(ArmConfig(substeps=4), integrator="rk4").run(ref)  # RK4 error ~1e-10 m here
    err = {n: np.max(np.abs(AnalyticArm(ArmConfig(substeps=n)).run(ref) - exact)) for n in (4, 8)}
    assert err[4] / err[8] == pytest.approx(2.0, abs=0.05)
    assert err[8] <= 5e-4


def test_default_substeps_deviation_per_coordinate_and_as_a_distance():
    """ArmConfig.substeps: at 4 sub-steps every coordinate stays within the original IK's 1 mm of the RK4
    path (0.87 mm), but the largest distance does not (1.03 mm); at 8 both do."""
    ref = dmp_theta0()
    exact = AnalyticArm(ArmConfig(substeps=16), integrator="rk4").run(ref)
    dev = {n: AnalyticArm(ArmConfig(substeps=n)).run(ref) - exact for n in (4, 8)}
    assert np.max(np.abs(dev[4])) < 1e-3 < np.max(np.linalg.norm(dev[4], axis=1))
    assert np.max(np.linalg.norm(dev[8], axis=1)) < 1e-3


def test_tip_link_is_where_forward_kinematics_says(pb_arm):
    pb_arm.run(min_jerk())
    state = pybullet.getJointStates(pb_arm._body, [0, 1], physicsClientId=pb_arm._cid)
    tip = pybullet.getLinkState(pb_arm._body, 2, computeForwardKinematics=True, physicsClientId=pb_arm._cid)[
        4
    ]
    np.testing.assert_allclose(tip[:2], kinematics.forward_kinematics([state[0][0], state[1][0]]), atol=1e-14)
    assert tip[2] == 0.0  # the arm stays in the x-y plane


def test_tracking_error_is_millimetres(pb_arm):
    """The PD gains are weak (Kp = 0.1), so the tool trails the reference by mm (facts §1.6: 5.7 / 1.3 mm on
    the original); with pybullet's velocity motors left on it would be 0.28 m."""
    ref = min_jerk()
    err = np.max(np.abs(pb_arm.run(ref) - ref), axis=0)
    assert np.all(err < 6e-3) and np.max(err) > 1e-3


# -------------------------------------------------------------------------------------- repeatability


def test_rollouts_are_bit_identical_across_calls_and_instances(pb_arm):
    ref, other = min_jerk(), dmp_theta0()
    first = pb_arm.run(ref)
    pb_arm.run(other)
    np.testing.assert_array_equal(pb_arm.run(ref), first)
    with Arm(ArmConfig()) as fresh:
        np.testing.assert_array_equal(fresh.run(ref), first)
    np.testing.assert_array_equal(pb_arm.run_batch(np.stack([other, ref]))[1], first)
    with pickle.loads(pickle.dumps(pb_arm)) as copy:
        np.testing.assert_array_equal(copy.run(ref), first)


def test_a_batch_gives_each_rollout_what_it_gets_alone():
    """IK and FK run vectorised over a batch; the numbers must not depend on it (both plants)."""
    rng = np.random.default_rng(7)
    refs = np.stack(
        [min_jerk(goal=g) for g in rng.uniform([0.3, 0.1], [0.6, 0.5], size=(4, 2))] + [dmp_theta0()]
    )
    analytic = AnalyticArm(ArmConfig(controller_quirk=True))
    with Arm(ArmConfig(controller_quirk=True)) as a:
        for plant in (a, analytic):
            batch = plant.run_batch(refs)
            for ref, tool in zip(refs, batch):
                np.testing.assert_array_equal(tool, plant.run(ref))
                np.testing.assert_array_equal(tool, plant.run_full(ref).tool)


def loop_of_commit_020e48d(arm, columns):
    """``Arm._simulate`` as it was at commit 020e48d, verbatim but for the names: the reference the loop's
    speed-ups are held to, bit for bit."""
    arm.reset()
    pb, cfg, k, cid, body = arm._pb, arm.cfg, arm._k, arm._cid, arm._body
    alpha, beta, delta, b1, b2, g1, g2 = k.alpha, k.beta, k.delta, k.b1, k.b2, k.g1, k.g2
    kp, kd, quirk, cos, sin = cfg.kp, cfg.kd, cfg.controller_quirk, math.cos, math.sin
    set_torques, step, get_states = pb.setJointMotorControlArray, pb.stepSimulation, pb.getJointStates
    joints, torque_mode, unused = [0, 1], pb.TORQUE_CONTROL, (0.0, 0.0)
    (q1, q2), qd1, qd2 = cfg.start_joint, 0.0, 0.0
    out = []
    for r1, r2, rd1, rd2, rdd1, rdd2 in zip(*columns):
        bc2, bs2 = beta * cos(q2), beta * sin(q2)
        bs12 = beta * sin(q1) if quirk else bs2
        m12, g2q = delta + bc2, g2 * cos(q1 + q2)
        u1 = (
            (alpha + 2.0 * bc2) * rdd1
            + m12 * rdd2
            + (-bs2 * qd2 + b1) * rd1
            + (-bs12 * (qd1 + qd2)) * rd2
            + (g1 * cos(q1) + g2q)
            + kp * (r1 - q1)
            + kd * (rd1 - qd1)
        )
        u2 = (
            m12 * rdd1 + delta * rdd2 + (bs2 * qd1) * rd1 + b2 * rd2 + g2q + kp * (r2 - q2) + kd * (rd2 - qd2)
        )
        set_torques(body, joints, torque_mode, unused, unused, (u1, u2), unused, unused, cid)
        step(cid)
        (q1, qd1, _, _), (q2, qd2, _, _) = get_states(body, joints, cid)
        out += (q1, q2, qd1, qd2, u1, u2)
    return out


def rollout_of_commit_020e48d(arm, ref):
    """One rollout (IK, loop, FK) as commit 020e48d computed it: (record (800, 6), tool (800, 2))."""
    q_ref, qd_ref, qdd_ref = kinematics.joint_reference(ref, arm.cfg)
    columns = np.concatenate([q_ref, qd_ref, qdd_ref], axis=-1).T.tolist()
    record = np.array(loop_of_commit_020e48d(arm, columns)).reshape(-1, 6)
    return record, kinematics.forward_kinematics(record[:, 0:2], lengths=arm.cfg.lengths)


@pytest.mark.parametrize(
    "cfg",
    [
        ArmConfig(),
        ArmConfig(controller_quirk=True, ik="jacobian_1mm"),
        ArmConfig(substeps=8, kp=0.5, kd=2.0),
        ArmConfig(
            lengths=(0.6, 0.4),
            cogs=(0.2, 0.3),
            masses=(0.7, 0.4),
            inertias=(0.02, 0.005),
            damping=(1e-3, 2e-3),
            gravity=9.0,
            start_joint=(0.848062, 2.168203),
            controller_quirk=True,
        ),
    ],
)
def test_rollouts_are_bit_for_bit_those_of_the_loop_before_its_speed_ups(cfg):
    """The fast loop (and the record and FK around it) changed only how the same floats are computed:
    q, qd, torque and tool equal those of commit 020e48d's loop bit for bit, alone and in a batch."""
    rng = np.random.default_rng(11)
    refs = np.stack(
        [min_jerk(goal=g) for g in rng.uniform([0.3, 0.1], [0.6, 0.5], size=(3, 2))] + [dmp_theta0()]
    )
    refs[:, :, 1] += 0.02 * np.sin(np.linspace(0.0, 9.0, 800))  # wiggles, so qd and qdd change sign
    with Arm(cfg) as a:
        batch = a.run_batch(refs)
        for ref, tool in zip(refs, batch):
            record, old_tool = rollout_of_commit_020e48d(a, ref)
            full = a.run_full(ref)
            for new, old in [
                (full.q, record[:, 0:2]),
                (full.qd, record[:, 2:4]),
                (full.torque, record[:, 4:6]),
                (full.tool, old_tool),
                (tool, old_tool),
            ]:
                np.testing.assert_array_equal(new, old)


def test_importing_the_learner_does_not_import_pybullet():
    code = "import sys, sarl_lib.sim, sarl_lib.learner; sys.exit('pybullet' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_closed_arm_refuses_to_run_and_close_is_idempotent():
    a = Arm(ArmConfig())
    a.close()
    a.close()
    with pytest.raises(RuntimeError, match="closed"):
        a.run(min_jerk())


def test_run_checks_the_reference_shape(pb_arm):
    with pytest.raises(ValueError, match="shape"):
        pb_arm.run(np.zeros((800, 3)))
    with pytest.raises(ValueError, match="shape"):
        pb_arm.run_batch(np.zeros((800, 2)))


# ------------------------------------------------------------------------- facts §10.1 verification


def original_gravity(q1, q2, k):
    """The original plant's and controller's G, with the factor 2 on joint 2 (facts §1.2)."""
    g1, g2 = CORRECT_GRAVITY(q1, q2, k)
    return g1, 2.0 * g2


def test_original_theta0_rollout_is_reproduced(monkeypatch):
    """With the original's gravity bug (plant and controller), C~ quirk, 1 mm IK and RK4, the analytic arm
    gives facts §10.1 digit for digit: this pins IK, controller, sample indexing and integration."""
    monkeypatch.setattr(dynamics, "gravity_torque", original_gravity)
    cfg = ArmConfig(controller_quirk=True, ik="jacobian_1mm", substeps=2)
    ref = dmp_theta0()
    tool = AnalyticArm(cfg, integrator="rk4").run(ref)
    np.testing.assert_allclose(ref[299], [0.3393, 0.3643], atol=5e-5)  # facts §3
    assert np.sum((tool[299] - VIAPOINT) ** 2) == pytest.approx(0.0577764215, abs=1e-10)
    np.testing.assert_allclose(tool[299], [0.344540, 0.363795], atol=5e-7)
    assert np.sum((tool[600:, 0] - 0.5) ** 2) == pytest.approx(0.025039, abs=5e-7)
    np.testing.assert_allclose(tool[-1], [0.49727, 0.30170], atol=5e-6)
    np.testing.assert_allclose(np.max(np.abs(tool - ref), axis=0), [5.7e-3, 1.3e-3], atol=5e-5)
    np.testing.assert_allclose(tool[:200].mean(axis=0), [0.100035, 0.460852], atol=5e-7)


def test_correct_gravity_matches_the_facts_sensitivity():
    """facts §10.1: fixing the gravity factor gives viapoint error 0.057859 and plane SSE 0.03298."""
    cfg = ArmConfig(controller_quirk=True, ik="jacobian_1mm", substeps=2)
    tool = AnalyticArm(cfg, integrator="rk4").run(dmp_theta0())
    assert np.sum((tool[299] - VIAPOINT) ** 2) == pytest.approx(0.057859, abs=5e-7)
    # 0.0329749927 here, 7e-9 below the half-way point 0.032975 of the facts' 4-digit value 0.03298
    assert np.sum((tool[600:, 0] - 0.5) ** 2) == pytest.approx(0.03298, abs=5.1e-6)


def test_pybullet_theta0_viapoint_error_is_close_to_the_original(pb_arm):
    """facts §10.1: 0.0578 ** 0.5 = 0.2404 m.  The quirks move it by ~2e-4 m, the default integrator by
    ~2e-4 m (0.44 mm at most along the path), so 1 mm is the honest bound."""
    tool = pb_arm.run(dmp_theta0())
    assert np.linalg.norm(tool[299] - VIAPOINT) == pytest.approx(math.sqrt(0.0578), abs=1e-3)
    assert np.max(np.linalg.norm(tool, axis=1)) < 0.9  # no singularity penalty (facts §10.1: 0.582)


# ------------------------------------------------------------------ the floor and the rollouts of a run


def test_rollouts_are_counted_in_the_run_log_only_when_one_is_set(tmp_path, monkeypatch):
    log = tmp_path / "rollouts.jsonl"
    monkeypatch.delenv(runlog.LOG_ENV, raising=False)
    monkeypatch.setattr("sarl_lib.sim.arm.on_rollouts", None)
    runlog.count_here()  # as a notebook's provenance.start and every trial worker do
    with Arm(ArmConfig()) as a:
        a.run(min_jerk())
        assert not log.exists()
        runlog.write_start(log, floor_per_rollout_s=0.005, workers=2)
        monkeypatch.setenv(runlog.LOG_ENV, str(log))
        a.run_batch(np.stack([min_jerk(), dmp_theta0(), min_jerk()]))
        a.run_full(dmp_theta0())
        AnalyticArm(ArmConfig()).run(min_jerk())  # not pybullet: not counted
    events = [json.loads(line) for line in log.read_text().splitlines()]
    assert [e["event"] for e in events] == ["start", "rollouts", "rollouts"]
    assert [e["n"] for e in events[1:]] == [3, 1]


def test_run_summary_is_rollouts_times_floor_over_workers(tmp_path):
    log = tmp_path / "rollouts.jsonl"
    head = runlog.write_start(log, floor_per_rollout_s=0.006, workers=2)
    for n in (10, 10, 1):
        runlog.count_rollouts(n, path=log)
    with log.open("a") as fh:
        fh.write("not json\n")
    out = runlog.run_summary(log, started=head["time"] - 5.0, wall_time_s=0.189)
    assert out["rollouts_simulated"] == 21
    assert out["floor_s"] == pytest.approx(21 * 0.006 / 2, abs=5e-4)  # rounded to 1 ms
    assert out["floor_ratio"] == pytest.approx(0.189 / (21 * 0.006 / 2), abs=5e-4)
    assert (
        runlog.run_summary(log, started=head["time"] + 60.0, wall_time_s=1.0)["floor_s"] is None
    )  # stale log
    assert runlog.run_summary(tmp_path / "missing.jsonl", started=0.0, wall_time_s=1.0)["floor_ratio"] is None


def test_floor_start_line_times_the_stepping_alone(tmp_path):
    rec = floor.start_log(tmp_path / "logs" / "rollouts.jsonl")
    assert rec["floor_per_rollout_s"] > 0.0 and rec["workers"] >= 1 and rec["stepping_calls"] == 800
    assert rec["repeats"] >= floor.REPEATS and rec["floor_per_rollout_s"] <= rec["median_s"]
    assert json.loads((tmp_path / "logs" / "rollouts.jsonl").read_text()) == rec


def test_the_floor_is_the_fastest_repeat_over_at_least_min_seconds():
    """A fake clock: each step_only 'takes' the next of the given durations; the timing goes on until both
    REPEATS repeats and MIN_SECONDS have passed, and the floor is the fastest repeat."""

    class Clock:
        def __init__(self):
            self.now = 0.0

        def __call__(self):
            return self.now

    clock = Clock()

    class FakeArm:  # the first call is the warm-up
        def __init__(self):
            self.durations = iter([0.5] + [0.01, 0.3, 0.004, 0.2] * 100)

        def step_only(self):
            clock.now += next(self.durations)

    times = floor.stepping_times(FakeArm(), repeats=3, min_seconds=2.0, clock=clock)
    assert len(times) > 3 and sum(times) >= 2.0 and sum(times[:-1]) < 2.0  # 3 repeats would be 0.314 s
    assert 0.5 not in times  # the warm-up is not timed
    assert floor.stepping_seconds(FakeArm(), repeats=3, min_seconds=0.0, clock=clock) == pytest.approx(0.004)


def test_the_run_floor_is_the_lower_of_the_start_and_end_timings(tmp_path):
    log = tmp_path / "rollouts.jsonl"
    head = runlog.write_start(log, floor_per_rollout_s=0.0115, workers=2)  # a noisy start
    runlog.count_rollouts(1000, path=log)
    runlog.write_end(log, floor_per_rollout_s=0.0064)
    out = runlog.run_summary(log, started=head["time"] - 1.0, wall_time_s=8.0)
    assert out["floor_per_rollout_s"] == 0.0064 and out["floor_per_rollout_start_s"] == 0.0115
    assert out["floor_s"] == pytest.approx(3.2) and out["floor_ratio"] == pytest.approx(2.5)
    rec = floor.end_log(log)
    assert rec["event"] == "end" and json.loads(log.read_text().splitlines()[-1]) == rec
    assert runlog.run_summary(log, started=head["time"] - 1.0, wall_time_s=8.0)[
        "floor_per_rollout_end_s"
    ] == round(rec["floor_per_rollout_s"], 6)


def test_the_run_floor_is_the_lowest_of_start_samples_and_end(tmp_path, monkeypatch):
    """A host slowed at both ends of a run must not make the run look closer to its floor: an in-run sample
    lower than the start and end timings is the floor; samples are counted and their lowest kept; a sample
    is written only where a run log is set, by the executor of every notebook as by hand."""
    log = tmp_path / "rollouts.jsonl"
    head = runlog.write_start(log, floor_per_rollout_s=0.0088, workers=2)
    runlog.count_rollouts(1000, path=log)
    runlog.write_sample(log, floor_per_rollout_s=0.0070)
    runlog.write_sample(log, floor_per_rollout_s=0.0064)
    runlog.count_rollouts(1000, path=log)
    runlog.write_end(log, floor_per_rollout_s=0.0087)
    out = runlog.run_summary(log, started=head["time"] - 1.0, wall_time_s=16.0)
    assert out["floor_per_rollout_s"] == 0.0064 and out["floor_per_rollout_samples_s"] == 0.0064
    assert out["floor_samples"] == 2 and out["rollouts_simulated"] == 2000
    assert out["floor_s"] == pytest.approx(6.4) and out["floor_ratio"] == pytest.approx(2.5)
    monkeypatch.delenv(runlog.LOG_ENV, raising=False)
    assert floor.sample_log() is None and len(log.read_text().splitlines()) == 6
    monkeypatch.setenv(runlog.LOG_ENV, str(log))
    rec = floor.sample_log(seconds=0.05)
    assert rec["event"] == "sample" and rec["floor_per_rollout_s"] > 0.0 and rec["repeats"] >= 5
    assert json.loads(log.read_text().splitlines()[-1]) == rec
    assert runlog.run_summary(log, started=head["time"] - 1.0, wall_time_s=16.0)["floor_samples"] == 3


def test_step_only_is_the_plant_stepped_from_the_start_with_no_torque():
    """step_only(n) is n stepSimulation calls from the start state and nothing else: the arm falls freely,
    as the analytic plant's own Euler steps with zero torque say (to rounding; few steps, the double
    pendulum amplifies rounding)."""
    cfg = ArmConfig()
    analytic = AnalyticArm(cfg)
    (q1, q2), qd1, qd2 = cfg.start_joint, 0.0, 0.0
    for _ in range(50):
        q1, q2, qd1, qd2 = analytic._step_euler(q1, q2, qd1, qd2, 0.0, 0.0)
    with Arm(cfg) as a:
        a.run(min_jerk())  # whatever ran before, step_only starts from the start state
        a.step_only(50)
        (p1, v1, _, _), (p2, v2, _, _) = pybullet.getJointStates(a._body, [0, 1], physicsClientId=a._cid)
    np.testing.assert_allclose([p1, p2, v1, v2], [q1, q2, qd1, qd2], rtol=0, atol=1e-12)
    assert abs(p1 - cfg.start_joint[0]) > 1e-3  # it did move


def test_calls_only_steps_like_step_only_and_reads_the_state():
    """calls_only adds zero torques and state reads around the same steps: the same state, bit for bit."""
    with Arm(ArmConfig()) as a:
        states = []
        for fn in (a.step_only, a.calls_only):
            a.run(min_jerk())
            fn(50)
            states.append(pybullet.getJointStates(a._body, [0, 1], physicsClientId=a._cid))
    assert states[0] == states[1] and states[0][0][0] != ArmConfig().start_joint[0]


def test_the_reproduce_record_carries_the_floor_fields(tmp_path):
    from sarl_lib.runs import provenance

    started = time.time() - 2.0
    runlog.write_start(tmp_path / "logs" / "rollouts.jsonl", floor_per_rollout_s=0.004, workers=2)
    runlog.count_rollouts(300, path=tmp_path / "logs" / "rollouts.jsonl")
    rec = provenance.record_reproduce(started, "tiny", report=tmp_path)
    assert rec["rollouts_simulated"] == 300 and rec["workers"] == 2 and rec["floor_s"] == pytest.approx(0.6)
    assert rec["floor_ratio"] == pytest.approx(rec["wall_time_s"] / 0.6, abs=1e-3)
    assert (
        json.loads((tmp_path / "logs" / "reproduce.jsonl").read_text())["floor_ratio"] == rec["floor_ratio"]
    )
