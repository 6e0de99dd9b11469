"""Time-segment features of the reward models (thesis 5-1; facts §6.1-6.2).

A trajectory of 800 samples is cut into 4 equal time segments of 200 samples (thesis 5-1-1, Fig. 5-1). Per
segment the features are the mean tool x and mean tool y and, optionally, the sample variances of x and y
with N - 1 normalisation (MATLAB ``var``), thesis 5-1-2.

The multi-GP model (thesis 5-2) gives segment s's GP the row ``segment_features(...)[..., s, :]``; the
single-GP model (thesis 5-1-2, Fig. 5-2) concatenates all segments feature-major with
:func:`single_gp_inputs`, as the original (facts §6.2).
"""

from __future__ import annotations

import numpy as np

from sarl_lib.tasks import N_SEGMENTS

__all__ = ["segment_features", "single_gp_inputs", "feature_names"]


def segment_features(traj: np.ndarray, variance: bool) -> np.ndarray:
    """Per-segment features of one trajectory or of a batch (thesis 5-1-2).

    Parameters
    ----------
    traj : ndarray of shape (..., n_samples, 2)
        Tool (x, y); ``n_samples`` (800) must be a multiple of 4. Segment s holds samples
        ``s*n/4 + 1 .. (s+1)*n/4`` (1-based).
    variance : bool
        Add the sample variances of x and y (N - 1 normalisation).

    Returns
    -------
    ndarray of shape (..., 4, F)
        F = 2: [mean x, mean y]; F = 4: [mean x, mean y, var x, var y].
    """
    traj = np.asarray(traj, dtype=float)
    if traj.ndim < 2 or traj.shape[-1] != 2 or traj.shape[-2] % N_SEGMENTS or traj.shape[-2] < 2 * N_SEGMENTS:
        raise ValueError(
            f"traj must have shape (..., n_samples, 2) with n_samples a multiple of {N_SEGMENTS} and >= "
            f"{2 * N_SEGMENTS}, got {traj.shape}"
        )
    blocks = traj.reshape(traj.shape[:-2] + (N_SEGMENTS, traj.shape[-2] // N_SEGMENTS, 2))
    parts = [blocks.mean(axis=-2)]
    if variance:
        parts.append(blocks.var(axis=-2, ddof=1))
    return np.concatenate(parts, axis=-1)


def single_gp_inputs(seg_feats: np.ndarray) -> np.ndarray:
    """Single-GP input vector, grouped feature-major (facts §6.2).

    Parameters
    ----------
    seg_feats : ndarray of shape (..., 4, F)
        Output of :func:`segment_features`.

    Returns
    -------
    ndarray of shape (..., 4F)
        ``[mx_1..mx_4, my_1..my_4]`` (F = 2, 8-D) or followed by ``[vx_1..vx_4, vy_1..vy_4]`` (F = 4, 16-D).
    """
    seg_feats = np.asarray(seg_feats, dtype=float)
    if seg_feats.ndim < 2 or seg_feats.shape[-2] != N_SEGMENTS:
        raise ValueError(f"seg_feats must have shape (..., {N_SEGMENTS}, F), got {seg_feats.shape}")
    f = seg_feats.shape[-1]
    return np.swapaxes(seg_feats, -1, -2).reshape(seg_feats.shape[:-2] + (N_SEGMENTS * f,))


def feature_names(variance: bool) -> tuple[str, ...]:
    """Names of the :func:`single_gp_inputs` entries, 1-based segments.

    E.g. ``("mean_x_1", ..., "var_y_4")``.
    """
    kinds = ("mean_x", "mean_y") + (("var_x", "var_y") if variance else ())
    return tuple(f"{kind}_{s + 1}" for kind in kinds for s in range(N_SEGMENTS))
