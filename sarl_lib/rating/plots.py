"""The rating window's progress and final figures.

Thesis Figs. 6-1 / 6-2, 6-8 / 6-9.

Drawn with the report's primitives (:mod:`sarl_lib.figures.trajectories`: time axis, three panels, task
references; :mod:`sarl_lib.figures.segments`: segment borders; :mod:`sarl_lib.figures.style`: colours) on
a :class:`matplotlib.figure.Figure` outside pyplot with a fixed layout. The window's widths are its own:
11 inches at 100 dpi is 1100 px, the width of a notebook in JupyterLab, so text is shown at its size.

Colours: the rollout to rate in the rated-rollout colour (:data:`style.RATED_COLOUR`), the segment
features and the model in the model colour, the references in theirs. (The original's windows drew them
red, blue, black and cyan; the layout is theirs, the colours the report's.)
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from sarl_lib import tasks
from sarl_lib.figures import style, trajectories
from sarl_lib.figures.segments import draw_segment_borders
from sarl_lib.records import RatedQuery, Validation

#: PNG resolution relative to the figure's layout (1.5: crisp on high-density screens, shown at 100 dpi).
SCALE = 1.5
#: The window's light grid and segment borders (the report's would compete with the rollout to rate).
GRID = dict(color="0.93", lw=0.6, alpha=1.0)
BORDER = dict(color="0.75", lw=0.8, ls=(0, (2, 3)), zorder=0)


def window_panels(figsize: tuple[float, float], bottom: float):
    """:func:`~sarl_lib.figures.trajectories.three_panels` as the window shows them.

    A fixed layout of ``figsize`` inches with room for a legend below (``bottom``), a light grid, the time
    panels over 0-8 s with the segment borders and names S1-S4, the x-y panel at equal scales.
    """
    fig, axes = trajectories.three_panels(figsize=figsize, bottom=bottom)
    for ax in axes:
        ax.grid(True, **GRID)
        ax.set_axisbelow(True)
    for ax in axes[:2]:
        ax.set_xlim(0, tasks.N_SAMPLES * tasks.DT)
    names = [f"S{s + 1}" for s in range(tasks.N_SEGMENTS)]
    draw_segment_borders(axes[:2], names=names, border=BORDER, fontsize=8, color="0.45")
    axes[2].set_aspect("equal", adjustable="datalim")
    return fig, axes


def reference_handles(task: str) -> list[Line2D]:
    """Legend entries of the references :func:`~sarl_lib.figures.trajectories.draw_task` draws."""
    handles = [Line2D([], [], **trajectories.VIAPOINT_STYLE, label="viapoint (t = 3 s)")]
    if task == "viapoint_viaplane":
        handles.append(Line2D([], [], **trajectories.VIAPLANE_STYLE, label="viaplane x = 0.5 m (6-8 s)"))
    return handles


def _finish_limits(axes, xy_points: np.ndarray) -> None:
    """Fix every panel's limits so labels can be placed.

    The time panels to their data, the x-y panel to a square around ``xy_points (m, 2)`` (equal scales).
    """
    ax_xt, ax_yt, ax_xy = axes
    for ax in (ax_xt, ax_yt):
        ax.relim()
        ax.autoscale_view()
        lo, hi = ax.get_ylim()
        pad = 0.04 * (hi - lo)
        ax.set_ylim(lo - pad, hi + pad)
    lo, hi = xy_points.min(axis=0), xy_points.max(axis=0)
    centre, half = (lo + hi) / 2, max(0.55 * float(np.max(hi - lo)), 0.02)
    ax_xy.set_xlim(centre[0] - half, centre[0] + half)
    ax_xy.set_ylim(centre[1] - half, centre[1] + half)
    ax_xy.set_aspect("equal", adjustable="box")


def progress_figure(
    history: Sequence[Validation],
    queries: Sequence[RatedQuery],
    *,
    task: str,
    n_updates: int,
    compact: bool = False,
) -> Figure:
    """Learning progress: the current rollout, learning curve and task measures.

    The current noiseless rollout (x-y), the learning curve, the hand-coded measures.

    ``history`` and ``queries`` are :attr:`Learner.history` and :attr:`Learner.queries` (or those of a
    :class:`~sarl_lib.records.TrialResult`). ``compact``: the rollout and the learning curve only, small
    enough to sit beside the window's controls.
    """
    if compact:
        fig = Figure(figsize=(5.6, 1.8), dpi=100)
        ax_xy, ax_curve = fig.subplots(1, 2, gridspec_kw={"width_ratios": (1.0, 1.6)})
        fig.subplots_adjust(left=0.11, right=0.99, top=0.86, bottom=0.24, wspace=0.38)
    else:
        fig = Figure(figsize=(11.0, 3.4), dpi=100)
        ax_xy, ax_curve, ax_err = fig.subplots(1, 3, gridspec_kw={"width_ratios": (1.0, 1.3, 1.0)})
        fig.subplots_adjust(left=0.06, right=0.99, top=0.9, bottom=0.15, wspace=0.3)
        _progress_measures(ax_err, history, task, n_updates)
    _progress_rollouts(ax_xy, history, task, n_updates)
    _progress_curve(ax_curve, history, queries, n_updates)
    if compact:
        for ax in (ax_xy, ax_curve):
            ax.title.set_fontsize(8)
            ax.xaxis.label.set_fontsize(7.5)
            ax.yaxis.label.set_fontsize(7.5)
            ax.tick_params(labelsize=7)
        ax_curve.set_xlabel("policy update (0 = initial)")
    return fig


def _progress_rollouts(ax_xy, history: Sequence[Validation], task: str, n_updates: int) -> None:
    """The noiseless rollouts so far in x-y, with the references.

    The latest in the model colour.
    """
    n = len(history)
    for i, h in enumerate(history):
        last = i == n - 1
        ax_xy.plot(
            h.traj[:, 0],
            h.traj[:, 1],
            color=style.MODEL_COLOUR if last else "0.7",
            lw=2.4 if last else 0.8,
            alpha=1.0 if last else 0.3 + 0.5 * i / max(n - 1, 1),
            zorder=5 if last else 2,
        )
    trajectories.draw_task((None, None, ax_xy), task)
    if history:
        pts = _reference_points(np.concatenate([h.traj for h in history]), task)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        c, half = (lo + hi) / 2, 0.55 * float(np.max(hi - lo))
        ax_xy.set_xlim(c[0] - half, c[0] + half)
        ax_xy.set_ylim(c[1] - half, c[1] + half)
    ax_xy.set_aspect("equal", adjustable="box")
    ax_xy.set_xlabel("tool position x [m]")
    ax_xy.set_ylabel("tool position y [m]")
    k = history[-1].iteration if history else 0
    ax_xy.set_title(f"noiseless rollout after {k} of {n_updates} updates", fontsize=10)


def _progress_curve(
    ax_curve, history: Sequence[Validation], queries: Sequence[RatedQuery], n_updates: int
) -> None:
    """The model's return of each update's rollout, and the ratings.

    The reward model's return (+- std) of each update's noiseless rollout and the ratings given.
    """
    its = np.array([h.iteration for h in history], float)
    if history and history[0].model_return is not None:
        mean = np.array([h.model_return for h in history])
        std = np.array([h.model_std for h in history])
        ax_curve.fill_between(
            its, mean - std, mean + std, color=style.MODEL_COLOUR, alpha=0.18, lw=0, label="\u00b1 std"
        )
        multi = any(q.segment is not None for q in queries)
        ax_curve.plot(
            its,
            mean,
            color=style.MODEL_COLOUR,
            lw=1.8,
            marker="o",
            ms=3,
            label="reward model return" + (" (sum of the 4 segment GPs)" if multi else ""),
        )
    for s in sorted({q.segment for q in queries}, key=lambda s: -1 if s is None else s):
        x, y = np.array([(q.iteration, q.rating) for q in queries if q.segment == s], float).T
        ax_curve.scatter(
            x,
            y,
            s=14,
            color="0.15" if s is None else style.SEGMENT_COLOURS[s],
            alpha=0.75,
            zorder=4,
            label="ratings" if s is None else f"ratings, segment {s + 1}",
        )
    ax_curve.set_xlim(-0.5, max(n_updates, 1) + 0.5)
    ax_curve.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax_curve.set_xlabel("policy update (ratings at their iteration; 0 = initial)")
    ax_curve.set_ylabel("return / rating")
    ax_curve.set_title("learning curve", fontsize=10)
    ax_curve.legend(fontsize=7.5, loc="best", frameon=False)
    ax_curve.grid(True, **GRID)


def _progress_measures(ax_err, history: Sequence[Validation], task: str, n_updates: int) -> None:
    """The hand-coded task measures of each update's noiseless rollout (log scale)."""
    its = np.array([h.iteration for h in history], float)
    if history:
        ax_err.semilogy(
            its,
            [max(h.viapoint_distance, 1e-6) for h in history],
            color=style.RATED_COLOUR,
            marker="o",
            ms=3,
            label="viapoint distance [m]",
        )
        if task == "viapoint_viaplane":
            ax_err.semilogy(
                its,
                [max(h.viaplane_sse, 1e-8) for h in history],
                color=style.VIAPLANE_COLOUR,
                marker="o",
                ms=3,
                label="viaplane SSE [m\u00b2]",
            )
    ax_err.set_xlim(-0.5, max(n_updates, 1) + 0.5)
    ax_err.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax_err.set_xlabel("policy update")
    ax_err.set_title("task measures of the noiseless rollout", fontsize=10)
    ax_err.legend(fontsize=7.5, loc="best", frameon=False)
    ax_err.grid(True, which="both", **GRID)


def final_figure(traj: np.ndarray, *, task: str, title: str) -> Figure:
    """The session's final noiseless rollout in the three panels.

    With the references (thesis Figs. 6-8 / 6-9).
    """
    fig, axes = window_panels((11.0, 3.9), bottom=0.2)
    trajectories.draw_trajectories(axes, traj, color=style.MODEL_COLOUR, lw=2.2, zorder=5)
    p = traj[tasks.VIAPOINT_SAMPLE - 1]
    t_v = tasks.VIAPOINT_SAMPLE * tasks.DT
    for ax, (x, y) in zip(axes, ((t_v, p[0]), (t_v, p[1]), p)):
        ax.plot([x], [y], "o", color=style.MODEL_COLOUR, mec=style.VIAPOINT_COLOUR, mew=0.9, ms=6, zorder=10)
    trajectories.draw_task(axes, task)
    _finish_limits(axes, _reference_points(traj, task))
    fig.suptitle(title, fontsize=11.5, x=0.01, y=0.985, ha="left")
    handles = [
        Line2D([], [], color=style.MODEL_COLOUR, lw=2.2, label="final noiseless rollout"),
        Line2D(
            [],
            [],
            color=style.MODEL_COLOUR,
            marker="o",
            mec=style.VIAPOINT_COLOUR,
            ms=6,
            ls="none",
            label="its position at t = 3 s",
        ),
        *reference_handles(task),
    ]
    fig.legend(
        handles=handles,
        loc="lower center",
        bbox_to_anchor=(0.5, 0.0),
        fontsize=8.5,
        frameon=False,
        ncol=len(handles),
    )
    return fig


def _reference_points(traj: np.ndarray, task: str) -> np.ndarray:
    """Points an x-y panel must show.

    The trajectory, the viapoint and (viaplane task) the plane's line.
    """
    pts = [np.asarray(traj, float), np.array([tasks.VIAPOINT])]
    if task == "viapoint_viaplane":
        pts.append(np.array([[tasks.PLANE_X + 0.02, traj[-1, 1]]]))
    return np.concatenate(pts)


def figure_png(fig: Figure, scale: float = SCALE) -> bytes:
    """``fig`` as PNG bytes, rendered at ``scale`` times its dpi."""
    return trajectories.figure_bytes(fig, "png", dpi=fig.dpi * scale)
