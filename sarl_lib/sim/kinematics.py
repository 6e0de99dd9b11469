"""Kinematics of the planar two-link arm: FK, Jacobian, IK, joint reference.

Forward kinematics, the Jacobian, the two inverse kinematics of facts §1.6 and the joint reference a
rollout tracks (thesis Fig. 1-4: tool reference -> IK -> joint reference). Angles in radians, lengths in
metres; q1 is measured from +x, q2 relative to link 1.
"""

from __future__ import annotations

import math

import numpy as np

from sarl_lib.sim.config import LENGTHS

IK_STEP = 1e-3  # facts §1.6: fixed Cartesian step and tolerance of the original IK, metres
IK_MAX_ITER = 100_000  # facts §1.6: the original raises "ik stuck" after this many iterations


class IKStuckError(RuntimeError):
    """The 1 mm Jacobian IK did not converge (facts §1.6).

    It did not reach its tolerance within :data:`IK_MAX_ITER` iterations.
    """


def forward_kinematics(q, *, lengths=LENGTHS):
    """Tool position of joint angles (facts §1.2).

    x = l1 c1 + l2 c12, y = l1 s1 + l2 s12; q: ndarray (..., 2) joint angles [rad] -> ndarray (..., 2) tool
    (x, y) [m].
    """
    q = np.asarray(q, dtype=float)
    q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
    l1, l2 = lengths
    return np.stack([l1 * np.cos(q1) + l2 * np.cos(q12), l1 * np.sin(q1) + l2 * np.sin(q12)], axis=-1)


def jacobian(q, *, lengths=LENGTHS):
    """Tool Jacobian d(x, y)/d(q1, q2).

    ndarray (..., 2) -> ndarray (..., 2, 2), row = tool coordinate.
    """
    q = np.asarray(q, dtype=float)
    q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
    l1, l2 = lengths
    s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q12), np.cos(q12)
    row_x = np.stack([-l1 * s1 - l2 * s12, -l2 * s12], axis=-1)
    row_y = np.stack([l1 * c1 + l2 * c12, l2 * c12], axis=-1)
    return np.stack([row_x, row_y], axis=-2)


def ik_analytic(tool, q_seed, *, lengths=LENGTHS):
    """Exact inverse kinematics on the elbow branch of ``q_seed``, vectorised.

    The branch is the sign of sin q2 of the seed.

    tool: ndarray (..., n, 2); q_seed: (2,) -> ndarray (..., n, 2) joint angles.  Each path (axis -2) is
    unwrapped starting from the seed, so the angles are continuous and near the seed's.  A point out of
    reach is clipped to the workspace boundary (stretched or folded arm pointing at it); the 1 mm IK would
    instead fail there (facts §9.5, item 14).
    """
    tool = np.asarray(tool, dtype=float)
    tool = tool.reshape(-1, 2) if tool.ndim < 2 else tool
    l1, l2 = lengths
    x, y = tool[..., 0], tool[..., 1]
    r2 = x * x + y * y
    outer = np.maximum((l1 + l2) ** 2 - r2, 0.0)
    inner = np.maximum(r2 - (l1 - l2) ** 2, 0.0)
    q2 = 2.0 * np.arctan2(np.sqrt(outer), np.sqrt(inner))  # in [0, pi]; well conditioned near folds
    if math.sin(q_seed[1]) < 0.0:
        q2 = -q2
    q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    seed = np.broadcast_to(np.asarray(q_seed, dtype=float), (*tool.shape[:-2], 1, 2))
    q = np.concatenate([seed, np.stack([q1, q2], axis=-1)], axis=-2)
    if not np.any(np.abs(np.diff(q, axis=-2)) >= np.pi):  # no jump: np.unwrap would add exactly 0.0
        return q[..., 1:, :] + 0.0
    return np.unwrap(q, axis=-2)[..., 1:, :]


def _ik_1mm_point(q1, q2, tx, ty, l1, l2):
    """One sample of the original IK (facts §1.6), in plain floats.

    Returns (q1, q2) whose tool is within 1 mm of (tx, ty).
    """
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


def clip_to_reach(tool, *, lengths=LENGTHS, margin=IK_STEP):
    """Tool points ``(..., 2)`` moved radially into the annulus the arm reaches, ``margin`` inside its edges.

    The 1 mm IK cannot reach a point beyond the stretched or inside the folded arm (it raises
    :class:`IKStuckError`, where the original's run failed, facts §9.5 item 14); clipped first, such a point
    lands where :func:`ik_analytic` puts the arm (pointing at it), and reachable points are unchanged.
    """
    tool = np.asarray(tool, dtype=float)
    l1, l2 = (float(v) for v in lengths)
    r = np.hypot(tool[..., 0], tool[..., 1])[..., None]
    lo, hi = abs(l1 - l2) + margin, l1 + l2 - margin
    scale = np.where(r > hi, hi / np.maximum(r, 1e-300), np.where(r < lo, lo / np.maximum(r, 1e-300), 1.0))
    return tool * scale


def joint_reference(tool_ref, cfg):
    """Joint reference of tool references (facts §1.6).

    j_1 = start joint, j_i = IK(r_i) for i >= 2. Velocity and acceleration are backward differences with a
    zero first row: qd = [0, diff(j)/Ts], qdd = [0, diff(qd)/Ts]. tool_ref: ndarray (n_samples, 2), or (n,
    n_samples, 2) for a batch -> (q, qd, qdd), each of the same shape.  A batch gives each path exactly what
    it gets alone.
    """
    tool_ref = check_reference(tool_ref, cfg)
    start = np.asarray(cfg.start_joint, dtype=float)
    if cfg.ik == "analytic":
        solved = ik_analytic(tool_ref[..., 1:, :], start, lengths=cfg.lengths)
    else:  # "jacobian_1mm", or "jacobian_1mm_clipped": out-of-reach points first clipped (clip_to_reach)
        if cfg.ik == "jacobian_1mm_clipped":
            tool_ref = clip_to_reach(tool_ref, lengths=cfg.lengths)
        solved = np.stack(
            [
                ik_jacobian_1mm(r[1:], start, lengths=cfg.lengths)
                for r in tool_ref.reshape(-1, cfg.n_samples, 2)
            ]
        ).reshape(*tool_ref.shape[:-2], -1, 2)
    first = np.broadcast_to(start, (*tool_ref.shape[:-2], 1, 2))
    q = np.concatenate([first, solved], axis=-2)
    zero = np.zeros_like(first)
    qd = np.concatenate([zero, np.diff(q, axis=-2) / cfg.dt], axis=-2)
    qdd = np.concatenate([zero, np.diff(qd, axis=-2) / cfg.dt], axis=-2)
    return q, qd, qdd


def check_reference(tool_ref, cfg):
    """``tool_ref`` as a checked finite float array.

    Shape (n_samples, 2) or (n, n_samples, 2); ValueError otherwise.
    """
    tool_ref = np.asarray(tool_ref, dtype=float)
    if tool_ref.ndim not in (2, 3) or tool_ref.shape[-2:] != (cfg.n_samples, 2):
        raise ValueError(
            f"tool reference must have shape ({cfg.n_samples}, 2) or (n, {cfg.n_samples}, 2), "
            f"got {tool_ref.shape}"
        )
    if not np.all(np.isfinite(tool_ref)):
        raise ValueError("tool reference contains NaN or inf")
    return tool_ref
