"""What every simulated arm shares: the rollout record and run API.

The run API is built around one closed loop. A rollout takes the Cartesian tool reference of the DMP policy,
``ndarray (800, 2)``, turns it into a joint reference by inverse kinematics (facts §1.6), tracks it with the
computed-torque controller (facts §1.5) and returns the tool positions, ``ndarray (800, 2)``; sample i is the
state after control period i (facts §1.4), the initial state is not stored.  A plant implements only the
closed loop (:meth:`Plant._simulate`); IK, differences and forward kinematics run here, vectorised over a
whole batch.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from sarl_lib.sim.kinematics import forward_kinematics, joint_reference

#: Columns of the per-period record a closed loop returns, flat: q1, q2, qd1, qd2, u1, u2 per period.
N_RECORD = 6


@dataclasses.dataclass(frozen=True)
class ArmRollout:
    """Everything of one rollout, each field ndarray (n_samples, 2).

    Row i is the state after control period i (facts §1.4), except ``torque`` (the controller output
    applied during period i) and ``joint_ref`` (IK reference r_i).
    """

    q: np.ndarray
    qd: np.ndarray
    torque: np.ndarray
    tool: np.ndarray
    joint_ref: np.ndarray


class Plant:
    """The run API every arm shares around its one closed loop.

    A subclass sets ``cfg`` (an :class:`~sarl_lib.sim.config.ArmConfig`) and implements
    ``_simulate(columns) -> list``: one closed loop from the start state, given the joint reference as six
    lists of floats (r1, r2, rd1, rd2, rdd1, rdd2; one entry per control period), returning the flat list
    (q1, q2, qd1, qd2, u1, u2) per period (:data:`N_RECORD` floats each)."""

    cfg = None

    def run(self, ref_tool):
        """Tool trajectory of one rollout.

        ndarray (n_samples, 2) tool reference -> (n_samples, 2) tool positions.
        """
        ref_tool = np.asarray(ref_tool, dtype=float)
        if ref_tool.ndim != 2:
            raise ValueError(f"ref_tool must have shape ({self.cfg.n_samples}, 2), got {ref_tool.shape}")
        return self.run_batch(ref_tool[None])[0]

    def run_batch(self, refs):
        """Tool trajectories of a batch of references.

        ndarray (n, n_samples, 2) -> (n, n_samples, 2); each rollout is bit for bit what :meth:`run`
        gives it alone.
        """
        refs = np.asarray(refs, dtype=float)
        if refs.ndim != 3:
            raise ValueError(f"refs must have shape (n, {self.cfg.n_samples}, 2), got {refs.shape}")
        q_ref, qd_ref, qdd_ref = joint_reference(refs, self.cfg)
        record = self._records(q_ref, qd_ref, qdd_ref)
        return forward_kinematics(record[..., 0:2], lengths=self.cfg.lengths)

    def run_full(self, ref_tool):
        """One rollout with its joint states and torques.

        From the start state; returns an :class:`ArmRollout`.
        """
        q_ref, qd_ref, qdd_ref = joint_reference(ref_tool, self.cfg)
        if q_ref.ndim != 2:
            raise ValueError(f"ref_tool must have shape ({self.cfg.n_samples}, 2), got {q_ref.shape}")
        record = self._records(q_ref[None], qd_ref[None], qdd_ref[None])[0]
        q = record[:, 0:2]
        return ArmRollout(
            q=q,
            qd=record[:, 2:4],
            torque=record[:, 4:6],
            tool=forward_kinematics(q, lengths=self.cfg.lengths),
            joint_ref=q_ref,
        )

    def _records(self, q_ref, qd_ref, qdd_ref):
        """Closed loops of a batch of joint references.

        Each reference array is (n, n_samples, 2); returns ndarray (n, n_samples, N_RECORD) of
        (q1, q2, qd1, qd2, u1, u2) per period.
        """
        n, n_samples = q_ref.shape[:2]
        columns = np.concatenate([q_ref, qd_ref, qdd_ref], axis=-1).transpose(0, 2, 1).tolist()
        count = n_samples * N_RECORD
        out = np.empty((n, count))
        for i, cols in enumerate(columns):  # fromiter with a count: the cheapest float list -> array
            out[i] = np.fromiter(self._simulate(cols), float, count)
        self._simulated(n)
        return out.reshape(n, n_samples, N_RECORD)

    def _simulated(self, n):
        """Hook called after ``n`` closed loops ran (the pybullet arm counts them)."""

    def _simulate(self, columns):
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    def close(self):
        """Release resources (nothing for the analytic arm)."""

    def __reduce__(self):
        return type(self), (self.cfg,)
