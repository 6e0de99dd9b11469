"""Figures of the report (matplotlib; no plotting anywhere else in the library).

Time axis: sample k (1-based) is the state after the k-th control period, so it is drawn at
t_k = k * dt (facts §1.4, §9.3 item 9): the viapoint sample 300 sits at t = 3.00 s and the viaplane samples
601..800 span 6.01..8.00 s. (The original plotted sample k at (k - 1) dt.)

All figure functions return a :class:`matplotlib.figure.Figure`; :func:`save` writes it to
``report/figures/<name>.png`` (and ``.pdf``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from sarl_lib import paths, tasks
from sarl_lib.figures import style
from sarl_lib.figures.style import COLOURS, METHOD_COLOURS
from sarl_lib.tasks import DT, N_SAMPLES

PANEL_LABELS = (
    ("t [s]", "tool position x [m]"),
    ("t [s]", "tool position y [m]"),
    ("tool position x [m]", "tool position y [m]"),
)


def time_axis(n: int = N_SAMPLES, dt: float = DT) -> np.ndarray:
    """``(n,)`` times t_k = k dt of samples k = 1..n."""
    return dt * np.arange(1, n + 1)


def three_panels(height: float | None = None):
    """A figure with the x–t, y–t and x–y panels of the original's trajectory plots (facts §7.3)."""
    fig, axes = style.subplots(1, 3, height=height)
    for ax, (xl, yl) in zip(axes, PANEL_LABELS):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    return fig, axes


def draw_task(axes, task: str, *, start=None, goal=None, dt: float = DT) -> None:
    """Viapoint '+' (t = 3 s) in every panel, the viaplane x = 0.5 over its samples for the viaplane task,
    and optionally the start and goal of the movement."""
    vx, vy = tasks.VIAPOINT
    tv = tasks.VIAPOINT_SAMPLE * dt
    ref = dict(color=style.VIAPOINT_COLOUR, marker="+", markersize=14, mew=2, linestyle="none", zorder=5)
    axes[0].plot([tv], [vx], label="reference viapoint", **ref)
    axes[1].plot([tv], [vy], **ref)
    axes[2].plot([vx], [vy], **ref)
    if task == "viapoint_viaplane":
        first, last = tasks.PLANE_SAMPLES
        t_plane = dt * np.arange(first, last + 1)
        axes[0].plot(
            t_plane,
            np.full_like(t_plane, tasks.PLANE_X),
            color=style.VIAPLANE_COLOUR,
            lw=2.5,
            label="reference viaplane",
            zorder=5,
        )
        axes[2].axvline(tasks.PLANE_X, color=style.VIAPLANE_COLOUR, lw=1.5, ls="--", zorder=1)
    t_end = N_SAMPLES * dt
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
    """Each trajectory of ``trajs (n, 800, 2)`` (or one ``(800, 2)``) in the three panels."""
    trajs = np.asarray(trajs, float)
    trajs = trajs[None] if trajs.ndim == 2 else trajs
    t = time_axis(trajs.shape[1], dt)
    for i, traj in enumerate(trajs):
        kw = dict(color=color, label=label if i == 0 else None, **line)
        axes[0].plot(t, traj[:, 0], **kw)
        axes[1].plot(t, traj[:, 1], **kw)
        axes[2].plot(traj[:, 0], traj[:, 1], **kw)


def draw_mean_std(axes, trajs: np.ndarray, *, label: str, color, dt: float = DT, alpha: float = 0.3) -> None:
    """Mean over trials ± std (N - 1) of ``trajs (n, 800, 2)`` (thesis Fig. 6-3 style). In the x–y panel the
    band is vertical (± std of y) around the mean path, as in the original (facts §7.3)."""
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
    """Thesis Figs. 1-2 / 1-3: the task (viapoint, and viaplane) in the x–t, y–t and x–y panels, with
    optional example trajectories (e.g. the initial policy theta = 0 on the arm)."""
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
    """Thesis Fig. 1-1: final trajectories of PI^BB on the bare viapoint return, beside the straight path
    start -> viapoint -> goal (the shortest path that meets the task)."""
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
    """Mean ± std over trials of the final trajectories of each group (``label -> (n, 800, 2)``), with the
    task references: the original's ``trajectory_*_sum`` figures (thesis Figs. 6-3, 6-4, 6-13, 6-14).

    A group's colour is ``colours[label]`` if given, else its method's (:func:`style.method_colour`)."""
    fig, axes = three_panels()
    for label, trajs in groups.items():
        colour = (colours or {}).get(label) or style.method_colour(label)
        draw_mean_std(axes, trajs, label=label, color=colour)
    draw_task(axes, task)
    merged_legend(axes)
    if title:
        fig.suptitle(title)
    return fig


def learning_curves(
    panels: Mapping[str, Mapping[str, np.ndarray]],
    *,
    ylabel: str = "error = -R_true",
    log: bool = True,
    xlabel: str = "policy update",
    reference: Mapping[str, float] | None = None,
):
    """Learning curves, mean ± std over trials: ``panels[title][label] = (n_trials, n_points)``.

    Each curve has its method's colour (:func:`style.method_colour` of its label). On a log scale the
    band's lower edge is clipped to the smallest positive value of the curves (a mean - std below zero has
    no place on it); no band is drawn for one trial. ``reference[title]`` draws a horizontal dotted line (e.g.
    the thesis's final value) in the thesis's colour.
    """
    fig, axes = style.subplots(1, len(panels), height=4.0, squeeze=False)
    for ax, (title, curves) in zip(axes[0], panels.items()):
        for label, values in curves.items():
            _curve(ax, np.asarray(values, float), label, log)
        if reference and title in reference:
            ax.axhline(
                reference[title], color=METHOD_COLOURS["thesis"], ls=":", lw=1.4, label="thesis (final)"
            )
        if log:
            style.log_axis(ax, "y")
        ax.set_title(title)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, which="major")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    style.figure_legend(fig, axes[0])
    return fig


def _curve(ax, values: np.ndarray, label: str, log: bool) -> None:
    """Mean ± std (N - 1) over the rows of ``values (n_trials, n_points)``, in the colour of ``label``'s method."""
    x = np.arange(values.shape[1])
    mean = values.mean(axis=0)
    colour = style.method_colour(label)
    if len(values) > 1:
        std = values.std(axis=0, ddof=1)
        low = mean - std
        if log:
            positive = values[values > 0]
            low = np.maximum(low, positive.min() if positive.size else 1e-12)
        ax.fill_between(x, low, mean + std, color=colour, alpha=0.25, lw=0, label=f"std {label}")
    ax.plot(x, mean, color=colour, lw=1.8, label=f"average {label} ({len(values)} trials)")


def trajectories_figure(trajs: Mapping[str, np.ndarray], task: str = "viapoint", *, title: str | None = None):
    """The final noiseless rollout of each run (``label -> (800, 2)``) in the x-t, y-t and x-y panels, with
    the task's references (one run each, so no band: compare thesis Figs. 6-3 / 6-4 for 20 runs). Each run
    has its method's colour (:func:`style.method_colour` of its label)."""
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
    """One legend with the labelled artists of all ``axes`` (first label wins), outside the panels."""
    style.figure_legend(axes[0].figure, axes)


def save(fig, name: str, *, pdf: bool = True, folder: Path | None = None) -> list[Path]:
    """Write ``fig`` as ``<folder>/<name>.png`` (150 dpi) and ``.pdf``; folder defaults to report/figures.
    Each file goes to a temporary name first and is then renamed into place."""
    folder = paths.ensure(Path(folder or paths.figures_dir()))
    written = []
    for suffix in ("png", "pdf") if pdf else ("png",):
        final = folder / f"{name}.{suffix}"
        tmp = folder / f".{name}.tmp.{suffix}"
        fig.savefig(tmp, dpi=150, format=suffix)
        tmp.replace(final)
        written.append(final)
    return written


def close(fig) -> None:
    plt.close(fig)


__all__: Sequence[str] = (
    "COLOURS",
    "time_axis",
    "three_panels",
    "draw_task",
    "draw_trajectories",
    "draw_mean_std",
    "task_figure",
    "detour_figure",
    "trajectory_summary",
    "learning_curves",
    "trajectories_figure",
    "save",
    "close",
)
