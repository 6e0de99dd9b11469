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
from matplotlib.ticker import MaxNLocator
import numpy as np

from sarl_lib import paths, tasks
from sarl_lib.tasks import DT, N_SAMPLES
#: Colours of the original's summary plots: SARL results blue, the PI^BB ("RL") result red.
COLOURS = {"sarl": "tab:blue", "rl": "tab:red", "reference": "black", "plane": "black", "grey": "0.75"}
PANEL_LABELS = (("t [s]", "tool position x [m]"), ("t [s]", "tool position y [m]"),
                ("tool position x [m]", "tool position y [m]"))


def time_axis(n: int = N_SAMPLES, dt: float = DT) -> np.ndarray:
    """``(n,)`` times t_k = k dt of samples k = 1..n."""
    return dt * np.arange(1, n + 1)


def three_panels(figsize=(13.0, 3.8)):
    """A figure with the x–t, y–t and x–y panels of the original's trajectory plots (facts §7.3)."""
    fig, axes = plt.subplots(1, 3, figsize=figsize, constrained_layout=True)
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
    ref = dict(color=COLOURS["reference"], marker="+", markersize=14, mew=2, linestyle="none", zorder=5)
    axes[0].plot([tv], [vx], label="reference viapoint", **ref)
    axes[1].plot([tv], [vy], **ref)
    axes[2].plot([vx], [vy], **ref)
    if task == "viapoint_viaplane":
        first, last = tasks.PLANE_SAMPLES
        t_plane = dt * np.arange(first, last + 1)
        axes[0].plot(t_plane, np.full_like(t_plane, tasks.PLANE_X), color=COLOURS["plane"], lw=2.5,
                     label="reference viaplane", zorder=5)
        axes[2].axvline(tasks.PLANE_X, color=COLOURS["plane"], lw=1.5, ls="--", zorder=1)
    t_end = N_SAMPLES * dt
    for point, name, marker, t in ((start, "start", "o", 0.0), (goal, "goal", "s", t_end)):
        if point is None:
            continue
        style = dict(marker=marker, color="0.3", linestyle="none", zorder=5)
        axes[0].plot([t], [point[0]], **style)
        axes[1].plot([t], [point[1]], **style)
        axes[2].plot([point[0]], [point[1]], label=name, **style)


def draw_trajectories(axes, trajs: np.ndarray, *, label: str | None = None, color=None, dt: float = DT,
                      **line) -> None:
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
    for ax, x, m, s in ((axes[0], t, mean[:, 0], std[:, 0]), (axes[1], t, mean[:, 1], std[:, 1]),
                        (axes[2], mean[:, 0], mean[:, 1], std[:, 1])):
        ax.fill_between(x, m - s, m + s, color=color, alpha=alpha, lw=0, label=f"std {label}")
        ax.plot(x, m, color=color, lw=1.8, label=f"average {label}")


def task_figure(task: str, trajs: np.ndarray | None = None, *, label: str = "trajectory", start=None,
                goal=None, title: str | None = None):
    """Thesis Figs. 1-2 / 1-3: the task (viapoint, and viaplane) in the x–t, y–t and x–y panels, with
    optional example trajectories (e.g. the initial policy theta = 0 on the arm)."""
    fig, axes = three_panels()
    if trajs is not None:
        draw_trajectories(axes, trajs, label=label, color=COLOURS["sarl"], lw=1.5)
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
    draw_trajectories(axes, trajs, label="learned trajectories", color=COLOURS["rl"], lw=1.2, alpha=0.8)
    path = np.array([start, tasks.VIAPOINT, goal])
    axes[2].plot(path[:, 0], path[:, 1], color="0.4", ls="--", lw=1.2, label="straight path via the viapoint")
    draw_task(axes, "viapoint", start=start, goal=goal)
    axes[2].set_aspect("equal", adjustable="datalim")
    merged_legend(axes)
    if title:
        fig.suptitle(title)
    return fig


def trajectory_summary(groups: Mapping[str, np.ndarray], task: str, *, colours: Mapping[str, str] | None = None,
                       title: str | None = None):
    """Mean ± std over trials of the final trajectories of each group (``label -> (n, 800, 2)``), with the
    task references: the original's ``trajectory_*_sum`` figures (thesis Figs. 6-3, 6-4, 6-13, 6-14)."""
    fig, axes = three_panels()
    default = [COLOURS["sarl"], COLOURS["rl"], "tab:green", "tab:purple"]
    for i, (label, trajs) in enumerate(groups.items()):
        colour = (colours or {}).get(label, default[i % len(default)])
        draw_mean_std(axes, trajs, label=label, color=colour)
    draw_task(axes, task)
    merged_legend(axes)
    if title:
        fig.suptitle(title)
    return fig


def learning_curves(panels: Mapping[str, Mapping[str, np.ndarray]], *, ylabel: str = "error = -R_true",
                    log: bool = True, xlabel: str = "policy update", reference: Mapping[str, float] | None = None):
    """Learning curves, mean ± std over trials: ``panels[title][label] = (n_trials, n_points)``.

    On a log scale the band's lower edge is clipped to the smallest positive value of the curves (a
    mean - std below zero has no place on it). ``reference[title]`` draws a horizontal dotted line (e.g. the
    thesis's final value).
    """
    fig, axes = plt.subplots(1, len(panels), figsize=(6.0 * len(panels), 4.0), constrained_layout=True,
                             squeeze=False)
    for ax, (title, curves) in zip(axes[0], panels.items()):
        for i, (label, values) in enumerate(curves.items()):
            values = np.asarray(values, float)
            x = np.arange(values.shape[1])
            mean = values.mean(axis=0)
            std = values.std(axis=0, ddof=1) if len(values) > 1 else np.zeros_like(mean)
            low = mean - std
            if log:
                positive = values[values > 0]
                floor = positive.min() if positive.size else 1e-12
                low = np.maximum(low, floor)
            colour = [COLOURS["rl"], COLOURS["sarl"], "tab:green"][i % 3]
            ax.fill_between(x, low, mean + std, color=colour, alpha=0.25, lw=0, label=f"std {label}")
            ax.plot(x, mean, color=colour, lw=1.8, label=f"average {label} ({len(values)} trials)")
        if reference and title in reference:
            ax.axhline(reference[title], color="0.3", ls=":", lw=1.2, label="thesis (final)")
        if log:
            ax.set_yscale("log")
        ax.set_title(title)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, which="both")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.legend(fontsize=8)
    return fig


def expert_convergence_figure(history: Sequence[Mapping], queries: Sequence[Mapping], *, segmented: bool,
                              expert_returns: np.ndarray | None, reference_label: str, ratings_label: str,
                              title: str | None = None):
    """The convergence plot of a human-expert run (thesis Figs. 6-10, 6-11, 6-20, 6-21, 6-29, 6-30): the
    model's return of each validation rollout ± its predictive std against the *expert's* return, with the
    expert's ratings scattered at the update from which they are in the model (the original's manual
    plots, facts §7.3).

    Drawn by :func:`sarl_lib.reward_plots.convergence_figure` with the reference line replaced:
    ``expert_returns`` is ``(n_entries,)`` (whole trajectories) or ``(n_entries, 4)`` (per segment) -- e.g.
    the simulated rater's noise-free rating of each validation rollout -- or None when there is none (a
    person's session), in which case no reference line is drawn.
    """
    from sarl_lib.figures import reward as reward_plots

    history = [dict(h) for h in history]
    for i, h in enumerate(history):
        if expert_returns is None:
            h["true_return"], h["true_segment_returns"] = np.nan, np.full(4, np.nan)
        elif segmented:
            h["true_segment_returns"] = np.asarray(expert_returns[i], float)
        else:
            h["true_return"] = float(expert_returns[i])
    fig = reward_plots.convergence_figure(history, queries=queries, segmented=segmented, title=title)
    panels = fig.axes[:4] if segmented else fig.axes[:1]
    for p, ax in enumerate(panels):
        for line in ax.get_lines():
            if line.get_label() == "true return":
                if expert_returns is None:
                    line.remove()
                else:
                    line.set_label(reference_label)
        rated = [q for q in queries if not segmented or q["segment"] == p]
        if rated:
            ax.scatter([q["iteration"] for q in rated], [q["rating"] for q in rated], s=16, facecolors="none",
                       edgecolors="k", linewidths=0.8, zorder=4, label=f"{ratings_label} ({len(rated)})")
        ax.legend(fontsize=7, loc="center right")
    return fig


def merged_legend(axes) -> None:
    """One legend in the last panel with the labelled artists of all ``axes`` (first label wins)."""
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    axes[-1].legend(handles, labels, fontsize=8, loc="best")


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


__all__: Sequence[str] = ("time_axis", "three_panels", "draw_task", "draw_trajectories", "draw_mean_std",
                          "task_figure", "detour_figure", "trajectory_summary", "learning_curves",
                          "expert_convergence_figure", "save", "close")
