"""Chapter 8's figures: final accuracy against expert ratings per variant, per-segment query shares, and
learning curves, each as mean ± standard error over trials (the question is whether variants differ, so
the uncertainty of the mean is drawn, not the trial-to-trial spread).

Inputs are plain arrays keyed by panel title and variant label; :func:`sarl_lib.figures.trajectories.save`
writes them.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np


def _colour(i: int):
    return plt.get_cmap("tab10")(i % 10)


def _grid(n: int, height: float):
    """``n`` panels, two per row; the unused last one is hidden. Returns (fig, flat list of n axes)."""
    rows, cols = (n + 1) // 2, min(n, 2)
    fig, axes = plt.subplots(rows, cols, figsize=(6.0 * cols, height * rows), constrained_layout=True, squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def mean_se(values: Sequence[float] | np.ndarray, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard error (std with N - 1, over sqrt N; 0 for one value) along ``axis``."""
    a = np.asarray(values, float)
    n = a.shape[axis]
    se = a.std(axis=axis, ddof=1) / np.sqrt(n) if n > 1 else np.zeros_like(a.mean(axis=axis))
    return a.mean(axis=axis), se


def accuracy_vs_ratings(panels: Mapping[str, Mapping[str, tuple[Sequence[float], Sequence[float]]]], *,
                        ylabel: str, title: str = "", log: bool = True):
    """One panel per title: for each variant label ``(ratings (n,), accuracy (n,))`` over its n trials, a
    point at the means with mean ± standard error bars on both axes."""
    fig, axes = _grid(len(panels), 4.2)
    for ax, (panel, variants) in zip(axes, panels.items()):
        for i, (label, (x, y)) in enumerate(variants.items()):
            (mx, sx), (my, sy) = mean_se(x), mean_se(y)
            ax.errorbar(mx, my, xerr=sx, yerr=sy, fmt="o", ms=6, capsize=3, color=_colour(i),
                        label=f"{label} ({len(x)} trials)")
        if log:
            ax.set_yscale("log")
        ax.set_title(panel, fontsize=10)
        ax.set_xlabel("expert ratings per trial (initial and volunteered included)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return fig


def segment_shares(panels: Mapping[str, Mapping[str, np.ndarray]], *, title: str = ""):
    """Stacked horizontal bars: for each variant the mean share ``(n_trials, 4)`` of the active queries
    that went to each segment, with the focus share (largest segment) printed at the bar's end."""
    fig, axes = plt.subplots(len(panels), 1, figsize=(9.0, 0.55 * sum(len(v) for v in panels.values()) + 1.6 * len(panels)),
                             constrained_layout=True, squeeze=False)
    for ax, (panel, variants) in zip(axes[:, 0], panels.items()):
        labels = list(variants)
        for row, label in enumerate(labels):
            shares = np.asarray(variants[label], float)
            mean = shares.mean(axis=0) if len(shares) else np.zeros(4)
            left = 0.0
            for s in range(4):
                ax.barh(row, mean[s], left=left, color=_colour(s), label=f"segment {s + 1}" if row == 0 else None)
                left += mean[s]
            focus = float(np.mean(shares.max(axis=1))) if len(shares) else float("nan")
            ax.text(1.01, row, f"focus {focus:.0%}", va="center", fontsize=8)
        ax.set_yticks(range(len(labels)), labels, fontsize=8)
        ax.set_xlim(0, 1.15)
        ax.invert_yaxis()
        ax.set_title(panel, fontsize=10)
        ax.set_xlabel("share of the active queries (mean over trials)")
        ax.legend(fontsize=7, ncol=4, loc="lower right")
    if title:
        fig.suptitle(title)
    return fig


def learning_curves(panels: Mapping[str, Mapping[str, np.ndarray]], *, ylabel: str = "validation rollout",
                    title: str = "", log: bool = True):
    """``panels[title][label] = (n_trials, n_points)``: mean ± standard error band per variant."""
    fig, axes = _grid(len(panels), 4.0)
    for ax, (panel, curves) in zip(axes, panels.items()):
        for i, (label, values) in enumerate(curves.items()):
            values = np.asarray(values, float)
            mean, se = mean_se(values)
            x = np.arange(values.shape[1])
            low = mean - se
            if log:
                positive = values[values > 0]
                low = np.maximum(low, positive.min() if positive.size else 1e-12)
            ax.fill_between(x, low, mean + se, color=_colour(i), alpha=0.2, lw=0)
            ax.plot(x, mean, color=_colour(i), lw=1.5, label=f"{label} ({len(values)})")
        if log:
            ax.set_yscale("log")
        ax.set_title(panel, fontsize=10)
        ax.set_xlabel("policy update")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return fig
