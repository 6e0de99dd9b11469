"""Measures of trials: the chapter-6 numbers of each trial and their means and spreads.

Means and standard deviations over trials use N - 1 in the denominator, as MATLAB's ``std`` (facts §7.2).
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace
from typing import Any, Sequence

import numpy as np

from sarl_lib import tasks


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard deviation with N - 1 (MATLAB ``std``).

    The std of one value is NaN."""
    arr = np.asarray(values, dtype=float)
    return float(arr.mean()), float(arr.std(ddof=1)) if arr.size > 1 else float("nan")


def summarize(results: Sequence[Any]) -> dict[str, float]:
    """Mean ± std over trials of the measures of Tables 6-2 ... 6-7.

    Mean ± std (N - 1) over trials of the measures of thesis Tables 6-2 to 6-7: viapoint distance [m],
    viaplane SSE [m^2], number of expert queries (initial ones included, as the thesis counts them)."""
    out: dict[str, float] = {"n_trials": len(results)}
    for measure in ("viapoint_distance", "viaplane_sse", "n_queries"):
        out[f"{measure}_mean"], out[f"{measure}_std"] = mean_std([getattr(r, measure) for r in results])
    return out


def path_length(traj: np.ndarray) -> float:
    """Length [m] of the polyline through the samples of ``traj (n, 2)``."""
    return float(np.linalg.norm(np.diff(np.asarray(traj, float), axis=0), axis=1).sum())


def shortest_via_length(start: Sequence[float], via: Sequence[float], goal: Sequence[float]) -> float:
    """Length [m] of the straight path start -> viapoint -> goal.

    The shortest path that meets the task."""
    s, v, g = (np.asarray(p, float) for p in (start, via, goal))
    return float(np.linalg.norm(v - s) + np.linalg.norm(g - v))


# -- per-trial measures (chapter 6) --------------------------------------------------------------------------
#: Measures of :func:`trial_measures` that :func:`measures_summary` averages.
MEASURES = (
    "viapoint_distance",
    "viaplane_sse",
    "viaplane_sse_summary",
    "n_queries",
    "n_initial_queries",
    "n_active_queries",
    "n_rollouts",
    "initial_viapoint_distance",
)


def trial_measures(result: Any) -> dict[str, Any]:
    """The chapter-6 measures of one :class:`~sarl_lib.learner.TrialResult` as plain JSON types.

    ``viaplane_sse`` sums samples 601..800 (the expert's), ``viaplane_sse_summary`` 600..800 (the original's
    summary, which the thesis's tables report, facts §7.2); ``n_queries`` includes the initial ones;
    ``active_by_segment`` counts the queries after D_0 per segment (multi GP; None for whole trajectories);
    ``initial_viapoint_distance`` is that of the first validation rollout (theta = 0).
    """
    active = [q for q in result.queries if q.iteration > 0]
    segmented = any(q.segment is not None for q in result.queries)
    first, last = result.history[0], result.history[-1]
    return {
        "seed": int(result.config["seed"]),
        "viapoint_distance": float(result.viapoint_distance),
        "viaplane_sse": float(result.viaplane_sse),
        "viaplane_sse_summary": viaplane_sse_summary(result.final_traj),
        "n_queries": int(result.n_queries),
        "n_initial_queries": int(result.n_initial_queries),
        "n_active_queries": len(active),
        "active_by_segment": [sum(q.segment == s for q in active) for s in range(4)] if segmented else None,
        "n_rollouts": int(result.n_rollouts),
        "initial_viapoint_distance": float(first.viapoint_distance),
        "final_true_return": float(last.true_return),
        "final_model_return": float(last.model_return) if last.model_return is not None else None,
        "final_p300": [float(v) for v in result.final_traj[299]],
    }


def measures_summary(measures: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Mean and std over trials of each of :data:`MEASURES`.

    Mean and std (N - 1; NaN for one trial) over trials of each of :data:`MEASURES`, and ``n_trials``."""
    out: dict[str, float] = {"n_trials": len(measures)}
    for key in MEASURES:
        out[f"{key}_mean"], out[f"{key}_std"] = mean_std([m[key] for m in measures])
    return out


def noiseless_rating(expert: Any, traj: np.ndarray, segment: int | None = None) -> float:
    """The rating an expert gives a trajectory, without its noise.

    The rating ``expert`` (a computer expert or the simulated rater) gives ``traj (800, 2)`` -- whole, or
    only ``segment`` -- without its rating noise: the "expert return" of a validation rollout (thesis
    6-3-2 compares the model's return with it)."""
    quiet = dataclasses.replace(expert, cfg=dataclasses.replace(expert.cfg, sigma=0.0))
    return float(quiet.rate(SimpleNamespace(segment=segment, traj=traj), rng=np.random.default_rng(0)))


def viaplane_sse_summary(traj: np.ndarray) -> float:
    """The original summary's viaplane SSE, samples 600..800 [m^2].

    The original's *summary* viaplane error, sum over samples 600..800 (201 samples) of (x - 0.5)^2 [m^2]
    (facts §7.2, §9.5 item 13); the expert and :func:`sarl_lib.tasks.viaplane_sse` use 601..800."""
    first, last = tasks.PLANE_SAMPLES
    x = np.asarray(traj, float)[..., first - 2 : last, 0]
    return float(np.sum((x - tasks.PLANE_X) ** 2))


def extended_summary(trials: Any) -> dict[str, float]:
    """The summary of some trials, with the original's viaplane SSE.

    :func:`summarize` plus the original's 600..800 viaplane SSE, the initial queries and the rollouts per
    trial (NaN where they differ between trials) of ``trials`` (a :class:`~sarl_lib.runs.trials.Trials`)."""
    out = summarize(trials.results)
    out["viaplane_sse_summary_mean"], out["viaplane_sse_summary_std"] = mean_std(
        [viaplane_sse_summary(r.final_traj) for r in trials.results]
    )
    for key in ("n_initial_queries", "n_rollouts"):
        values = {int(getattr(r, key)) for r in trials.results}
        out[key] = values.pop() if len(values) == 1 else float("nan")
    return out


def band_excursion(traj: np.ndarray, low: float, high: float, *, upto: int, coordinate: int = 1) -> float:
    """How far a path leaves a band of heights [m].

    Largest distance [m] by which ``traj[:upto, coordinate]`` leaves the interval [low, high] (0 if it
    stays inside). With the start and viapoint heights as the interval and ``upto`` the viapoint sample,
    it measures how far a path detours vertically on its way to the viapoint (Fig. 1-1)."""
    y = np.asarray(traj, float)[:upto, coordinate]
    lo, hi = min(low, high), max(low, high)
    return float(max(0.0, (lo - y).max(), (y - hi).max()))
