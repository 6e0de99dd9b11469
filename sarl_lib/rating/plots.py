"""The rating window's figures (thesis Figs. 6-1 / 6-2): the query, the learning progress, the final rollout.

Drawn with :class:`matplotlib.figure.Figure` (no pyplot state).
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from sarl_lib import tasks
from sarl_lib.figures import style

DT = 0.01
#: Colours, the report's (:mod:`sarl_lib.figures.style`): the rollout to rate in the rated-rollout colour,
#: the segment features in the model colour, the viapoint black, the viaplane in its colour. (The original's
#: windows drew them red, blue, black and cyan; the layout is theirs, the colours the report's.)
TO_RATE, FEATURE, PLANE, BLACK = (
    style.RATED_COLOUR,
    style.MODEL_COLOUR,
    style.VIAPLANE_COLOUR,
    style.VIAPOINT_COLOUR,
)
SEGMENT_EDGES = tuple(last * DT for _, last in tasks.SEGMENTS)
#: Colours of the segments' ratings in the learning curve (the report's segment colours).
SEGMENT_COLOURS = style.SEGMENT_COLOURS


def time_axis(n: int = tasks.N_SAMPLES) -> np.ndarray:
    """``(n,)`` times t_k = k * dt of the 1-based samples k (sample 300, the viapoint, at t = 3 s)."""
    return DT * np.arange(1, n + 1)


def segment_stats(traj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-segment mean ``(4, 2)`` and standard deviation ``(4, 2)`` (N - 1) of tool (x, y) (thesis 5-1-2)."""
    blocks = np.asarray(traj, float).reshape(len(tasks.SEGMENTS), -1, 2)
    return blocks.mean(axis=1), blocks.std(axis=1, ddof=1)


def _segment_span(s: int) -> tuple[float, float, slice]:
    first, last = tasks.SEGMENTS[s]
    return first * DT, last * DT, slice(first - 1, last)


# -- figures ---------------------------------------------------------------------------------------------------
def _three_panels(figsize=(11.0, 4.1), bottom: float = 0.22):
    # A fixed layout: matplotlib's constrained layout would double the time to render (about 0.2 s).
    # 11 inches at 100 dpi: 1100 px, the width of a notebook in JupyterLab, so text is shown at its size.
    fig = Figure(figsize=figsize, dpi=100)
    axes = fig.subplots(1, 3, gridspec_kw={"width_ratios": (1.12, 1.12, 1.0)})
    fig.subplots_adjust(left=0.06, right=0.98, top=0.87, bottom=bottom, wspace=0.27)
    for ax, (xl, yl) in zip(
        axes,
        (
            ("t [s]", "tool position x [m]"),
            ("t [s]", "tool position y [m]"),
            ("tool position x [m]", "tool position y [m]"),
        ),
    ):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(True, color="0.93", lw=0.6)
        ax.set_axisbelow(True)
    for ax in axes[:2]:
        ax.set_xlim(0, 8.0)
        for edge in SEGMENT_EDGES[:-1]:
            ax.axvline(edge, color="0.75", lw=0.8, ls=(0, (2, 3)), zorder=0)
        for s, (first, last) in enumerate(tasks.SEGMENTS):
            ax.text(
                (first - 1 + last) / 2 * DT,
                1.0,
                f"S{s + 1}",
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize=8,
                color="0.45",
            )
    axes[2].set_aspect("equal", adjustable="datalim")
    return fig, axes


def draw_references(axes, task: str) -> None:
    """The viapoint '+' in all three panels; the viaplane (its colour) for the viapoint/viaplane task (facts §8.3)."""
    ax_xt, ax_yt, ax_xy = axes
    t_v = tasks.VIAPOINT_SAMPLE * DT
    vx, vy = tasks.VIAPOINT
    cross = dict(marker="+", color=BLACK, ms=16, mew=2.6, ls="none", zorder=9)
    ax_xt.plot([t_v], [vx], **cross)
    ax_yt.plot([t_v], [vy], **cross)
    ax_xy.plot([vx], [vy], **cross)
    if task == "viapoint_viaplane":
        first, last = tasks.PLANE_SAMPLES
        ax_xt.plot(
            [first * DT, last * DT],
            [tasks.PLANE_X] * 2,
            color=PLANE,
            lw=5,
            alpha=0.6,
            zorder=3,
            solid_capstyle="butt",
        )
        ax_xy.axvline(tasks.PLANE_X, color=PLANE, lw=4, alpha=0.45, zorder=1)


def _finish_limits(axes, xy_points: np.ndarray) -> None:
    """Fix every panel's limits so labels can be placed: the time panels to their data, the x-y panel to a
    square around ``xy_points (m, 2)`` (equal scales)."""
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
    history: list[dict[str, Any]],
    rated: list[dict[str, Any]],
    *,
    task: str,
    n_updates: int,
    compact: bool = False,
) -> Figure:
    """Learning progress: the current noiseless rollout (x-y), the learning curve, the hand-coded measures.

    ``history`` and ``rated`` are :attr:`Learner.history` and :attr:`Learner.rated`. ``compact``: the
    rollout and the learning curve only, small enough to sit beside the window's controls.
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
    _progress_curve(ax_curve, history, rated, n_updates)
    if compact:
        for ax in (ax_xy, ax_curve):
            ax.title.set_fontsize(8)
            ax.xaxis.label.set_fontsize(7.5)
            ax.yaxis.label.set_fontsize(7.5)
            ax.tick_params(labelsize=7)
        ax_curve.set_xlabel("policy update (0 = initial)")
    return fig


def _progress_rollouts(ax_xy, history: list[dict[str, Any]], task: str, n_updates: int) -> None:
    """The noiseless rollouts of the updates so far in x-y, the latest in the feature colour, with the references."""
    n = len(history)
    for i, h in enumerate(history):
        traj = h["validation_traj"]
        last = i == n - 1
        ax_xy.plot(
            traj[:, 0],
            traj[:, 1],
            color=FEATURE if last else "0.7",
            lw=2.4 if last else 0.8,
            alpha=1.0 if last else 0.3 + 0.5 * i / max(n - 1, 1),
            zorder=5 if last else 2,
        )
    vx, vy = tasks.VIAPOINT
    ax_xy.plot([vx], [vy], marker="+", color=BLACK, ms=14, mew=2.4, ls="none", zorder=9)
    if task == "viapoint_viaplane":
        ax_xy.axvline(tasks.PLANE_X, color=PLANE, lw=2.2, alpha=0.75, zorder=1)
    if history:
        pts = _reference_points(np.concatenate([h["validation_traj"] for h in history]), task)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        c, half = (lo + hi) / 2, 0.55 * float(np.max(hi - lo))
        ax_xy.set_xlim(c[0] - half, c[0] + half)
        ax_xy.set_ylim(c[1] - half, c[1] + half)
    ax_xy.set_aspect("equal", adjustable="box")
    ax_xy.set_xlabel("tool position x [m]")
    ax_xy.set_ylabel("tool position y [m]")
    k = history[-1]["iteration"] if history else 0
    ax_xy.set_title(f"noiseless rollout after {k} of {n_updates} updates", fontsize=10)


def _progress_curve(
    ax_curve, history: list[dict[str, Any]], rated: list[dict[str, Any]], n_updates: int
) -> None:
    """The reward model's return of each update's noiseless rollout (+- std) and the ratings given."""
    its = np.array([h["iteration"] for h in history], float)
    if history and "model_return" in history[0]:
        mean = np.array([h["model_return"] for h in history])
        std = np.array([h["model_std"] for h in history])
        ax_curve.fill_between(
            its, mean - std, mean + std, color=FEATURE, alpha=0.18, lw=0, label="\u00b1 std"
        )
        multi = any(r["segment"] is not None for r in rated)
        ax_curve.plot(
            its,
            mean,
            color=FEATURE,
            lw=1.8,
            marker="o",
            ms=3,
            label="reward model return" + (" (sum of the 4 segment GPs)" if multi else ""),
        )
    segs = sorted({r["segment"] for r in rated}, key=lambda s: -1 if s is None else s)
    for s in segs:
        pts = [(r["iteration"], r["rating"]) for r in rated if r["segment"] == s]
        x, y = np.array(pts, float).T
        label = "ratings" if s is None else f"ratings, segment {s + 1}"
        ax_curve.scatter(
            x, y, s=14, color="0.15" if s is None else SEGMENT_COLOURS[s], alpha=0.75, zorder=4, label=label
        )
    ax_curve.set_xlim(-0.5, max(n_updates, 1) + 0.5)
    ax_curve.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax_curve.set_xlabel("policy update (ratings at their iteration; 0 = initial)")
    ax_curve.set_ylabel("return / rating")
    ax_curve.set_title("learning curve", fontsize=10)
    ax_curve.legend(fontsize=7.5, loc="best", frameon=False)
    ax_curve.grid(True, color="0.93", lw=0.6)


def _progress_measures(ax_err, history: list[dict[str, Any]], task: str, n_updates: int) -> None:
    """The hand-coded task measures of each update's noiseless rollout (log scale)."""
    its = np.array([h["iteration"] for h in history], float)
    if history:
        ax_err.semilogy(
            its,
            [max(h["viapoint_distance"], 1e-6) for h in history],
            color=TO_RATE,
            marker="o",
            ms=3,
            label="viapoint distance [m]",
        )
        if task == "viapoint_viaplane":
            ax_err.semilogy(
                its,
                [max(h["viaplane_sse"], 1e-8) for h in history],
                color=PLANE,
                marker="o",
                ms=3,
                label="viaplane SSE [m\u00b2]",
            )
    ax_err.set_xlim(-0.5, max(n_updates, 1) + 0.5)
    ax_err.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax_err.set_xlabel("policy update")
    ax_err.set_title("task measures of the noiseless rollout", fontsize=10)
    ax_err.legend(fontsize=7.5, loc="best", frameon=False)
    ax_err.grid(True, which="both", color="0.93", lw=0.6)


def final_figure(traj: np.ndarray, *, task: str, title: str) -> Figure:
    """The session's final noiseless rollout in the three panels, with the references (thesis Figs. 6-8/6-9)."""
    fig, axes = _three_panels((11.0, 3.9), bottom=0.2)
    t = time_axis(len(traj))
    for ax, xs, ys in zip(axes, (t, t, traj[:, 0]), (traj[:, 0], traj[:, 1], traj[:, 1])):
        ax.plot(xs, ys, color=FEATURE, lw=2.2, zorder=5)
    p = traj[tasks.VIAPOINT_SAMPLE - 1]
    for ax, xy in zip(axes, ((tasks.VIAPOINT_SAMPLE * DT, p[0]), (tasks.VIAPOINT_SAMPLE * DT, p[1]), p)):
        ax.plot([xy[0]], [xy[1]], "o", color=FEATURE, mec=BLACK, mew=0.9, ms=6, zorder=10)
    draw_references(axes, task)
    _finish_limits(axes, _reference_points(traj, task))
    fig.suptitle(title, fontsize=11.5, x=0.01, y=0.985, ha="left")
    handles = [
        Line2D([], [], color=FEATURE, lw=2.2, label="final noiseless rollout"),
        Line2D(
            [], [], color=FEATURE, marker="o", mec=BLACK, ms=6, ls="none", label="its position at t = 3 s"
        ),
        Line2D([], [], color=BLACK, marker="+", ms=12, mew=2.4, ls="none", label="viapoint (t = 3 s)"),
    ]
    if task == "viapoint_viaplane":
        handles.append(Line2D([], [], color=PLANE, lw=5, alpha=0.6, label="viaplane x = 0.5 m (6-8 s)"))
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
    """Points an x-y panel must show: the trajectory, the viapoint and (viaplane task) the plane's line."""
    pts = [np.asarray(traj, float), np.array([tasks.VIAPOINT])]
    if task == "viapoint_viaplane":
        pts.append(np.array([[tasks.PLANE_X + 0.02, traj[-1, 1]]]))
    return np.concatenate(pts)


#: PNG resolution relative to the figure's layout (1.5: crisp on high-density screens, shown at 100 dpi).
SCALE = 1.5


def figure_png(fig: Figure, scale: float = SCALE) -> bytes:
    """``fig`` as PNG bytes, rendered at ``scale`` times its dpi."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=fig.dpi * scale)
    return buf.getvalue()
