"""A rater's ratings against a reference expert's, per rated segment.

One panel per segment, the same rollouts rated by both. Takes a
:class:`sarl_lib.rating.compare.RaterComparison` (read through its attributes: ``segment``, ``rater``,
``reference_ratings``, ``per_segment()``, ``session``), so this module needs nothing above the figures layer.
"""

from __future__ import annotations

import numpy as np

from sarl_lib.figures import style


def rater_figure(comparison, *, reference_label: str, same_scale: bool):
    """Scatter of a rater's ratings against a reference's, per segment.

    The rater's ratings (y) against the reference's (x), one panel per segment rated (the whole trajectory for
    a single-GP session), each titled with n, the Pearson correlation r and the mean absolute difference
    |diff|; with ``same_scale`` the identity line (rater = reference) is drawn. Returns the figure.
    """
    stats = {row["group"]: row for row in comparison.per_segment()}
    groups = [g for g in stats if g != "all"]
    fig, axes = style.subplots(1, len(groups), squeeze=False)
    for ax, group in zip(axes[0], groups):
        mask = comparison.segment == (-1 if group == "whole" else int(group.split()[1]) - 1)
        x, y = comparison.reference_ratings[mask], comparison.rater[mask]
        if same_scale and len(x):
            lo, hi = float(min(x.min(), y.min())), float(max(x.max(), y.max()))
            ax.plot(
                [lo, hi], [lo, hi], color=style.REFERENCE_COLOUR, lw=1.0, ls="--", label="rater = reference"
            )
        ax.scatter(
            x, y, s=18, color=style.RATED_COLOUR, edgecolor="k", linewidth=0.4, label="ratings", zorder=3
        )
        s = stats[group]
        r = "n/a" if np.isnan(s["pearson"]) else f"{s['pearson']:.2f}"
        ax.set_title(f"{group}\nn = {s['n']}, r = {r}, |diff| = {s['mean_abs_difference']:.2g}")
        ax.set_xlabel(f"{reference_label} (noise-free)")
    axes[0][0].set_ylabel("rater")
    style.figure_legend(fig, axes[0])
    fig.suptitle(f"Session {comparison.session}: the rater's ratings beside the {reference_label}'s")
    return fig
