"""The interactive rating window (ipywidgets) for human-expert sessions (thesis 6-1-2, Figs. 6-1 / 6-2).

The third driver of the one learning loop (docs/design.md): the Rate button's callback logs the rating
(:mod:`sarl_lib.sessions`, fsynced), calls :meth:`Learner.tell` and then shows :meth:`Learner.ask`. Nothing
waits for a click -- a waiting loop would deadlock the kernel, which holds widget messages back while code
runs -- so every step is a callback that returns.

What the window shows for each query (facts §8, improved):

* three panels, tool x-t, y-t and x-y (axis equal), segment borders at 2, 4, 6 s;
* the rollout to rate as a thick red line -- or, when one segment is to be rated, the whole rollout in
  black with that segment thick red on a shaded time band;
* the rollouts rated earlier (for a segment query: rated for that segment) in grey, darker for higher
  ratings, each labelled with its rating;
* the segment means (the reward model's features) as blue lines with a diamond at the segment centre, and
  in the x-y panel as diamonds (cross-hairs for a segment query); the segment's spread (mean +- one
  standard deviation: a band, an ellipse in x-y) when the variance features are on;
* the viapoint as a black '+' in all three panels, the viaplane x = 0.5 m (6.01-8 s) as a cyan line.

Below it: a rating slider (the session's scale, default 0 ... 10 in steps of 0.1, ``continuous_update=False``),
a Rate button, an Undo button, the counters (query n, iteration k of 49, rollouts used), messages, and the
learning progress (current noiseless rollout, learning curve) redrawn after each policy update. At the end
the session's results as in chapter 6 (viapoint distance, viaplane SSE, number of queries).

Figures are drawn with :class:`matplotlib.figure.Figure` (no pyplot state) and shown as PNG in
:class:`ipywidgets.Output` widgets, replaced in one assignment of ``Output.outputs`` -- the effect of
``clear_output(wait=True)`` followed by ``display`` (no flicker), and it behaves the same in a kernel, in a
callback and in plain Python (the tests).
"""
from __future__ import annotations

import base64
import html
import io
import json
import math
import time
import traceback
from pathlib import Path
from typing import Any, Callable

import numpy as np
import ipywidgets as widgets
from matplotlib import patheffects
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Ellipse, Patch
from matplotlib.ticker import MaxNLocator

from sarl_lib import paths, tasks
from sarl_lib.rating import sessions
from sarl_lib.rating.sessions import RatingScale, Session, SessionError

DT = 0.01
#: Colours: the rollout to rate red, features blue, references black / cyan (as the original windows).
RED, BLUE, CYAN, BLACK = "#d62728", "#1f5fbf", "#00bcd4", "black"
SEGMENT_EDGES = tuple(last * DT for _, last in tasks.SEGMENTS)
#: Colours of the segments' ratings in the learning curve (none blue: blue is the reward model).
SEGMENT_COLOURS = ("0.45", "#ff7f0e", "#2ca02c", "#9467bd")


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
    for ax, (xl, yl) in zip(axes, (("t [s]", "tool position x [m]"), ("t [s]", "tool position y [m]"),
                                    ("tool position x [m]", "tool position y [m]"))):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(True, color="0.93", lw=0.6)
        ax.set_axisbelow(True)
    for ax in axes[:2]:
        ax.set_xlim(0, 8.0)
        for edge in SEGMENT_EDGES[:-1]:
            ax.axvline(edge, color="0.75", lw=0.8, ls=(0, (2, 3)), zorder=0)
        for s, (first, last) in enumerate(tasks.SEGMENTS):
            ax.text((first - 1 + last) / 2 * DT, 1.0, f"S{s + 1}", transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=8, color="0.45")
    axes[2].set_aspect("equal", adjustable="datalim")
    return fig, axes


def draw_references(axes, task: str) -> None:
    """The viapoint '+' in all three panels; the viaplane (cyan) for the viapoint/viaplane task (facts §8.3)."""
    ax_xt, ax_yt, ax_xy = axes
    t_v = tasks.VIAPOINT_SAMPLE * DT
    vx, vy = tasks.VIAPOINT
    style = dict(marker="+", color=BLACK, ms=16, mew=2.6, ls="none", zorder=9)
    ax_xt.plot([t_v], [vx], **style)
    ax_yt.plot([t_v], [vy], **style)
    ax_xy.plot([vx], [vy], **style)
    if task == "viapoint_viaplane":
        first, last = tasks.PLANE_SAMPLES
        ax_xt.plot([first * DT, last * DT], [tasks.PLANE_X] * 2, color=CYAN, lw=5, alpha=0.6, zorder=3,
                   solid_capstyle="butt")
        ax_xy.axvline(tasks.PLANE_X, color=CYAN, lw=4, alpha=0.45, zorder=1)


def _label_sample(segment: int | None) -> int:
    """0-based sample at which the background ratings are written: the viapoint sample 300 for a whole
    trajectory (where the rollouts differ most; the original used 300, or 500 in its advanced windows), the
    segment's middle for a segment query (as the original)."""
    if segment is not None:
        first, last = tasks.SEGMENTS[segment]
        return (first + last) // 2 - 1
    return tasks.VIAPOINT_SAMPLE - 1


def _greys(ratings: list[float]) -> list[str]:
    """Grey per background rollout: light for its lowest rating, darker for higher ones."""
    if not ratings:
        return []
    lo, hi = min(ratings), max(ratings)
    span = hi - lo if hi > lo else 1.0
    return [str(round(0.80 - 0.45 * (r - lo) / span, 3)) for r in ratings]


def spread(values, gap: float, low: float = 0.0, high: float = 1.0) -> np.ndarray:
    """Positions as close to ``values`` as a forward and a backward pass allow, at least ``gap`` apart and
    within [low, high] (the gap shrinks when that many do not fit): label de-overlapping along one axis,
    order preserved."""
    values = np.asarray(values, float)
    n = len(values)
    if n == 0:
        return values.copy()
    gap = min(gap, (high - low) / (n - 1)) if n > 1 else gap
    order = np.argsort(values, kind="stable")
    y = np.clip(values[order], low, high)
    for i in range(1, n):
        y[i] = max(y[i], y[i - 1] + gap)
    y[-1] = min(y[-1], high)
    for i in range(n - 2, -1, -1):
        y[i] = min(y[i], y[i + 1] - gap)
    out = np.empty(n)
    out[order] = y
    return out


def _label_ratings(ax, xs: np.ndarray, ys: np.ndarray, texts: list[str], dx: float) -> None:
    """Write ``texts`` next to the points (xs, ys) (data), shifted right by ``dx`` (axes fraction) and spread
    vertically so that no two labels overlap; a thin leader joins each label to its point. Call after the
    axes' limits are final."""
    if not texts:
        return
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    fx = (np.asarray(xs) - x0) / (x1 - x0)
    fy = (np.asarray(ys) - y0) / (y1 - y0)
    ty = spread(fy, gap=0.042, low=0.02, high=0.98)
    fx_text = np.minimum(fx + dx, 0.985)
    fx_text = np.where(fx + dx > 0.985, fx - dx, fx_text)
    stroke = [patheffects.withStroke(linewidth=2.4, foreground="white")]
    for x, y, tx, tyy, text in zip(fx, fy, fx_text, ty, texts):
        ax.annotate(text, (x, y), xycoords="axes fraction", xytext=(tx, tyy), textcoords="axes fraction",
                    fontsize=7.5, color="0.25", va="center", ha="left" if tx > x else "right", zorder=11,
                    path_effects=stroke,
                    arrowprops=dict(arrowstyle="-", color="0.6", lw=0.5, shrinkA=0, shrinkB=1))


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


def _xy_focus(traj: np.ndarray, segment: int | None, background, task: str) -> np.ndarray:
    """Points the x-y panel must show: everything for a whole trajectory; for a segment query only that
    segment of the rollouts, and the reference that lies in it (the viapoint in segment 2, the plane in 4)."""
    sl = slice(None) if segment is None else _segment_span(segment)[2]
    pts = [traj[sl]] + [bg[sl] for bg, _ in background]
    if segment is None or segment == tasks.segment_of(tasks.VIAPOINT_SAMPLE):
        pts.append(np.array([tasks.VIAPOINT]))
    return np.concatenate(pts)


def rating_figure(traj: np.ndarray, segment: int | None, background: list[tuple[np.ndarray, float]], *,
                  task: str, variance: bool, title: str) -> Figure:
    """The rating window's figure for one query (thesis Fig. 6-1 whole trajectory, Fig. 6-2 one segment).

    Parameters
    ----------
    traj : ndarray (800, 2), the rollout to rate.
    segment : 0-based segment to rate, or None for the whole trajectory.
    background : (trajectory (800, 2), rating) of the rollouts rated earlier (for this segment).
    task : "viapoint" or "viapoint_viaplane".
    variance : the reward model uses segment variances: draw the spread (mean +- std).
    title : the figure's title.
    """
    fig, axes = _three_panels()
    ax_xt, ax_yt, ax_xy = axes
    t = time_axis(len(traj))
    sl = slice(None) if segment is None else _segment_span(segment)[2]
    if segment is not None:
        t0, t1, _ = _segment_span(segment)
        for ax in (ax_xt, ax_yt):
            ax.axvspan(t0 - DT, t1, color=RED, alpha=0.07, lw=0, zorder=0)
    for (bg, rating), grey in zip(background, _greys([r for _, r in background])):
        for ax, xs, ys in ((ax_xt, t, bg[:, 0]), (ax_yt, t, bg[:, 1]), (ax_xy, bg[:, 0], bg[:, 1])):
            if segment is not None:  # outside the segment to rate, the earlier rollouts only faintly
                ax.plot(xs, ys, color="0.88", lw=0.7, zorder=1)
            ax.plot(xs[sl], ys[sl], color=grey, lw=0.9, zorder=2)
    if segment is None:
        for ax, xs, ys in ((ax_xt, t, traj[:, 0]), (ax_yt, t, traj[:, 1]), (ax_xy, traj[:, 0], traj[:, 1])):
            ax.plot(xs, ys, color=RED, lw=2.6, zorder=6)
        p = traj[tasks.VIAPOINT_SAMPLE - 1]
        ax_xy.plot([p[0]], [p[1]], "o", color=RED, mec=BLACK, mew=0.9, ms=7, zorder=10)
        for ax, d in ((ax_xt, 0), (ax_yt, 1)):
            ax.plot([tasks.VIAPOINT_SAMPLE * DT], [p[d]], "o", color=RED, mec=BLACK, mew=0.9, ms=6, zorder=10)
    else:
        for ax, xs, ys in ((ax_xt, t, traj[:, 0]), (ax_yt, t, traj[:, 1]), (ax_xy, traj[:, 0], traj[:, 1])):
            ax.plot(xs, ys, color=BLACK, lw=1.0, zorder=5)
            ax.plot(xs[sl], ys[sl], color=RED, lw=3.0, zorder=6, solid_capstyle="round")
    _draw_segment_features(axes, traj, segment, variance)
    draw_references(axes, task)
    _finish_limits(axes, _xy_focus(traj, segment, background, task))
    if segment is not None:
        ax_xy.set_title(f"x\u2013y, segment {segment + 1} (zoomed)", fontsize=9, color="0.35")
    if background:
        k = _label_sample(segment)
        bgs = np.stack([bg for bg, _ in background])
        texts = [f"{r:.1f}" for _, r in background]
        _label_ratings(ax_xt, np.full(len(bgs), t[k]), bgs[:, k, 0], texts, dx=0.045)
        _label_ratings(ax_yt, np.full(len(bgs), t[k]), bgs[:, k, 1], texts, dx=0.045)
        _label_ratings(ax_xy, bgs[:, k, 0], bgs[:, k, 1], texts, dx=0.06)
    fig.suptitle(title, fontsize=11.5, x=0.01, y=0.985, ha="left")
    handles = _legend_handles(task, segment, variance, bool(background))
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), fontsize=8.5, frameon=False,
               ncol=len(handles) if len(handles) <= 5 else (len(handles) + 1) // 2, columnspacing=1.4)
    return fig


def _draw_segment_features(axes, traj: np.ndarray, segment: int | None, variance: bool) -> None:
    ax_xt, ax_yt, ax_xy = axes
    mean, std = segment_stats(traj)
    for s in range(len(tasks.SEGMENTS)) if segment is None else (segment,):
        t0, t1, _ = _segment_span(s)
        tc = (t0 + t1) / 2
        for d, ax in enumerate((ax_xt, ax_yt)):
            if variance:
                ax.fill_between([t0, t1], mean[s, d] - std[s, d], mean[s, d] + std[s, d], color=BLUE, alpha=0.14,
                                lw=0, zorder=4)
            ax.plot([t0, t1], [mean[s, d]] * 2, color=BLUE, lw=1.8, zorder=7)
            ax.plot([tc], [mean[s, d]], "D", color=BLUE, mec="white", mew=0.8, ms=7, zorder=8)
        if variance:
            ax_xy.add_patch(Ellipse((mean[s, 0], mean[s, 1]), 2 * std[s, 0], 2 * std[s, 1], facecolor=BLUE,
                                    alpha=0.14, lw=0, zorder=4))
        if segment is not None:
            ax_xy.axvline(mean[s, 0], color=BLUE, lw=0.9, ls="--", alpha=0.7, zorder=4)
            ax_xy.axhline(mean[s, 1], color=BLUE, lw=0.9, ls="--", alpha=0.7, zorder=4)
        ax_xy.plot([mean[s, 0]], [mean[s, 1]], "D", color=BLUE, mec="white", mew=0.8, ms=7, zorder=8)
        if segment is None:
            ax_xy.annotate(f"S{s + 1}", (mean[s, 0], mean[s, 1]), xytext=(5, -10), textcoords="offset points",
                           fontsize=8, color=BLUE, zorder=8)


def _legend_handles(task: str, segment: int | None, variance: bool, background: bool) -> list:
    h = []
    if segment is None:
        h.append(Line2D([], [], color=RED, lw=2.6, label="rollout to rate"))
        h.append(Line2D([], [], color=RED, marker="o", mec=BLACK, ms=6, ls="none", label="its position at t = 3 s"))
    else:
        h.append(Line2D([], [], color=BLACK, lw=1.0, label="rollout"))
        h.append(Line2D([], [], color=RED, lw=3.0, label=f"segment {segment + 1} to rate"))
    if background:
        h.append(Line2D([], [], color="0.55", lw=1.0, label="rated earlier, with rating (darker = higher)"))
    h.append(Line2D([], [], color=BLUE, lw=1.8, marker="D", ms=6, mec="white", label="segment mean"))
    if variance:
        h.append(Patch(color=BLUE, alpha=0.2, label="segment mean \u00b1 std"))
    h.append(Line2D([], [], color=BLACK, marker="+", ms=12, mew=2.4, ls="none", label="viapoint (t = 3 s)"))
    if task == "viapoint_viaplane":
        h.append(Line2D([], [], color=CYAN, lw=5, alpha=0.6, label="viaplane x = 0.5 m (6-8 s)"))
    return h


def progress_figure(history: list[dict[str, Any]], rated: list[dict[str, Any]], *, task: str,
                    n_updates: int) -> Figure:
    """Learning progress: the current noiseless rollout (x-y), the learning curve, the hand-coded measures.

    ``history`` and ``rated`` are :attr:`Learner.history` and :attr:`Learner.rated`.
    """
    fig = Figure(figsize=(11.0, 3.4), dpi=100)
    ax_xy, ax_curve, ax_err = fig.subplots(1, 3, gridspec_kw={"width_ratios": (1.0, 1.3, 1.0)})
    fig.subplots_adjust(left=0.06, right=0.99, top=0.9, bottom=0.15, wspace=0.3)
    n = len(history)
    for i, h in enumerate(history):
        traj = h["validation_traj"]
        last = i == n - 1
        ax_xy.plot(traj[:, 0], traj[:, 1], color=BLUE if last else "0.7", lw=2.4 if last else 0.8,
                   alpha=1.0 if last else 0.3 + 0.5 * i / max(n - 1, 1), zorder=5 if last else 2)
    for ax, kind in ((ax_xy, "xy"),):
        vx, vy = tasks.VIAPOINT
        ax.plot([vx], [vy], marker="+", color=BLACK, ms=14, mew=2.4, ls="none", zorder=9)
        if task == "viapoint_viaplane":
            ax.axvline(tasks.PLANE_X, color=CYAN, lw=2.2, alpha=0.75, zorder=1)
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

    its = np.array([h["iteration"] for h in history], float)
    if history and "model_return" in history[0]:
        mean = np.array([h["model_return"] for h in history])
        std = np.array([h["model_std"] for h in history])
        ax_curve.fill_between(its, mean - std, mean + std, color=BLUE, alpha=0.18, lw=0, label="\u00b1 std")
        multi = any(r["segment"] is not None for r in rated)
        ax_curve.plot(its, mean, color=BLUE, lw=1.8, marker="o", ms=3,
                      label="reward model return" + (" (sum of the 4 segment GPs)" if multi else ""))
    segs = sorted({r["segment"] for r in rated}, key=lambda s: -1 if s is None else s)
    for s in segs:
        pts = [(r["iteration"], r["rating"]) for r in rated if r["segment"] == s]
        x, y = np.array(pts, float).T
        label = "ratings" if s is None else f"ratings, segment {s + 1}"
        ax_curve.scatter(x, y, s=14, color="0.15" if s is None else SEGMENT_COLOURS[s], alpha=0.75, zorder=4,
                         label=label)
    ax_curve.set_xlim(-0.5, max(n_updates, 1) + 0.5)
    ax_curve.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax_curve.set_xlabel("policy update (ratings at their iteration; 0 = initial)")
    ax_curve.set_ylabel("return / rating")
    ax_curve.set_title("learning curve", fontsize=10)
    ax_curve.legend(fontsize=7.5, loc="best", frameon=False)
    ax_curve.grid(True, color="0.93", lw=0.6)

    if history:
        ax_err.semilogy(its, [max(h["viapoint_distance"], 1e-6) for h in history], color=RED, marker="o", ms=3,
                        label="viapoint distance [m]")
        if task == "viapoint_viaplane":
            ax_err.semilogy(its, [max(h["viaplane_sse"], 1e-8) for h in history], color=CYAN, marker="o", ms=3,
                            label="viaplane SSE [m\u00b2]")
    ax_err.set_xlim(-0.5, max(n_updates, 1) + 0.5)
    ax_err.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax_err.set_xlabel("policy update")
    ax_err.set_title("task measures of the noiseless rollout", fontsize=10)
    ax_err.legend(fontsize=7.5, loc="best", frameon=False)
    ax_err.grid(True, which="both", color="0.93", lw=0.6)
    return fig


def final_figure(traj: np.ndarray, *, task: str, title: str) -> Figure:
    """The session's final noiseless rollout in the three panels, with the references (thesis Figs. 6-8/6-9)."""
    fig, axes = _three_panels((11.0, 3.9), bottom=0.2)
    t = time_axis(len(traj))
    for ax, xs, ys in zip(axes, (t, t, traj[:, 0]), (traj[:, 0], traj[:, 1], traj[:, 1])):
        ax.plot(xs, ys, color=BLUE, lw=2.2, zorder=5)
    p = traj[tasks.VIAPOINT_SAMPLE - 1]
    for ax, xy in zip(axes, ((tasks.VIAPOINT_SAMPLE * DT, p[0]), (tasks.VIAPOINT_SAMPLE * DT, p[1]), p)):
        ax.plot([xy[0]], [xy[1]], "o", color=BLUE, mec=BLACK, mew=0.9, ms=6, zorder=10)
    draw_references(axes, task)
    _finish_limits(axes, _reference_points(traj, task))
    fig.suptitle(title, fontsize=11.5, x=0.01, y=0.985, ha="left")
    handles = [Line2D([], [], color=BLUE, lw=2.2, label="final noiseless rollout"),
               Line2D([], [], color=BLUE, marker="o", mec=BLACK, ms=6, ls="none", label="its position at t = 3 s"),
               Line2D([], [], color=BLACK, marker="+", ms=12, mew=2.4, ls="none", label="viapoint (t = 3 s)")]
    if task == "viapoint_viaplane":
        handles.append(Line2D([], [], color=CYAN, lw=5, alpha=0.6, label="viaplane x = 0.5 m (6-8 s)"))
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), fontsize=8.5, frameon=False,
               ncol=len(handles))
    return fig


def final_title(session: str, result, task: str) -> str:
    """Title of a session's final figure: its chapter-6 measures."""
    parts = [f"distance to the viapoint {result.viapoint_distance:.2e} m"]
    if task == "viapoint_viaplane":
        parts.append(f"viaplane SSE {result.viaplane_sse:.2e} m\u00b2")
    parts.append(f"{result.n_queries} queries")
    return f"Session {session}: final noiseless rollout \u00b7 " + " \u00b7 ".join(parts)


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


def _show_png(out: widgets.Output, png: bytes, alt: str, width: int = 1100) -> None:
    """Replace what ``out`` shows by one PNG, atomically (clear_output(wait=True) + display, no flicker),
    displayed ``width`` px wide (the figures are 11 in at 100 dpi, rendered at :data:`SCALE`)."""
    out.outputs = ({"output_type": "display_data", "metadata": {"image/png": {"width": width}},
                    "data": {"image/png": base64.b64encode(png).decode("ascii"), "text/plain": alt}},)


def _show_html(out: widgets.Output, text: str, plain: str) -> None:
    out.outputs = ({"output_type": "display_data", "metadata": {}, "data": {"text/html": text, "text/plain": plain}},)


def question(task: str, segment: int | None) -> str:
    """What the expert is asked (HTML), for a whole trajectory or one segment of the ``task``."""
    point = "pass the viapoint <b>+</b> at t = 3 s"
    plane = "stay on the viaplane x = 0.5 m (<span style='color:#00a0b4'><b>cyan</b></span>) from 6 to 8 s"
    if segment is None:
        goal = point if task == "viapoint" else f"{point} and {plane}"
        return f"How well does the <span style='color:{RED}'><b>red rollout</b></span> {goal}?"
    red = f"<span style='color:{RED}'><b>segment {segment + 1}</b></span>"
    if segment == tasks.segment_of(tasks.VIAPOINT_SAMPLE):
        return f"How well does the red {red} {point}?"
    if task == "viapoint_viaplane" and segment == tasks.segment_of(tasks.PLANE_SAMPLES[0]):
        return f"How well does the red {red} {plane}?"
    return (f"The red {red} holds no objective of this task (the thesis's expert rated such segments 0); "
            f"rate it as you judge.")


# -- results ---------------------------------------------------------------------------------------------------
def results_table_html(summary: dict[str, Any], task: str) -> str:
    """The chapter-6 measures (thesis Tables 6-3, 6-5, 6-7) of one session as an HTML table."""
    rows = [("Distance viapoint", f"{summary['viapoint_distance']:.2e}", "m")]
    if task == "viapoint_viaplane":
        rows.append(("SSE viaplane", f"{summary['viaplane_sse']:.2e}", "m\u00b2"))
    rows += [("Initial number expert queries", str(summary["n_initial_queries"]), "-"),
             ("Number expert queries (incl. initial)", str(summary["n_queries"]), "-"),
             ("Rollouts simulated", str(summary["n_rollouts"]), "-")]
    per = ", ".join(f"{k}: {v}" for k, v in summary["queries_per_segment"].items())
    body = "".join(f"<tr><td style='text-align:left;padding:2px 12px 2px 0'>{html.escape(a)}</td>"
                   f"<td style='text-align:right;padding:2px 12px'><b>{b}</b></td><td>{c}</td></tr>"
                   for a, b, c in rows)
    return (f"<table style='border-collapse:collapse;font-size:13px'><tr><th style='text-align:left'>Measure</th>"
            f"<th style='text-align:right;padding:2px 12px'>value</th><th>unit</th></tr>{body}</table>"
            f"<div style='font-size:12px;color:#555'>queries: {html.escape(per)}</div>")


def save_results(session: str, result, *, folder: str | Path | None = None) -> dict[str, Path]:
    """Write a session's results: ``<report>/sessions/<session>.json`` and its figures (PNG).

    The interactive window (at the end) and the headless replay (``interactive=False``) both call this, so
    they write the same files. Returns the paths written.
    """
    folder = paths.ensure(Path(folder) if folder else paths.report_dir() / "sessions")
    cfg = result.config
    task = cfg["task"]["task"]
    summary = sessions.results_summary(result)
    record = {
        "session": session,
        "config": cfg,
        "results": summary,
        "final_p300": [float(v) for v in result.final_traj[tasks.VIAPOINT_SAMPLE - 1]],
        "learning_curve": [{k: _plain(h[k]) for k in ("iteration", "n_queries", "n_rollouts", "true_return",
                                                         "viapoint_distance", "viaplane_sse", "model_return",
                                                         "model_std") if k in h} for h in result.history],
        "queries": [{k: _plain(v) for k, v in q.items()} for q in result.queries],
    }
    out = {"json": folder / f"{session}.json", "trajectory": folder / f"{session}-trajectory.png",
           "progress": folder / f"{session}-progress.png"}
    out["json"].write_text(json.dumps(record, indent=1, allow_nan=False) + "\n")
    out["trajectory"].write_bytes(figure_png(final_figure(result.final_traj, task=task,
                                                          title=final_title(session, result, task))))
    rated = [dict(q) for q in result.queries]
    out["progress"].write_bytes(figure_png(progress_figure(list(result.history), rated, task=task,
                                                           n_updates=cfg["pibb"]["n_updates"])))
    return out


def _plain(v: Any) -> Any:
    """A JSON-able scalar: numpy scalars as Python ones, NaN and infinity as None."""
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


# -- the window ------------------------------------------------------------------------------------------------
class RatingWindow:
    """The rating window of one session (see the module docstring).

    Parameters
    ----------
    session : a writable :class:`~sarl_lib.sessions.Session`.
    learner : the session's learner; by default rebuilt from the log (:func:`sarl_lib.sessions.replay`), so
        a reopened session resumes at the query where it stopped.
    double_click_guard : seconds after a new query appears during which a Rate/Undo click is ignored (a
        double click would otherwise rate the next query unseen: the second click waits in the kernel's
        queue while the first one runs).
    clock : time source for the guard (tests pass a fake).
    results_folder : where :func:`save_results` writes at the end (default ``report/sessions``).

    Attributes
    ----------
    widget : the :class:`ipywidgets.VBox` to display.
    query : the query shown (None when the session is finished).
    message_text : the last message shown (plain text), for tests and logs.
    """

    def __init__(self, session: Session, learner=None, *, double_click_guard: float = 0.4,
                 clock: Callable[[], float] = time.monotonic, results_folder: str | Path | None = None) -> None:
        if session.readonly:
            raise SessionError(f"session {session.name!r} is open read-only; open it writable to rate")
        self.session = session
        self.cfg = session.learner_config()
        self.task = self.cfg.task.task
        self.scale: RatingScale = session.header.scale
        self.double_click_guard = float(double_click_guard)
        self.clock = clock
        self.results_folder = results_folder
        self.learner = learner if learner is not None else sessions.replay(session)
        self.query = None
        self.result = None
        self.message_text = ""
        self._broken: str | None = None
        self._shown_at = -math.inf
        self._history_shown = -1
        self._build_widgets()
        self._show_current()
        n = len(session.effective)
        if n:
            self._say("info", f"Resumed session {session.name!r}: {n} rating(s) replayed from "
                              f"{paths.relative(session.path)}.")

    # -- widgets ------------------------------------------------------------------------------------------------
    def _build_widgets(self) -> None:
        sc = self.scale
        self.title = widgets.HTML(self._title_html()).add_class("sarl-title")
        self.counters = widgets.HTML().add_class("sarl-counters")
        self.plot = widgets.Output().add_class("sarl-plot")
        self.slider = widgets.FloatSlider(
            value=round((sc.low + sc.high) / 2 / sc.step) * sc.step, min=sc.low, max=sc.high, step=sc.step,
            continuous_update=False, readout=True, readout_format=".1f", description="Rating",
            layout=widgets.Layout(width="520px"), style={"description_width": "55px"}).add_class("sarl-slider")
        self.rate_button = widgets.Button(description="Rate", button_style="primary", icon="check",
                                          tooltip="Record the slider's rating for this query",
                                          layout=widgets.Layout(width="110px")).add_class("sarl-rate")
        self.undo_button = widgets.Button(description="Undo last rating", button_style="warning", icon="undo",
                                          tooltip="Take back the last rating (logged as an undo event)",
                                          layout=widgets.Layout(width="160px")).add_class("sarl-undo")
        scale_hint = widgets.HTML(f"<span style='color:#666;font-size:12px'>{sc.low:g} = bad &hellip; "
                                  f"{sc.high:g} = good</span>")
        self.question = widgets.HTML().add_class("sarl-question")
        self.message = widgets.HTML().add_class("sarl-message")
        self.progress = widgets.Output().add_class("sarl-progress")
        self.results = widgets.Output().add_class("sarl-results")
        self.rate_button.on_click(self._on_rate)
        self.undo_button.on_click(self._on_undo)
        controls = widgets.HBox([self.slider, scale_hint, self.rate_button, self.undo_button],
                                layout=widgets.Layout(align_items="center"))
        self.widget = widgets.VBox(
            [self.title, self.counters, self.plot, self.question, controls, self.message, self.results,
             self.progress],
            layout=widgets.Layout(border="1px solid #ddd", padding="8px")).add_class("sarl-window")

    def _ipython_display_(self) -> None:  # pragma: no cover - exercised in the browser test
        from IPython.display import display

        display(self.widget)

    def _title_html(self) -> str:
        h, cfg = self.session.header, self.cfg
        proto = sessions.MANUAL_PROTOCOLS.get(h.protocol)
        what = proto.title if proto else f"{self.task}, {cfg.reward} GP"
        return (f"<div style='font-size:15px'><b>Rating session <code>{html.escape(h.session)}</code></b> "
                f"&middot; {html.escape(what)} &middot; &lambda;<sub>a</sub> = {cfg.tol:g} &middot; seed {h.seed}"
                f"</div><div style='font-size:11px;color:#777'>log: {html.escape(paths.relative(self.session.path))}"
                f"</div>")

    # -- public actions ---------------------------------------------------------------------------------------
    def rate(self, value: Any = None) -> None:
        """Rate the shown query with ``value`` (default: the slider's value), then show the next query.

        The rating is logged and fsynced first, then told to the learner (which simulates up to its next
        query). Raises :class:`SessionError` / ``ValueError`` naming the bad value for NaN, infinity, a value
        outside the scale, or when the shown query is not the pending one; nothing is logged then.
        """
        value = self.slider.value if value is None else value
        q = self.query
        if self._broken:
            raise SessionError(f"the learner failed on the last rating ({self._broken}); press Undo to take "
                               f"that rating back (it is in the log)")
        if q is None:
            raise SessionError("the session is finished: there is nothing left to rate (Undo reopens the last query)")
        rating = self.scale.check(value)
        pending = self.learner.ask()
        if pending is None or pending.index != q.index:
            raise SessionError(f"query index {q.index} is not pending (the learner waits for "
                               f"{'nothing' if pending is None else f'query index {pending.index}'}); nothing was logged")
        event = self.session.log_rating(q.describe(), rating)
        self._say("busy", f"Rating {rating:g} for query {q.index + 1} saved (log event {event.n}). Simulating\u2026")
        self._set_enabled(False)
        try:
            with sessions.one_blas_thread():
                self.learner.tell(rating, query_index=q.index)
        except ValueError as exc:  # refused by the learner: take the logged rating back, visibly
            self.session.log_undo(reason=f"refused by the learner: {exc}")
            self.learner = sessions.replay(self.session)
            self._show_current()
            raise SessionError(f"the learner refused rating {rating!r}: {exc}; it was taken back (undo event)") from None
        except Exception as exc:
            self._broken = f"{type(exc).__name__}: {exc}"
            self._set_enabled(True)
            self.rate_button.disabled = True
            raise
        self._show_current()
        self._say("ok", f"Saved: query {q.index + 1} rated {rating:g} (log event {event.n}).")

    def undo(self) -> None:
        """Take back the last rating in effect: log an undo event, rebuild the learner, show that query again."""
        effective = self.session.effective
        if not effective:
            raise SessionError("nothing to undo: no rating is in effect")
        last = effective[-1]
        self.session.log_undo()
        self._set_enabled(False)
        self._say("busy", f"Undo of query {last.query + 1} (rating {last.rating:g}) saved; replaying "
                          f"{len(effective) - 1} rating(s)\u2026")
        self.learner = sessions.replay(self.session)
        self._broken = None
        self.slider.value = last.rating
        self._show_current()
        self._say("ok", f"Undone: query {last.query + 1} (was rated {last.rating:g}) is shown again.")

    # -- callbacks (never raise into the kernel: show the message) ---------------------------------------------
    def _on_rate(self, _button=None) -> None:
        self._guarded(self.rate)

    def _on_undo(self, _button=None) -> None:
        self._guarded(self.undo)

    def _guarded(self, action: Callable[[], None]) -> None:
        since = self.clock() - self._shown_at
        if since < self.double_click_guard:
            self._say("warn", f"Click ignored: this query appeared only {since:.2f} s ago (a double click?). "
                              f"Click again to act on it.")
            self._shown_at = -math.inf
            return
        try:
            action()
        except (SessionError, ValueError) as exc:
            self._say("error", f"Refused: {exc}")
        except Exception as exc:  # a failure in the learner or on disk: show it, keep the log as it is
            hint = (" Your last rating is saved in the log; press Undo to take it back and go on." if self._broken
                    else "")
            self._say("error", f"Error: {type(exc).__name__}: {exc}. The log keeps every rating saved so far."
                               f"{hint}\nDetails: {traceback.format_exc(limit=3)}")
        finally:
            if self._broken is None:
                self._set_enabled(True)

    # -- display ------------------------------------------------------------------------------------------
    def _set_enabled(self, on: bool) -> None:
        self.rate_button.disabled = not on or self.query is None
        self.undo_button.disabled = not on or not self.session.effective
        self.slider.disabled = not on or self.query is None

    def _say(self, kind: str, text: str) -> None:
        colour = {"ok": "#1b7f3b", "info": "#333", "busy": "#8a6d00", "warn": "#b35c00", "error": "#b00020"}[kind]
        self.message_text = text
        body = html.escape(text).replace("\n", "<br>")
        self.message.value = f"<div style='color:{colour};font-size:13px;white-space:pre-wrap'>{body}</div>"

    def _show_current(self) -> None:
        """Show the pending query (or the results), the counters and, after a policy update, the progress."""
        L = self.learner
        self.query = q = L.ask()
        self.counters.value = self._counters_html(q)
        if len(L.history) != self._history_shown:
            self._history_shown = len(L.history)
            if L.history:
                fig = progress_figure(L.history, L.rated, task=self.task, n_updates=self.cfg.pibb.n_updates)
                _show_png(self.progress, figure_png(fig), f"learning progress after {len(L.history)} record(s)")
            else:
                self.progress.outputs = ()
        if q is None:
            self._show_results()
        else:
            self.results.outputs = ()
            self._draw_query(q)
        self._set_enabled(True)
        self._shown_at = self.clock()

    def _draw_query(self, q) -> None:
        if q.segment is None:
            background = [(r["traj"], r["rating"]) for r in self.learner.rated if r["segment"] is None]
            what = f"rate the whole trajectory (rollout id {q.rollout_id})"
        else:
            background = [(r["traj"], r["rating"]) for r in self.learner.rated if r["segment"] == q.segment]
            t0, t1, _ = _segment_span(q.segment)
            what = f"rate segment {q.segment + 1} (t = {t0 - DT:.0f}\u2013{t1:.0f} s) (rollout id {q.rollout_id})"
        title = f"Query {q.index + 1}: {what}"
        self.question.value = f"<div style='font-size:14px;margin:2px 0 4px 0'>{question(self.task, q.segment)}</div>"
        fig = rating_figure(q.traj, q.segment, background, task=self.task, variance=self.cfg.variance_features,
                            title=title)
        _show_png(self.plot, figure_png(fig), f"rating window, query {q.index}")
        self.shown = {"query": q.index, "rollout": q.rollout_id, "segment": q.segment, "n_background": len(background)}

    def _counters_html(self, q) -> str:
        L, cfg = self.learner, self.cfg
        n_updates = cfg.pibb.n_updates
        n_eff = len(self.session.effective)
        n_undone = sum(isinstance(e, sessions.UndoEvent) for e in self.session.events)
        if q is None:
            head = f"<b>Finished</b> after {n_eff} queries"
            where = f"{n_updates} of {n_updates} policy updates done"
        else:
            head = f"<b>Query {q.index + 1}</b> <span style='color:#777'>(index {q.index})</span>"
            if q.iteration == 0:
                per = 1 if q.segment is None else len(tasks.SEGMENTS)
                where = (f"initial demonstrations ({q.index // per + 1} of {cfg.n_initial}"
                         + (")" if q.segment is None else f", segment {q.segment + 1} of 4)")
                         + f" &middot; iteration 0 of {n_updates}")
            else:
                where = f"iteration {q.iteration} of {n_updates}"
        undone = f" ({n_undone} undone)" if n_undone else ""
        return (f"<div style='font-size:14px'>{head} &middot; {where} &middot; rollouts used {L.n_rollouts} "
                f"&middot; ratings in the log {n_eff}{undone}</div>")

    def _show_results(self) -> None:
        from sarl_lib.learner import TrialResult

        self.result = result = TrialResult.from_learner(self.learner)
        summary = sessions.results_summary(result)
        if self.session.done is None:
            self.session.log_done(result.n_queries, result.viapoint_distance, result.viaplane_sse)
        written = save_results(self.session.name, result, folder=self.results_folder)
        self.written = written
        _show_html(self.results, "<h4 style='margin:6px 0'>Session results (thesis chapter 6)</h4>"
                   + results_table_html(summary, self.task)
                   + f"<div style='font-size:11px;color:#777'>written to "
                     f"{html.escape(paths.relative(written['json']))}</div>", json.dumps(summary))
        fig = final_figure(result.final_traj, task=self.task, title=final_title(self.session.name, result, self.task))
        _show_png(self.plot, figure_png(fig), "final noiseless rollout")
        self.question.value = "<div style='font-size:14px'>The session is finished: every policy update is done.</div>"
        self.shown = {"query": None}


# -- entry points for the notebook ---------------------------------------------------------------------------
def open_rating(session: str, protocol: str, *, seed: int = 0, n_updates: int | None = None,
                ratings_dir: str | Path | None = None, scale: RatingScale = RatingScale(),
                double_click_guard: float = 0.4, results_folder: str | Path | None = None,
                clock: Callable[[], float] = time.monotonic) -> RatingWindow:
    """Create session ``session`` for manual protocol ``protocol`` -- or resume it if its log exists.

    Resuming refuses when the stored configuration differs from the one ``protocol``, ``seed`` and
    ``n_updates`` give (pick a new session name for a new experiment).
    """
    path = sessions.session_path(session, ratings_dir)
    cfg = sessions.manual_config(protocol, seed=seed, n_updates=n_updates)
    if path.exists():
        s = Session.open(path)
        try:
            _check_same_experiment(s, protocol, cfg, scale)
        except SessionError:
            s.close()
            raise
    else:
        s = Session.create(path, cfg, protocol=protocol, scale=scale)
    return RatingWindow(s, double_click_guard=double_click_guard, results_folder=results_folder, clock=clock)


def _check_same_experiment(s: Session, protocol: str, cfg, scale: RatingScale) -> None:
    """Refuse to resume ``s`` as a different experiment: protocol, seed, number of updates or scale.

    The rest of the config is the session's own (stored in its header, used by the replay), even if the
    library's defaults have changed since it was recorded.
    """
    h = s.header
    stored = h.learner_config()
    diffs = []
    if h.protocol != protocol:
        diffs.append(f"protocol {h.protocol!r} (asked: {protocol!r})")
    if stored.seed != cfg.seed:
        diffs.append(f"seed {stored.seed!r} (asked: {cfg.seed!r})")
    if stored.pibb.n_updates != cfg.pibb.n_updates:
        diffs.append(f"n_updates {stored.pibb.n_updates!r} (asked: {cfg.pibb.n_updates!r})")
    if h.scale != scale:
        diffs.append(f"scale {h.scale} (asked: {scale})")
    if diffs:
        raise SessionError(f"session {h.session!r} exists with a different experiment: " + "; ".join(diffs)
                           + ". Resume it with its own settings, or choose a new session name")


def launcher(*, ratings_dir: str | Path | None = None, n_updates: int | None = None,
             double_click_guard: float = 0.4) -> widgets.VBox:
    """A small form to choose the experiment (one of the six manual protocols) and a session name, then
    open its rating window below (new, or resumed when the name exists)."""
    options = [(p.title, p.name) for p in sessions.MANUAL_PROTOCOLS.values()]
    protocol = widgets.Dropdown(options=options, description="Experiment", layout=widgets.Layout(width="640px"),
                                style={"description_width": "90px"})
    name = widgets.Text(value="", placeholder="e.g. alice-viapoint-single-1", description="Session",
                        layout=widgets.Layout(width="420px"), style={"description_width": "90px"})
    seed = widgets.BoundedIntText(value=0, min=0, max=2**31 - 1, description="Seed",
                                  layout=widgets.Layout(width="200px"), style={"description_width": "90px"})
    updates = widgets.BoundedIntText(value=n_updates or 49, min=1, max=500, description="Updates",
                                     layout=widgets.Layout(width="200px"), style={"description_width": "90px"})
    start = widgets.Button(description="Start / resume", button_style="primary", icon="play")
    note = widgets.HTML()
    area = widgets.Output()
    existing = sorted(p.stem for p in Path(ratings_dir or paths.RATINGS).glob("*.jsonl"))
    if existing:
        note.value = "<span style='color:#666'>existing sessions: " + html.escape(", ".join(existing)) + "</span>"

    def go(_b) -> None:
        try:
            window = open_rating(name.value.strip(), protocol.value, seed=seed.value, n_updates=updates.value,
                                 ratings_dir=ratings_dir, double_click_guard=double_click_guard)
        except (SessionError, ValueError) as exc:
            note.value = f"<span style='color:#b00020'>Refused: {html.escape(str(exc))}</span>"
            return
        note.value = ""
        area.outputs = ()
        with area:
            from IPython.display import display

            display(window.widget)
        form.window = window

    start.on_click(go)
    form = widgets.VBox([protocol, widgets.HBox([name, seed, updates]), start, note, area])
    form.window = None
    return form
