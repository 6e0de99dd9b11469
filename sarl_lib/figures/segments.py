"""Time segments of rollouts and their features (thesis 3-2, 5-1), drawn.

* :func:`segment_bounds`, :func:`draw_segment_borders` -- the segments' time spans, and their borders and
  names in the time panels (also the rating window's);
* :func:`segmentation_figure` -- equidistant time segments and their features (thesis Fig. 5-1, 5-1-2);
* :func:`return_vs_features_figure` -- the hand-coded return against each segment feature (thesis 3-2).

Time axis as :mod:`sarl_lib.figures.trajectories`: sample k is drawn at t_k = k dt.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from sarl_lib import features, tasks
from sarl_lib.figures import style, trajectories
from sarl_lib.figures.style import SEGMENT_COLOURS


def segment_bounds(dt: float = tasks.DT) -> list[tuple[float, float]]:
    """``[(t_first, t_last)]`` of the segments of :data:`sarl_lib.tasks.SEGMENTS`, in seconds.

    A segment spans from the time before its first sample to its last sample, so the four segments of
    200 samples tile [0, 8] s with boundaries at 2, 4 and 6 s (facts §6.1).
    """
    return [((first - 1) * dt, last * dt) for first, last in tasks.SEGMENTS]


def draw_segment_borders(
    axes, *, names: Sequence[str] | None = None, shade: bool = False, border: dict | None = None, **text
) -> None:
    """Segment borders and names in the time panels ``axes``.

    ``names`` default to "segment 1" ... "segment 4"; ``shade`` tints each span in its segment colour;
    ``border`` styles the borders (default :data:`style.SEGMENT_BORDER`), ``text`` the names (default: small
    font).
    """
    bounds = segment_bounds()
    names = names or [f"segment {s + 1}" for s in range(len(bounds))]
    text = {"fontsize": "small", **text}
    for ax in axes:
        for t0, _ in bounds[1:]:
            ax.axvline(t0, **(border or style.SEGMENT_BORDER))
        for s, (t0, t1) in enumerate(bounds):
            if shade:
                ax.axvspan(t0, t1, color=SEGMENT_COLOURS[s], alpha=0.06, lw=0)
            ax.text(
                0.5 * (t0 + t1),
                1.0,
                names[s],
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="bottom",
                **text,
            )


def segmentation_figure(
    trajs: np.ndarray,
    *,
    labels: Sequence[str] | None = None,
    variance: bool = False,
    title: str | None = None,
):
    """Equidistant time segmentation and the segment features.

    Thesis Fig. 5-1 and Section 5-1-2.

    Panels x-t, y-t and x-y. Segment boundaries are dashed vertical lines in the time panels, and each
    segment's mean x (mean y) is a horizontal bar over its time span; in the x-y panel the path is coloured
    by segment and each segment's (mean x, mean y) is a marker, i.e. the inputs of the segment GPs.
    With ``variance`` the bars get a ± one sample-std band (the optional variance features).

    Parameters
    ----------
    trajs : ndarray (800, 2) or (n, 800, 2)
    labels : one label per trajectory (legend), optional
    """
    trajs = np.asarray(trajs, float)
    trajs = trajs[None] if trajs.ndim == 2 else trajs
    feats = features.segment_features(trajs, variance=True)  # (n, 4, 4): mean x, mean y, var x, var y
    t = trajectories.time_axis(trajs.shape[1])
    fig, axes = trajectories.three_panels()
    draw_segment_borders(axes[:2], shade=True)
    for i, traj in enumerate(trajs):
        line = dict(color="0.25", lw=1.2, alpha=0.9)
        axes[0].plot(t, traj[:, 0], label=labels[i] if labels is not None else None, **line)
        axes[1].plot(t, traj[:, 1], **line)
        _draw_segment_features(axes, traj, feats[i], first=i == 0, variance=variance)
    trajectories.draw_task(axes, "viapoint")
    axes[2].set_aspect("equal", adjustable="datalim")
    trajectories.merged_legend(axes)
    if title:
        fig.suptitle(title)
    return fig


def _draw_segment_features(axes, traj: np.ndarray, feats: np.ndarray, *, first: bool, variance: bool) -> None:
    """One trajectory's segments and features in :func:`segmentation_figure`.

    Its x-y path coloured by segment, the mean bars (± std with ``variance``) over each span and the (mean x,
    mean y) markers; ``first`` labels them.
    """
    bounds = segment_bounds()
    for s, (first_sample, last_sample) in enumerate(tasks.SEGMENTS):
        seg = slice(first_sample - 1, last_sample)
        colour = SEGMENT_COLOURS[s]
        axes[2].plot(
            traj[seg, 0], traj[seg, 1], color=colour, lw=1.5, label=f"segment {s + 1}" if first else None
        )
        for d in (0, 1):
            mean, sd = feats[s, d], np.sqrt(feats[s, 2 + d])
            t0, t1 = bounds[s]
            axes[d].hlines(
                mean,
                t0,
                t1,
                color=colour,
                lw=2.5,
                label="segment mean" if first and (s, d) == (0, 0) else None,
            )
            if variance:
                axes[d].fill_between([t0, t1], mean - sd, mean + sd, color=colour, alpha=0.2, lw=0)
        axes[2].plot(
            feats[s, 0],
            feats[s, 1],
            marker="o",
            ms=7,
            mec="k",
            color=colour,
            linestyle="none",
            label="(mean x, mean y)" if first and s == 0 else None,
        )


def return_vs_features_figure(
    trajs: np.ndarray,
    returns: np.ndarray,
    *,
    variance: bool = False,
    ylabel: str = "hand-coded return R_true",
    title: str | None = None,
):
    """The hand-coded return of each rollout against each segment feature.

    Thesis 3-2, 5-1-2.

    One panel per feature kind (rows: mean x, mean y[, var x, var y]) and segment (columns), with the
    Pearson correlation in the panel title. The feature-based reward model has to learn this relation.

    Parameters
    ----------
    trajs : ndarray (n, 800, 2);  returns : ndarray (n,)
    """
    feats = features.segment_features(np.asarray(trajs, float), variance)  # (n, 4, F)
    returns = np.asarray(returns, float)
    kinds = ("mean x", "mean y", "var x", "var y")[: feats.shape[-1]]
    fig, axes = style.subplots(
        len(kinds), tasks.N_SEGMENTS, height=2.6 * len(kinds), sharey=True, squeeze=False
    )
    for f, kind in enumerate(kinds):
        for s in range(tasks.N_SEGMENTS):
            ax, x = axes[f, s], feats[:, s, f]
            ax.scatter(x, returns, s=14, color=SEGMENT_COLOURS[s], edgecolor="k", lw=0.3)
            r = np.corrcoef(x, returns)[0, 1] if np.std(x) > 0 and np.std(returns) > 0 else float("nan")
            ax.set_title(f"segment {s + 1}: r = {r:+.2f}")
            ax.set_xlabel(f"{kind} of segment {s + 1} [m{'^2' if kind.startswith('var') else ''}]")
            ax.grid(alpha=0.3)
        axes[f, 0].set_ylabel(ylabel)
    if title:
        fig.suptitle(title)
    return fig
