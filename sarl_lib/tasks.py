"""The thesis's two tasks and their hand-coded ("true") returns.

Thesis Sections 1-1 and 6-1-1; facts §2.

* ``"viapoint"``: pass v = (0.3, 0.6) m at sample 300 (t = 3 s).
* ``"viapoint_viaplane"``: the viapoint plus the viaplane x = 0.5 m over samples 601..800, and a penalty when
  the tool comes near the arm's stretched-out singularity (``max ||p_k|| > 0.9`` m, links 0.5 + 0.5 m).

Squared viapoint distance. Thesis 6-1-1 writes the viapoint term as the plain Euclidean distance
``-||x_t - x_v||``; the original code's experts use the *squared* distance ``-||p_300 - v||^2`` (facts §2.3),
and that code produced the thesis's numbers (the initial true return -0.0577764 of the original figures is
-||p_300 - v||^2 for the tool at p_300 = (0.34454, 0.36380), facts §10.1). This module follows the code.
:func:`viapoint_distance` is the plain distance, which the thesis's result tables report (facts §7.2).

Singularity penalty. The original's single-GP X expert applies it once over the whole trajectory, its
multi-segment expert once per segment that comes too close (facts §2.3). So :func:`true_return` uses the
whole-trajectory penalty and :func:`true_segment_returns` the per-segment one: their sum equals
:func:`true_return` unless more than one segment is penalised. The ``"viapoint"`` task has no penalty
(``VPSingleSegmentExpert``/``VPMultiSegmentExpert``).

Samples are 1-based in the constants, as in the thesis and the original; sample k is Python index k - 1.
All functions accept a trajectory ``(800, 2)`` or a batch ``(n, 800, 2)`` and return a scalar or ``(n,)``
(``(4,)`` or ``(n, 4)`` for the segment returns).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from sarl_lib import config

__all__ = [
    "VIAPOINT",
    "VIAPOINT_SAMPLE",
    "PLANE_X",
    "PLANE_SAMPLES",
    "N_SAMPLES",
    "DT",
    "N_SEGMENTS",
    "SEGMENTS",
    "Task",
    "TaskConfig",
    "segment_of",
    "viapoint_distance",
    "viaplane_sse",
    "max_reach",
    "singular",
    "true_segment_returns",
    "true_return",
]

#: Viapoint (x, y) in metres (facts §2.1).
VIAPOINT = (0.3, 0.6)
#: 1-based sample at which the viapoint is to be passed (t = 3 s).
VIAPOINT_SAMPLE = 300
#: Viaplane level: tool x = 0.5 m (facts §2.2).
PLANE_X = 0.5
#: First and last 1-based sample of the viaplane, inclusive (the expert's 601..800, not the summary's
#: 600..800).
PLANE_SAMPLES = (601, 800)
#: Samples per trajectory (8 s at the sample time DT).
N_SAMPLES = 800
#: Sample time in seconds: sample k (1-based) is the state at t_k = k DT.
DT = 0.01
#: Number of equidistant time segments (thesis 5-1-1; facts §6.1).
N_SEGMENTS = 4
#: The four time segments as 1-based inclusive (first, last) samples: floor(800/4) = 200 each (facts §6.1).
SEGMENTS = tuple(
    (s * (N_SAMPLES // N_SEGMENTS) + 1, (s + 1) * (N_SAMPLES // N_SEGMENTS)) for s in range(N_SEGMENTS)
)

Task = Literal["viapoint", "viapoint_viaplane"]


@dataclass(frozen=True, kw_only=True)
class TaskConfig:
    """A task and the weights of its return (facts §2.3).

    Attributes
    ----------
    task : "viapoint" or "viapoint_viaplane"
    w_point : float
        Weight of the squared viapoint distance (1 at the original's HEAD).
    w_plane : float
        Weight of the viaplane SSE (1 at HEAD; the original's static advanced baseline used 3, facts §2.4).
    singularity_penalty : float
        Penalty (a positive number, subtracted) when ``max ||p_k|| > singularity_radius``; viaplane task only.
    singularity_radius : float
        Reach threshold in metres (0.9).
    """

    task: Task
    w_point: float = 1.0
    w_plane: float = 1.0
    singularity_penalty: float = 10.0
    singularity_radius: float = 0.9

    def __post_init__(self) -> None:
        config.check_literals(self)
        config.check_real("TaskConfig.w_point", self.w_point, 0.0)
        config.check_real("TaskConfig.w_plane", self.w_plane, 0.0)
        config.check_real("TaskConfig.singularity_penalty", self.singularity_penalty, 0.0)
        config.check_real("TaskConfig.singularity_radius", self.singularity_radius, 0.0, low_open=True)


def _trajs(traj: np.ndarray) -> np.ndarray:
    traj = np.asarray(traj, dtype=float)
    if traj.ndim not in (2, 3) or traj.shape[-2:] != (N_SAMPLES, 2):
        raise ValueError(f"traj must have shape ({N_SAMPLES}, 2) or (n, {N_SAMPLES}, 2), got {traj.shape}")
    return traj


def _scalar(value: np.ndarray):
    return float(value) if np.ndim(value) == 0 else value


def segment_of(sample: int) -> int:
    """0-based index of the segment of :data:`SEGMENTS` that holds 1-based ``sample``."""
    for s, (first, last) in enumerate(SEGMENTS):
        if first <= sample <= last:
            return s
    raise ValueError(f"sample must be in 1..{N_SAMPLES}, got {sample!r}")


def viapoint_distance(traj: np.ndarray):
    """Euclidean distance ``||p_300 - v||`` in metres (thesis 6-1-1; facts §7.2).

    Parameters
    ----------
    traj : ndarray of shape (800, 2) or (n, 800, 2)

    Returns
    -------
    float or ndarray of shape (n,)
    """
    p = _trajs(traj)[..., VIAPOINT_SAMPLE - 1, :]
    return _scalar(np.linalg.norm(p - np.asarray(VIAPOINT), axis=-1))


def viaplane_sse(traj: np.ndarray):
    """Viaplane error ``sum_{k=601}^{800} (x_k - 0.5)^2`` in m^2 (thesis 6-1-1; facts §2.3).

    Parameters
    ----------
    traj : ndarray of shape (800, 2) or (n, 800, 2)

    Returns
    -------
    float or ndarray of shape (n,)
    """
    first, last = PLANE_SAMPLES
    x = _trajs(traj)[..., first - 1 : last, 0]
    return _scalar(np.sum((x - PLANE_X) ** 2, axis=-1))


def max_reach(traj: np.ndarray, segment: int | None = None):
    """Largest distance ``max_k ||p_k||`` of the tool from the base.

    Over the whole trajectory or one segment.

    Parameters
    ----------
    traj : ndarray of shape (800, 2) or (n, 800, 2)
    segment : int, optional
        0-based segment of :data:`SEGMENTS`; None for the whole trajectory.

    Returns
    -------
    float or ndarray of shape (n,)
    """
    traj = _trajs(traj)
    if segment is not None:
        first, last = SEGMENTS[segment]
        traj = traj[..., first - 1 : last, :]
    return _scalar(np.max(np.linalg.norm(traj, axis=-1), axis=-1))


def singular(traj: np.ndarray, radius: float = 0.9):
    """Whether the tool reaches beyond ``radius`` from the base.

    ``max_k ||p_k|| > radius`` at some sample.

    Returns
    -------
    bool or ndarray of bool, shape (n,)
    """
    out = np.asarray(max_reach(traj)) > radius
    return bool(out) if out.ndim == 0 else out


def true_segment_returns(traj: np.ndarray, task: TaskConfig) -> np.ndarray:
    """Noise-free per-segment returns of the original's multi-segment experts (facts §2.3).

    * ``"viapoint"`` (``VPMultiSegmentExpert``): ``R_2 = -||p_300 - v||^2``, the other segments exactly 0.
    * ``"viapoint_viaplane"`` (``VPAdvancedXMultiSegmentExpert``):
      ``R_s = -penalty [max_{k in s} ||p_k|| > radius]``
      ``+ [s = 4] (-w_plane SSE) + [s = 2] (-w_point ||p_300 - v||^2)``.

    The viapoint term goes to the segment that holds sample 300 and the plane term to the one that holds
    samples 601..800 (segments 2 and 4, 1-based; indices 1 and 3).

    Parameters
    ----------
    traj : ndarray of shape (800, 2) or (n, 800, 2)
    task : TaskConfig

    Returns
    -------
    ndarray of shape (4,) or (n, 4)
    """
    traj = _trajs(traj)
    out = np.zeros(traj.shape[:-2] + (len(SEGMENTS),))
    d = np.asarray(viapoint_distance(traj))
    if task.task == "viapoint":
        out[..., segment_of(VIAPOINT_SAMPLE)] = -(d**2)
        return out
    for s in range(len(SEGMENTS)):
        too_far = np.asarray(max_reach(traj, s)) > task.singularity_radius
        out[..., s] = np.where(too_far, -task.singularity_penalty, 0.0)
    out[..., segment_of(VIAPOINT_SAMPLE)] -= task.w_point * d**2
    out[..., segment_of(PLANE_SAMPLES[0])] -= task.w_plane * np.asarray(viaplane_sse(traj))
    return out


def true_return(traj: np.ndarray, task: TaskConfig):
    """Noise-free return of the original's single-trajectory experts (thesis 6-1-1; facts §2.3).

    * ``"viapoint"`` (``VPSingleSegmentExpert``): ``-||p_300 - v||^2``.
    * ``"viapoint_viaplane"`` (``VPAdvancedXSingleSegmentExpert``):
      ``-penalty [max_k ||p_k|| > radius] - w_plane SSE - w_point ||p_300 - v||^2``, the penalty counted once
      over the whole trajectory.

    Parameters
    ----------
    traj : ndarray of shape (800, 2) or (n, 800, 2)
    task : TaskConfig

    Returns
    -------
    float or ndarray of shape (n,)
    """
    d2 = np.asarray(viapoint_distance(traj)) ** 2
    if task.task == "viapoint":
        return _scalar(-d2)
    penalty = np.where(np.asarray(max_reach(traj)) > task.singularity_radius, task.singularity_penalty, 0.0)
    return _scalar(-penalty - task.w_plane * np.asarray(viaplane_sse(traj)) - task.w_point * d2)
