"""Chapter 8's figures: final accuracy against expert ratings per variant, per-segment query shares, and
learning curves, each as mean ± standard error over trials (the question is whether variants differ, so
the uncertainty of the mean is drawn, not the trial-to-trial spread).

Inputs are plain arrays keyed by panel title and variant label, the thesis's variant first; a panel title
names its method ("single GP" / "multi GP"), whose colour (:data:`style.METHOD_COLOURS`) the first variant
takes, the others :data:`style.VARIANT_COLOURS` in order. :func:`sarl_lib.figures.trajectories.save`
writes them.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from sarl_lib.figures import style


def variant_colour(panel: str, i: int) -> str:
    """Colour of the ``i``-th variant in ``panel``: the panel's method colour for the first (the thesis's
    variant), :data:`style.VARIANT_COLOURS` for the others."""
    if i == 0:
        return style.method_colour(panel, style.NEUTRAL)
    return style.VARIANT_COLOURS[(i - 1) % len(style.VARIANT_COLOURS)]


def _grid(n: int):
    """``n`` panels, two per row; the unused last one is hidden. Returns (fig, flat list of n axes)."""
    rows, cols = (n + 1) // 2, min(n, 2)
    fig, axes = style.subplots(rows, cols, squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def _finish(fig, axes, panels, *, xlabel: str, ylabel: str, log: bool, title: str):
    """Titles, labels, grid, decade-only log axes, one legend outside the panels, the figure title."""
    for ax, panel in zip(axes, panels):
        if log:
            style.log_axis(ax)
        ax.set_title(panel)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, which="major")
        style.legend_outside(ax)
    if title:
        fig.suptitle(title)
    return fig


def mean_se(values: Sequence[float] | np.ndarray, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard error (std with N - 1, over sqrt N; 0 for one value) along ``axis``."""
    a = np.asarray(values, float)
    n = a.shape[axis]
    se = a.std(axis=axis, ddof=1) / np.sqrt(n) if n > 1 else np.zeros_like(a.mean(axis=axis))
    return a.mean(axis=axis), se


def accuracy_vs_ratings(
    panels: Mapping[str, Mapping[str, tuple[Sequence[float], Sequence[float]]]],
    *,
    ylabel: str,
    title: str = "",
    log: bool = True,
):
    """One panel per title: for each variant label ``(ratings (n,), accuracy (n,))`` over its n trials, a
    point at the means with mean ± standard error bars on both axes."""
    fig, axes = _grid(len(panels))
    for ax, (panel, variants) in zip(axes, panels.items()):
        for i, (label, (x, y)) in enumerate(variants.items()):
            (mx, sx), (my, sy) = mean_se(x), mean_se(y)
            ax.errorbar(
                mx,
                my,
                xerr=sx,
                yerr=sy,
                fmt="o",
                ms=6,
                capsize=3,
                color=variant_colour(panel, i),
                label=f"{label} ({len(x)} trials)",
            )
    return _finish(
        fig,
        axes,
        panels,
        xlabel="expert ratings per trial (initial and volunteered included)",
        ylabel=ylabel,
        log=log,
        title=title,
    )


def segment_shares(panels: Mapping[str, Mapping[str, np.ndarray]], *, title: str = ""):
    """Stacked horizontal bars: for each variant the mean share ``(n_trials, 4)`` of the active queries
    that went to each segment (:data:`style.SEGMENT_COLOURS`), with the focus share (the largest segment's,
    mean over trials) printed at the bar's end."""
    rows = sum(len(v) for v in panels.values())
    fig, axes = style.subplots(len(panels), 1, height=0.45 * rows + 1.4 * len(panels), squeeze=False)
    for ax, (panel, variants) in zip(axes[:, 0], panels.items()):
        for row, label in enumerate(variants):
            shares = np.asarray(variants[label], float).reshape(-1, 4)
            mean = shares.mean(axis=0) if len(shares) else np.zeros(4)
            left = np.r_[0.0, np.cumsum(mean)[:-1]]
            for s in range(4):
                ax.barh(
                    row,
                    mean[s],
                    left=left[s],
                    color=style.SEGMENT_COLOURS[s],
                    label=f"segment {s + 1}" if row == 0 else None,
                )
            focus = float(np.mean(shares.max(axis=1))) if len(shares) else float("nan")
            ax.text(1.01, row, f"focus {focus:.0%}", va="center")
        ax.set_yticks(range(len(variants)), list(variants))
        ax.set_xlim(0, 1.15)
        ax.invert_yaxis()
    return _finish(
        fig,
        list(axes[:, 0]),
        panels,
        xlabel="share of the active queries (mean over trials)",
        ylabel="",
        log=False,
        title=title,
    )


def learning_curves(
    panels: Mapping[str, Mapping[str, np.ndarray]],
    *,
    ylabel: str = "validation rollout",
    title: str = "",
    log: bool = True,
):
    """``panels[title][label] = (n_trials, n_points)``: mean ± standard error band per variant."""
    fig, axes = _grid(len(panels))
    for ax, (panel, curves) in zip(axes, panels.items()):
        for i, (label, values) in enumerate(curves.items()):
            values = np.asarray(values, float)
            mean, se = mean_se(values)
            x, low, colour = np.arange(values.shape[1]), mean - se, variant_colour(panel, i)
            if log:
                positive = values[values > 0]
                low = np.maximum(low, positive.min() if positive.size else 1e-12)
            if len(values) > 1:
                ax.fill_between(x, low, mean + se, color=colour, alpha=0.2, lw=0)
            ax.plot(x, mean, color=colour, lw=1.5, label=f"{label} ({len(values)})")
    return _finish(fig, axes, panels, xlabel="policy update", ylabel=ylabel, log=log, title=title)
