"""Trajectory figures, and the primitives every trajectory plot draws with.

The primitives -- :func:`time_axis`, :func:`three_panels`, :func:`draw_task`, :func:`draw_trajectories` --
are shared by the report's figures and the rating window (:mod:`sarl_lib.rating`), which adds only its
own query and progress layouts.

Time axis: sample k (1-based) is the state after the k-th control period, so it is drawn at
t_k = k * dt (facts §1.4, §9.3 item 9): the viapoint sample 300 sits at t = 3.00 s and the viaplane samples
601..800 span 6.01..8.00 s. (The original plotted sample k at (k - 1) dt.)

All figure functions return a :class:`matplotlib.figure.Figure`; :func:`save` writes it to
``report/figures/<name>.png`` (and ``.pdf``) through :func:`sarl_lib.files.atomic_write`.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Mapping

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from sarl_lib import files, paths, tasks
from sarl_lib.figures import style
from sarl_lib.figures.style import METHOD_COLOURS
from sarl_lib.tasks import DT, N_SAMPLES

PANEL_LABELS = (
    ("t [s]", "tool position x [m]"),
    ("t [s]", "tool position y [m]"),
    ("tool position x [m]", "tool position y [m]"),
)


def time_axis(n: int = N_SAMPLES, dt: float = DT) -> np.ndarray:
    """``(n,)`` times t_k = k dt of samples k = 1..n."""
    return dt * np.arange(1, n + 1)


def three_panels(
    height: float | None = None, *, figsize: tuple[float, float] | None = None, bottom: float = 0.22
):
    """A figure with the x–t, y–t and x–y trajectory panels.

    As the original's trajectory plots (facts §7.3). By default a pyplot figure at the report's width
    (:func:`style.subplots`, ``height`` inches). With ``figsize`` (inches) a
    :class:`~matplotlib.figure.Figure` outside pyplot at 100 dpi with a fixed layout whose ``bottom`` margin
    (a fraction of the height) leaves room for a legend, as the rating window draws it: constrained layout
    would double its render time, and the kernel never shows such a figure by itself.
    """
    if figsize is None:
        fig, axes = style.subplots(1, 3, height=height)
    else:
        fig = Figure(figsize=figsize, dpi=100)
        axes = fig.subplots(1, 3, gridspec_kw={"width_ratios": (1.12, 1.12, 1.0)})
        fig.subplots_adjust(left=0.06, right=0.98, top=0.87, bottom=bottom, wspace=0.27)
    for ax, (xl, yl) in zip(axes, PANEL_LABELS):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    return fig, axes


#: How the references are drawn (:func:`draw_task`); legends that name them use the same styles.
VIAPOINT_STYLE = dict(color=style.VIAPOINT_COLOUR, marker="+", markersize=14, mew=2, linestyle="none")
VIAPLANE_STYLE = dict(color=style.VIAPLANE_COLOUR, lw=2.5)


def draw_task(axes, task: str, *, start=None, goal=None, dt: float = DT) -> None:
    """The task's references in the x–t, y–t and x–y ``axes``.

    A panel given as None is skipped. The viapoint '+' (t = 3 s) in every panel, the viaplane x = 0.5 over its
    samples for the viaplane task, and optionally the start and goal of the movement.
    """
    ax_xt, ax_yt, ax_xy = axes
    vx, vy = tasks.VIAPOINT
    tv = tasks.VIAPOINT_SAMPLE * dt
    for ax, x, y, label in (
        (ax_xt, tv, vx, "reference viapoint"),
        (ax_yt, tv, vy, None),
        (ax_xy, vx, vy, None),
    ):
        if ax is not None:
            ax.plot([x], [y], label=label, zorder=5, **VIAPOINT_STYLE)
    if task == "viapoint_viaplane":
        first, last = tasks.PLANE_SAMPLES
        t_plane = dt * np.arange(first, last + 1)
        if ax_xt is not None:
            ax_xt.plot(
                t_plane,
                np.full_like(t_plane, tasks.PLANE_X),
                label="reference viaplane",
                zorder=5,
                **VIAPLANE_STYLE,
            )
        if ax_xy is not None:
            ax_xy.axvline(tasks.PLANE_X, color=style.VIAPLANE_COLOUR, lw=1.5, ls="--", zorder=1)
    _draw_ends(axes, start, goal, N_SAMPLES * dt)


def _draw_ends(axes, start, goal, t_end: float) -> None:
    """The start and goal markers of :func:`draw_task`, where given.

    The start at t = 0, the goal at t = ``t_end``.
    """
    for point, name, marker, t in ((start, "start", "o", 0.0), (goal, "goal", "s", t_end)):
        if point is None:
            continue
        marker_kw = dict(marker=marker, color="0.3", linestyle="none", zorder=5)
        axes[0].plot([t], [point[0]], **marker_kw)
        axes[1].plot([t], [point[1]], **marker_kw)
        axes[2].plot([point[0]], [point[1]], label=name, **marker_kw)


def draw_trajectories(
    axes, trajs: np.ndarray, *, label: str | None = None, color=None, dt: float = DT, **line
) -> None:
    """Each trajectory in the three panels.

    ``trajs (n, 800, 2)`` or one ``(800, 2)``.
    """
    trajs = np.asarray(trajs, float)
    trajs = trajs[None] if trajs.ndim == 2 else trajs
    t = time_axis(trajs.shape[1], dt)
    for i, traj in enumerate(trajs):
        kw = dict(color=color, label=label if i == 0 else None, **line)
        axes[0].plot(t, traj[:, 0], **kw)
        axes[1].plot(t, traj[:, 1], **kw)
        axes[2].plot(traj[:, 0], traj[:, 1], **kw)


def draw_mean_std(axes, trajs: np.ndarray, *, label: str, color, dt: float = DT, alpha: float = 0.3) -> None:
    """Mean ± std (N - 1) of the trials ``trajs (n, 800, 2)``.

    Thesis Fig. 6-3 style. In the x–y panel the band is vertical (± std of y) around the mean path, as in the
    original (facts §7.3).
    """
    trajs = np.asarray(trajs, float)
    mean = trajs.mean(axis=0)
    std = trajs.std(axis=0, ddof=1) if len(trajs) > 1 else np.zeros_like(mean)
    t = time_axis(trajs.shape[1], dt)
    for ax, x, m, s in (
        (axes[0], t, mean[:, 0], std[:, 0]),
        (axes[1], t, mean[:, 1], std[:, 1]),
        (axes[2], mean[:, 0], mean[:, 1], std[:, 1]),
    ):
        if np.any(s > 0):  # no band for one trial or identical trials
            ax.fill_between(x, m - s, m + s, color=color, alpha=alpha, lw=0, label=f"std {label}")
        ax.plot(x, m, color=color, lw=1.8, label=f"average {label}")


def task_figure(
    task: str,
    trajs: np.ndarray | None = None,
    *,
    label: str = "trajectory",
    start=None,
    goal=None,
    title: str | None = None,
):
    """The task in the three panels, with optional example trajectories.

    Thesis Figs. 1-2 / 1-3: the viapoint (and viaplane); examples such as the initial policy theta = 0 on the
    arm.
    """
    fig, axes = three_panels()
    if trajs is not None:
        draw_trajectories(axes, trajs, label=label, color=style.method_colour(label, "#333333"), lw=1.5)
    draw_task(axes, task, start=start, goal=goal)
    axes[2].set_aspect("equal", adjustable="datalim")
    merged_legend(axes)
    if title:
        fig.suptitle(title)
    return fig


def detour_figure(trajs: np.ndarray, *, start, goal, title: str | None = None):
    """PI^BB's final trajectories beside the straight path via the viapoint.

    Thesis Fig. 1-1: PI^BB on the bare viapoint return; the straight path start -> viapoint -> goal is the
    shortest that meets the task.
    """
    fig, axes = three_panels()
    draw_trajectories(
        axes, trajs, label="learned trajectories (PI^BB)", color=METHOD_COLOURS["pibb"], lw=1.2, alpha=0.8
    )
    path = np.array([start, tasks.VIAPOINT, goal])
    axes[2].plot(path[:, 0], path[:, 1], color="0.4", ls="--", lw=1.2, label="straight path via the viapoint")
    draw_task(axes, "viapoint", start=start, goal=goal)
    axes[2].set_aspect("equal", adjustable="datalim")
    merged_legend(axes)
    if title:
        fig.suptitle(title)
    return fig


def trajectory_summary(
    groups: Mapping[str, np.ndarray],
    task: str,
    *,
    colours: Mapping[str, str] | None = None,
    title: str | None = None,
):
    """Mean ± std of each group's final trajectories, with the task.

    Groups are ``label -> (n, 800, 2)``: the original's ``trajectory_*_sum`` figures (thesis Figs. 6-3, 6-4,
    6-13, 6-14).

    A group's colour is ``colours[label]`` if given, else its method's (:func:`style.method_colour`).
    """
    fig, axes = three_panels()
    for label, trajs in groups.items():
        colour = (colours or {}).get(label) or style.method_colour(label)
        draw_mean_std(axes, trajs, label=label, color=colour)
    draw_task(axes, task)
    merged_legend(axes)
    if title:
        fig.suptitle(title)
    return fig


def trajectories_figure(trajs: Mapping[str, np.ndarray], task: str = "viapoint", *, title: str | None = None):
    """The final noiseless rollout of each run in the three panels.

    Runs are ``label -> (800, 2)``, with the task's references (one run each, so no band: compare thesis Figs.
    6-3 / 6-4 for 20 runs). Each run has its method's colour (:func:`style.method_colour` of its label).
    """
    fig, axes = three_panels()
    for label, traj in trajs.items():
        draw_trajectories(axes, traj, label=label, color=style.method_colour(label), lw=1.6)
    draw_task(axes, task)
    axes[2].set_aspect("equal", adjustable="datalim")
    merged_legend(axes)
    if title:
        fig.suptitle(title)
    return fig


def merged_legend(axes) -> None:
    """One legend for the labelled artists of all ``axes``.

    First label wins; outside the panels.
    """
    style.figure_legend(axes[0].figure, axes)


def figure_bytes(fig, suffix: str = "png", dpi: float = 150) -> bytes:
    """``fig`` rendered as ``suffix`` ("png", "pdf") at ``dpi``, as bytes, "PI^BB" typeset
    (:func:`sarl_lib.figures.style.typeset`)."""
    style.typeset(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=dpi, format=suffix)
    return buffer.getvalue()


def save(fig, name: str, *, pdf: bool = True, folder: Path | None = None) -> list[Path]:
    """Write ``fig`` as ``<folder>/<name>.png`` (150 dpi) and ``.pdf``; folder defaults to report/figures.

    Each file is written by :func:`sarl_lib.files.atomic_write`: a crash never leaves half a figure."""
    folder = paths.ensure(Path(folder or paths.figures_dir()))
    return [
        files.atomic_write(folder / f"{name}.{suffix}", figure_bytes(fig, suffix))
        for suffix in (("png", "pdf") if pdf else ("png",))
    ]


def close(fig) -> None:
    """Close a pyplot figure (free its memory)."""
    plt.close(fig)
