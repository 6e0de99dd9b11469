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

import functools
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from sarl_lib import config, paths, thesis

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
    "TaskSpec",
    "TaskFileError",
    "load_task",
    "spec_return",
    "spec_segment_returns",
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
    #: A task file of ``params/tasks/`` (its stem) whose viapoints, plane, segments and weights give the
    #: return instead of the thesis's constants (:func:`load_task`); "" (the default): the thesis's ``task``.
    #: ``task`` then only names how the task is drawn and asked about.
    spec: str = config.added("")

    def __post_init__(self) -> None:
        config.check_literals(self)
        if not isinstance(self.spec, str):
            raise ValueError(f"TaskConfig.spec must be a task file name (str); got {self.spec!r}")
        if self.spec and load_task(self.spec).segments != SEGMENTS:  # a bad file fails here, naming the key
            raise ValueError(
                f"TaskConfig.spec: task {self.spec!r} has segments {load_task(self.spec).segments}; the "
                f"learners' segment features use the thesis's four, {SEGMENTS}"
            )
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

    With ``task.spec`` set, :func:`spec_segment_returns` of that task file.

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
    if task.spec:
        return spec_segment_returns(traj, load_task(task.spec))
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

    With ``task.spec`` set, :func:`spec_return` of that task file.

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
    if task.spec:
        return spec_return(traj, load_task(task.spec))
    d2 = np.asarray(viapoint_distance(traj)) ** 2
    if task.task == "viapoint":
        return _scalar(-d2)
    penalty = np.where(np.asarray(max_reach(traj)) > task.singularity_radius, task.singularity_penalty, 0.0)
    return _scalar(-penalty - task.w_plane * np.asarray(viaplane_sse(traj)) - task.w_point * d2)


# -- tasks as data: params/tasks/<name>.yaml ---------------------------------------------------------------
#: The folder of task files (data, not runs: mk/reproduce.mk and sarl_lib.runs.params skip it).
TASKS_DIR = paths.PARAMS / "tasks"
_TASK_KEYS = ("title", "viapoints", "plane", "segments", "weights", "singularity")
_NAME = re.compile(r"[a-z][a-z0-9_]*")


class TaskFileError(thesis.DataFileError):
    """A task file that is missing or malformed; the message names the file, the key and the value."""


@dataclass(frozen=True)
class TaskSpec:
    """A task as data (one file of ``params/tasks/``; :func:`load_task` explains the layout).

    Samples are 1-based and inclusive, as in :data:`VIAPOINT_SAMPLE`, :data:`PLANE_SAMPLES` and
    :data:`SEGMENTS`; positions in metres.

    Attributes
    ----------
    name : the file's stem.  title : one line saying what the task asks.
    viapoints : ``((x, y, sample), ...)``, at least one.
    plane : ``(x, first, last)``: the tool's x should be ``x`` over samples first..last; None for no plane.
    segments : ``((first, last), ...)``, consecutive, covering 1..:data:`N_SAMPLES`.
    w_point, w_plane : weights of the squared viapoint distances and of the plane SSE.
    singularity_penalty, singularity_radius : the penalty (0 for none) when the tool reaches beyond the
        radius.
    """

    name: str
    title: str
    viapoints: tuple[tuple[float, float, int], ...]
    plane: tuple[float, int, int] | None
    segments: tuple[tuple[int, int], ...]
    w_point: float
    w_plane: float
    singularity_penalty: float
    singularity_radius: float

    def segment_of(self, sample: int) -> int:
        """0-based index of the segment holding 1-based ``sample``."""
        return next(s for s, (first, last) in enumerate(self.segments) if first <= sample <= last)


def _bad(where: str, key: str, what: str, value: Any) -> TaskFileError:
    return TaskFileError(f"{where}: {key}: {what}, got {value!r}")


def _number(where: str, key: str, value: Any, low: float = -np.inf, *, positive: bool = False) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value)
    if not ok or value < low or (positive and value <= 0):
        bound = "> 0" if positive else (f">= {low:g}" if np.isfinite(low) else "finite")
        raise _bad(where, key, f"must be a number {bound}", value)
    return float(value)


def _sample(where: str, key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= N_SAMPLES:
        raise _bad(where, key, f"must be a whole sample number in 1..{N_SAMPLES}", value)
    return value


def _block(where: str, key: str, value: Any, keys: tuple[str, ...]) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise _bad(where, key, f"must be a mapping with keys {', '.join(keys)}", value)
    unknown, missing = sorted(set(map(str, value)) - set(keys)), [k for k in keys if k not in value]
    if unknown or missing:
        what = f"unknown key {unknown[0]!r}" if unknown else f"missing key {missing[0]!r}"
        raise _bad(where, key, f"{what} (keys: {', '.join(keys)})", value)
    return value


def _segments(where: str, value: Any) -> tuple[tuple[int, int], ...]:
    if not isinstance(value, list) or not value:
        raise _bad(where, "segments", "must be a list of [first, last] sample pairs", value)
    out, expected = [], 1
    for i, pair in enumerate(value):
        key = f"segments[{i}]"
        if not isinstance(pair, list) or len(pair) != 2:
            raise _bad(where, key, "must be a [first, last] pair", pair)
        first, last = (_sample(where, key, v) for v in pair)
        if first != expected or last < first:
            raise _bad(
                where,
                key,
                f"must start at sample {expected} (after the previous one) and not end before",
                pair,
            )
        out.append((first, last))
        expected = last + 1
    if expected != N_SAMPLES + 1:
        raise _bad(
            where, "segments", f"must cover samples 1..{N_SAMPLES}; the last ends at {expected - 1}", value
        )
    return tuple(out)


@functools.lru_cache(maxsize=None)
def load_task(name_or_path: str | Path) -> TaskSpec:
    """The task of ``params/tasks/<name>.yaml`` (or of a path), validated.

    The file (read by :func:`sarl_lib.thesis.load_yaml`: strict YAML, plain decimals)::

        title: pass v = (0.3, 0.6) m at t = 3 s
        viapoints:                       # one or more; sample 1-based
          - {x: 0.3, y: 0.6, sample: 300}
        plane: null                      # or {x: 0.5, first: 601, last: 800}
        segments: [[1, 200], [201, 400], [401, 600], [601, 800]]
        weights: {point: 1.0, plane: 1.0}
        singularity: null                # or {penalty: 10.0, radius: 0.9}

    Every key is required (``null`` for no plane / no penalty). Raises :class:`TaskFileError` naming the file,
    the key and the bad value (an unknown key, a sample off 1..800, segments that leave a gap, ...).
    """
    path = Path(name_or_path)
    if path.suffix != ".yaml":
        if not _NAME.fullmatch(str(name_or_path)):
            raise TaskFileError(f"task name must be lower-case letters, digits and _; got {name_or_path!r}")
        path = TASKS_DIR / f"{name_or_path}.yaml"
    where = paths.relative(path)
    data = _block(where, "task file", thesis.load_yaml(path), _TASK_KEYS)
    if not isinstance(data["title"], str) or not data["title"].strip():
        raise _bad(where, "title", "must be a non-empty line of text", data["title"])
    if not isinstance(data["viapoints"], list) or not data["viapoints"]:
        raise _bad(where, "viapoints", "must be a list of one or more {x, y, sample}", data["viapoints"])
    viapoints = []
    for i, v in enumerate(data["viapoints"]):
        v = _block(where, f"viapoints[{i}]", v, ("x", "y", "sample"))
        key = f"viapoints[{i}]"
        viapoints.append(
            (
                _number(where, f"{key}.x", v["x"]),
                _number(where, f"{key}.y", v["y"]),
                _sample(where, f"{key}.sample", v["sample"]),
            )
        )
    plane = None
    if data["plane"] is not None:
        pl = _block(where, "plane", data["plane"], ("x", "first", "last"))
        first, last = _sample(where, "plane.first", pl["first"]), _sample(where, "plane.last", pl["last"])
        if last < first:
            raise _bad(where, "plane.last", f"must not be before plane.first = {first}", last)
        plane = (_number(where, "plane.x", pl["x"]), first, last)
    w = _block(where, "weights", data["weights"], ("point", "plane"))
    penalty, radius = 0.0, 0.9
    if data["singularity"] is not None:
        sg = _block(where, "singularity", data["singularity"], ("penalty", "radius"))
        penalty = _number(where, "singularity.penalty", sg["penalty"], 0.0)
        radius = _number(where, "singularity.radius", sg["radius"], positive=True)
    return TaskSpec(
        name=path.stem,
        title=data["title"].strip(),
        viapoints=tuple(viapoints),
        plane=plane,
        segments=_segments(where, data["segments"]),
        w_point=_number(where, "weights.point", w["point"], 0.0),
        w_plane=_number(where, "weights.plane", w["plane"], 0.0),
        singularity_penalty=penalty,
        singularity_radius=radius,
    )


def _spec_terms(traj: np.ndarray, spec: TaskSpec):
    """Per-viapoint squared distances ``(k, ...)`` and the plane SSE (or None) of ``traj``."""
    # as viapoint_distance(...) ** 2, so the thesis's tasks give their returns bit for bit
    d2 = [
        np.linalg.norm(traj[..., s - 1, :] - np.asarray((x, y)), axis=-1) ** 2 for x, y, s in spec.viapoints
    ]
    if spec.plane is None:
        return d2, None
    x, first, last = spec.plane
    return d2, np.sum((traj[..., first - 1 : last, 0] - x) ** 2, axis=-1)


def spec_return(traj: np.ndarray, spec: TaskSpec):
    """Noise-free return of a task file, the single-trajectory expert's (as :func:`true_return`).

    ``-penalty [max_k ||p_k|| > radius] - w_plane SSE - w_point sum_v ||p_{s_v} - v||^2`` (facts §2.3 for the
    thesis's tasks). Shapes as :func:`true_return`.
    """
    traj = _trajs(traj)
    d2, sse = _spec_terms(traj, spec)
    out = -np.where(np.asarray(max_reach(traj)) > spec.singularity_radius, spec.singularity_penalty, 0.0)
    if sse is not None:
        out = out - spec.w_plane * sse
    for term in d2:
        out = out - spec.w_point * term
    return _scalar(out)


def spec_segment_returns(traj: np.ndarray, spec: TaskSpec) -> np.ndarray:
    """Noise-free per-segment returns of a task file, the multi-segment expert's (as
    :func:`true_segment_returns`): the penalty per segment that comes too close, each viapoint's term in the
    segment holding its sample, the plane term in the segment holding its first sample.

    Returns ``(n_segments,)`` or ``(n, n_segments)``.
    """
    traj = _trajs(traj)
    d2, sse = _spec_terms(traj, spec)
    out = np.zeros(traj.shape[:-2] + (len(spec.segments),))
    for s, (first, last) in enumerate(spec.segments if spec.singularity_penalty else ()):
        reach = np.max(np.linalg.norm(traj[..., first - 1 : last, :], axis=-1), axis=-1)
        out[..., s] = np.where(reach > spec.singularity_radius, -spec.singularity_penalty, 0.0)
    for (_, _, sample), term in zip(spec.viapoints, d2):
        out[..., spec.segment_of(sample)] -= spec.w_point * term
    if sse is not None:
        out[..., spec.segment_of(spec.plane[1])] -= spec.w_plane * sse
    return out
