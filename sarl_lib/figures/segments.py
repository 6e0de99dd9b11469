"""Segments and features of rollouts (thesis 3-2, 5-1): the data the reward models learn from, and their figures.

* :func:`exploration_rollouts` and :func:`rate` -- rollouts drawn and rated as a learner's initial
  demonstrations;
* :func:`segmentation_figure` -- equidistant time segments and their features (thesis Fig. 5-1, 5-1-2);
* :func:`return_vs_features_figure`, :func:`correlations`, :func:`linear_r2` -- the hand-coded return
  against each segment feature (thesis 3-2);
* :func:`input_spread` -- the spread of each GP input (the relevance scale of :mod:`.gp_fit`).

Time axis as :mod:`sarl_lib.figures.trajectories`: sample k is drawn at t_k = k dt.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from sarl_lib import features, pibb, seeding, tasks
from sarl_lib.figures import style
from sarl_lib.figures import trajectories as plotting
from sarl_lib.figures.style import SEGMENT_COLOURS


def exploration_rollouts(cfg, n: int, *, simulate=None) -> np.ndarray:
    """The first ``n`` rollouts ``(n, 800, 2)`` a learner with ``cfg`` draws: theta_0 = 0 plus exploration
    noise of the first update's std, from the exploration stream of ``cfg.seed`` (Alg. 2 line 2). The first
    ``cfg.n_initial`` of them are that learner's initial demonstrations D_0 (the stream is filled in order)."""
    from sarl_lib import learner

    shape = (2, cfg.dmp.n_basis)
    rng = seeding.stream(cfg.seed, "exploration")
    thetas = pibb.sample(np.zeros(int(np.prod(shape))), int(n), pibb.exploration_std(cfg.pibb, 0), rng=rng)
    return (simulate or learner.simulate)(thetas.reshape(int(n), *shape), cfg)


def rate(expert, trajs: np.ndarray, *, rng: np.random.Generator, segment: int | None = None) -> np.ndarray:
    """``expert``'s ratings ``(n,)`` of the whole trajectories (``segment`` None) or of one segment of each
    of ``trajs (n, 800, 2)``, asked in order as initial queries (iteration 0)."""
    from sarl_lib.learner import Query

    return np.array(
        [float(expert.rate(Query(i, i, segment, 0, traj), rng=rng)) for i, traj in enumerate(trajs)]
    )


def segment_bounds(dt: float = tasks.DT) -> list[tuple[float, float]]:
    """``[(t_first, t_last)]`` of the segments of :data:`sarl_lib.tasks.SEGMENTS`, in seconds.

    A segment spans from the time before its first sample to its last sample, so the four segments of
    200 samples tile [0, 8] s with boundaries at 2, 4 and 6 s (facts §6.1).
    """
    return [((first - 1) * dt, last * dt) for first, last in tasks.SEGMENTS]


def segmentation_figure(
    trajs: np.ndarray,
    *,
    labels: Sequence[str] | None = None,
    variance: bool = False,
    title: str | None = None,
):
    """Equidistant time segmentation and the segment features (thesis Fig. 5-1 and Section 5-1-2).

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
    t = plotting.time_axis(trajs.shape[1])
    bounds = segment_bounds()
    fig, axes = plotting.three_panels()
    for ax in axes[:2]:
        for t0, _ in bounds[1:]:
            ax.axvline(t0, **style.SEGMENT_BORDER)
        for s, (t0, t1) in enumerate(bounds):
            ax.axvspan(t0, t1, color=SEGMENT_COLOURS[s], alpha=0.06, lw=0)
            ax.text(
                0.5 * (t0 + t1),
                1.0,
                f"segment {s + 1}",
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize="small",
            )
    for i, traj in enumerate(trajs):
        name = labels[i] if labels is not None else None
        line = dict(color="0.25", lw=1.2, alpha=0.9)
        axes[0].plot(t, traj[:, 0], label=name, **line)
        axes[1].plot(t, traj[:, 1], **line)
        for s, (first, last) in enumerate(tasks.SEGMENTS):
            seg = slice(first - 1, last)
            axes[2].plot(
                traj[seg, 0],
                traj[seg, 1],
                color=SEGMENT_COLOURS[s],
                lw=1.5,
                label=f"segment {s + 1}" if i == 0 else None,
            )
            for d in (0, 1):
                mean, sd = feats[i, s, d], np.sqrt(feats[i, s, 2 + d])
                t0, t1 = bounds[s]
                axes[d].hlines(
                    mean,
                    t0,
                    t1,
                    color=SEGMENT_COLOURS[s],
                    lw=2.5,
                    label=("segment mean" if (i, s, d) == (0, 0, 0) else None),
                )
                if variance:
                    axes[d].fill_between(
                        [t0, t1], mean - sd, mean + sd, color=SEGMENT_COLOURS[s], alpha=0.2, lw=0
                    )
            axes[2].plot(
                feats[i, s, 0],
                feats[i, s, 1],
                marker="o",
                ms=7,
                mec="k",
                color=SEGMENT_COLOURS[s],
                linestyle="none",
                label="(mean x, mean y)" if (i, s) == (0, 0) else None,
            )
    plotting.draw_task(axes, "viapoint")
    axes[2].set_aspect("equal", adjustable="datalim")
    plotting.merged_legend(axes)
    if title:
        fig.suptitle(title)
    return fig


def return_vs_features_figure(
    trajs: np.ndarray,
    returns: np.ndarray,
    *,
    variance: bool = False,
    ylabel: str = "hand-coded return R_true",
    title: str | None = None,
):
    """The hand-coded return of each rollout against each segment feature (thesis 3-2, 5-1-2).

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


def correlations(trajs: np.ndarray, returns: np.ndarray, *, variance: bool = False) -> dict[str, float]:
    """Pearson correlation of ``returns (n,)`` with each feature, keyed by :func:`features.feature_names`."""
    X = features.single_gp_inputs(features.segment_features(np.asarray(trajs, float), variance))
    y = np.asarray(returns, float)
    return {
        name: float(np.corrcoef(X[:, d], y)[0, 1]) if np.std(X[:, d]) > 0 and np.std(y) > 0 else float("nan")
        for d, name in enumerate(features.feature_names(variance))
    }


def input_spread(X: np.ndarray) -> np.ndarray:
    """Std (N-1) of each column of ``X (n, D)``; a constant column gets the mean of the others (or 1)."""
    sd = np.std(np.asarray(X, float), axis=0, ddof=1) if len(X) > 1 else np.zeros(np.shape(X)[1])
    fallback = float(sd[sd > 0].mean()) if np.any(sd > 0) else 1.0
    return np.where(sd > 0, sd, fallback)


def linear_r2(trajs: np.ndarray, returns: np.ndarray, *, variance: bool = False) -> float:
    """Coefficient of determination of the best linear combination w^T phi + b of the single-GP inputs
    (thesis 3-2-2, least squares) for ``returns (n,)`` of ``trajs (n, 800, 2)``, on the same rollouts."""
    X = features.single_gp_inputs(features.segment_features(np.asarray(trajs, float), variance))
    y = np.asarray(returns, float)
    A = np.column_stack([X, np.ones(len(y))])
    w, *_ = np.linalg.lstsq(A, y, rcond=None)
    ss_res, ss_tot = float(np.sum((y - A @ w) ** 2)), float(np.sum((y - y.mean()) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")
