"""The numbers of chapter 3's "What this run shows".

For ``notebooks/ch3_reward_learning.ipynb``: how the hand-coded return of exploration rollouts relates to
their segment features (thesis 3-2-2, 3-2-3, 3-4-1, 5-1-2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sarl_lib import features, tasks
from sarl_lib.report.model_inputs import correlations, linear_r2


@dataclass(frozen=True)
class FeatureFindings:
    """What the rollouts' features say about their return (distances and means in metres).

    ``min_distance``, ``max_distance``: the rollouts' viapoint distances; ``top_feature`` (name, of
    :func:`sarl_lib.features.feature_names`), ``top_r``, ``top_segment`` (1-based): the feature with the
    largest absolute Pearson correlation with the return; ``viapoint_segment`` (1-based) the segment of the
    viapoint sample; ``r_mean_x`` the correlation of that segment's mean x; ``r_mean_y_min`` the lowest
    correlation of a mean-y feature; ``linear_r2`` the R² of the least-squares linear fit (3-2-2);
    ``below`` the fraction of rollouts below the viapoint at its sample; ``best_mean_x_min/max`` the range of
    the viapoint segment's mean x over the best tenth of the returns (at or above the 0.9 quantile),
    ``mean_x_min/max`` over all rollouts; ``viapoint_x`` the viapoint's x."""

    min_distance: float
    max_distance: float
    top_feature: str
    top_r: float
    top_segment: int
    viapoint_segment: int
    r_mean_x: float
    r_mean_y_min: float
    linear_r2: float
    below: float
    best_mean_x_min: float
    best_mean_x_max: float
    mean_x_min: float
    mean_x_max: float
    viapoint_x: float


def feature_findings(trajs: np.ndarray, returns: np.ndarray) -> FeatureFindings:
    """How the hand-coded return of rollouts relates to their features.

    :class:`FeatureFindings` of rollouts ``trajs (n, 800, 2)`` and their hand-coded returns ``returns
    (n,)`` (means-only segment features, :func:`sarl_lib.features.segment_features`)."""
    trajs, returns = np.asarray(trajs, float), np.asarray(returns, float)
    corr = correlations(trajs, returns)
    finite = {k: v for k, v in corr.items() if np.isfinite(v)}
    top = max(finite, key=lambda k: abs(finite[k]))  # the first of equal ones, in feature order
    via_seg = tasks.segment_of(tasks.VIAPOINT_SAMPLE) + 1
    d = np.asarray(tasks.viapoint_distance(trajs), float)
    mx = features.segment_features(trajs, variance=False)[:, via_seg - 1, 0]
    best = returns >= np.quantile(returns, 0.9)
    return FeatureFindings(
        min_distance=float(d.min()),
        max_distance=float(d.max()),
        top_feature=top,
        top_r=corr[top],
        top_segment=int(top.rsplit("_", 1)[1]),
        viapoint_segment=via_seg,
        r_mean_x=corr[f"mean_x_{via_seg}"],
        r_mean_y_min=float(np.nanmin([v for k, v in corr.items() if k.startswith("mean_y")])),
        linear_r2=linear_r2(trajs, returns),
        below=float(np.mean(trajs[:, tasks.VIAPOINT_SAMPLE - 1, 1] < tasks.VIAPOINT[1])),
        best_mean_x_min=float(mx[best].min()),
        best_mean_x_max=float(mx[best].max()),
        mean_x_min=float(mx.min()),
        mean_x_max=float(mx.max()),
        viapoint_x=tasks.VIAPOINT[0],
    )
