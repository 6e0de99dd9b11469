"""Variants of one method compared: accuracy against ratings, query shares per segment.

Chapter 8's figures (its learning curves are :func:`sarl_lib.figures.curves.learning_curves` with
``band="se"``). Each draws mean ± standard error over trials: the question is whether variants differ, so
the uncertainty of the mean is drawn, not the trial-to-trial spread.

One panel per row, the legend to its right: the variants' labels are long, and two panels and two legends
to a row left the data a third of the width and clipped the titles. Inputs are plain arrays keyed by panel
title and variant label, the thesis's variant first; a panel title
names its method ("single GP" / "multi GP"), whose colour (:data:`style.METHOD_COLOURS`) the first variant
takes, the others :data:`style.VARIANT_COLOURS` in order (:func:`style.variant_colour`).
:func:`sarl_lib.figures.trajectories.save` writes them.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from sarl_lib.figures import style
from sarl_lib.figures.curves import mean_se

#: Height (inches) of one panel: one panel per row, its legend to its right (long variant labels).
PANEL_HEIGHT = 3.0


def _finish(fig, axes, panels, *, xlabel: str, ylabel: str, log: bool, title: str):
    """Titles, labels, grid, log axes, legends and the figure title.

    Log axes label their decades only; each legend sits outside its panel.
    """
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


def accuracy_vs_ratings(
    panels: Mapping[str, Mapping[str, tuple[Sequence[float], Sequence[float]]]],
    *,
    ylabel: str,
    title: str = "",
    log: bool = True,
):
    """Final accuracy against ratings per variant, mean ± s.e.

    One panel per title: for each variant label ``(ratings (n,), accuracy (n,))`` over its n trials, a point
    at the means with mean ± standard error bars on both axes.
    """
    fig, axes = style.panel_grid(len(panels), columns=1, height=PANEL_HEIGHT * len(panels))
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
                color=style.variant_colour(panel, i),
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
    """Stacked bars: each variant's share of active queries per segment.

    For each variant the mean share ``(n_trials, 4)`` of the active queries that went to each segment
    (:data:`style.SEGMENT_COLOURS`), with the focus share (the largest segment's, mean over trials) printed at
    the bar's end.
    """
    rows = sum(len(v) for v in panels.values())
    fig, axes = style.subplots(len(panels), 1, height=0.45 * rows + 1.4 * len(panels), squeeze=False)
    for ax, variants in zip(axes[:, 0], panels.values()):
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
