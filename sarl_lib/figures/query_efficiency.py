"""Final accuracy against the queries that bought it: every trial, and each variant's mean.

Chapter 9's figure of which feedback buys the most accuracy per query (its learning curves against queries
are :func:`sarl_lib.figures.curves.learning_curves` with ``x`` the query budgets). Each trial is a faint
point; each variant's mean a marker with mean ± standard error bars on both axes (the question is whether
variants differ). A goal region (e.g. the moonshot: distance and queries at most given values) is shaded and
reference points (e.g. the thesis's) are drawn as open squares. The variants' means have shrinking markers
(:data:`MARKERS`), so that two equal means stay visible.

Inputs are plain arrays keyed by panel title and variant label, the reference variant first; a panel title
names its method ("single GP" / "multi GP"), whose colour the first variant takes
(:func:`sarl_lib.figures.style.variant_colour`). :func:`sarl_lib.figures.trajectories.save` writes them.
"""

from __future__ import annotations

from typing import Mapping, Sequence

from sarl_lib.figures import style
from sarl_lib.figures.curves import mean_se

#: Marker and size of the i-th variant's mean: shrinking, so that equal means (a variant that asks as
#: another) stay visible one inside the other.
MARKERS = (("D", 11), ("o", 8), ("^", 6), ("v", 4))


def _goal(ax, queries: float, accuracy: float) -> None:
    """Shade queries <= ``queries`` and accuracy <= ``accuracy`` within the panel's data limits (the
    region reaches the bottom of the panel, never zero on a log axis); the goal stays in view."""
    # brings the goal's corner, and room below it, into the autoscaled limits
    ax.plot([queries, 0], [accuracy, accuracy / 3], alpha=0)
    bottom, top = ax.get_ylim()
    ax.fill_between(
        [0, queries], [accuracy] * 2, [bottom] * 2, color=style.NEUTRAL, alpha=0.25, lw=0, label="goal"
    )
    ax.set_ylim(bottom, top)


def accuracy_vs_queries(
    panels: Mapping[str, Mapping[str, tuple[Sequence[float], Sequence[float]]]],
    *,
    ylabel: str,
    xlabel: str = "expert queries per trial (initial ones included)",
    goal: Mapping[str, tuple[float, float]] | None = None,
    references: Mapping[str, Mapping[str, tuple[float, float]]] | None = None,
    title: str = "",
    log: bool = True,
):
    """Final accuracy against queries per variant: trials and mean ± s.e.

    ``panels[title][label] = (queries (n,), accuracy (n,))`` over a variant's n trials. ``goal[title] =
    (max queries, max accuracy)`` shades the region below and left of it; ``references[title][label] =
    (queries, accuracy)`` draws a labelled open square. The accuracy axis is logarithmic with ``log``.
    """
    fig, axes = style.panel_grid(len(panels))
    goal, references = goal or {}, references or {}
    for ax, (panel, variants) in zip(axes, panels.items()):
        for i, (label, (x, y)) in enumerate(variants.items()):
            colour = style.variant_colour(panel, i)
            ax.plot(x, y, "o", ms=3, alpha=0.3, color=colour, mec="none")
            (mx, sx), (my, sy) = mean_se(x), mean_se(y)
            marker, size = MARKERS[i % len(MARKERS)]
            ax.errorbar(
                mx,
                my,
                xerr=sx,
                yerr=sy,
                fmt=marker,
                ms=size,
                capsize=3,
                color=colour,
                label=f"{label} ({len(x)})",
            )
        for label, (q, a) in references.get(panel, {}).items():
            ax.plot(q, a, "s", ms=8, mfc="none", mew=1.6, color=style.REFERENCE_COLOUR, label=label)
        if log:
            style.log_axis(ax)
        if panel in goal:
            _goal(ax, *goal[panel])
        ax.set_title(panel)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_xlim(left=0)
        ax.grid(alpha=0.3, which="major")
        style.legend_outside(ax)
    if title:
        fig.suptitle(title)
    return fig
