"""Learning curves: mean ± std or s.e. over trials.

One function for every chapter: the band is the trial-to-trial spread (``band="std"``, chapters 2 and 6)
or the uncertainty of the mean (``band="se"``, chapter 8, where the question is whether variants differ).
On a log scale a band's lower edge is clipped to the smallest positive value of the curves (a mean minus a
band below zero has no place on it); no band is drawn for one trial.
"""

from __future__ import annotations

from typing import Literal, Mapping, Sequence, get_args

import numpy as np
from matplotlib.ticker import MaxNLocator

from sarl_lib import config
from sarl_lib.figures import style

Band = Literal["std", "se"]
ColourBy = Literal["method", "variant"]
#: Legend name of each band.
BAND_NAMES: dict[str, str] = {"std": "std", "se": "s.e."}
#: Height (inches) of one panel of variants (``colour_by="variant"``: one panel per row).
VARIANT_PANEL_HEIGHT = 3.0


def mean_se(values: Sequence[float] | np.ndarray, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard error along ``axis``.

    The standard error is the std with N - 1 over sqrt N; 0 for one value.
    """
    a = np.asarray(values, float)
    n = a.shape[axis]
    se = a.std(axis=axis, ddof=1) / np.sqrt(n) if n > 1 else np.zeros_like(a.mean(axis=axis))
    return a.mean(axis=axis), se


def mean_band(values: np.ndarray, band: Band) -> tuple[np.ndarray, np.ndarray]:
    """Mean and band half-width of ``values (n_trials, n_points)``.

    Both ``(n_points,)``; the half-width is the std (N - 1) or the standard error.
    """
    config.check_choice("band", band, get_args(Band))
    if band == "se":
        return mean_se(values)
    std = values.std(axis=0, ddof=1) if len(values) > 1 else np.zeros(values.shape[1])
    return values.mean(axis=0), std


def learning_curves(
    panels: Mapping[str, Mapping[str, np.ndarray]],
    *,
    band: Band = "std",
    colour_by: ColourBy = "method",
    ylabel: str = "error = -R_true",
    log: bool = True,
    xlabel: str = "policy update",
    reference: Mapping[str, float] | None = None,
    title: str = "",
    x: Sequence[float] | None = None,
    line_styles: Sequence[str] | None = None,
):
    """Learning curves, ``panels[title][label] = (n_trials, n_points)``, two panels per row.

    ``colour_by="method"``: each curve in its method's colour (:func:`style.method_colour` of its label),
    one legend for the figure naming each mean and band; ``"variant"``: the curves of a panel are variants
    of the method its title names (:func:`style.variant_colour`, the first the thesis's), one panel per row
    with its compact legend to its right (a panel may hold many variants): "label (n)" per mean, the bands
    unnamed.
    ``reference[title]`` draws a horizontal dotted line (e.g. the thesis's final value) in the thesis's
    colour. ``x (n_points,)`` places the points (e.g. query budgets, with ``xlabel``); default 0, 1, ...
    (policy updates). ``line_styles[i]`` draws a panel's i-th curve in that matplotlib line style (e.g. so
    that equal curves of two variants both show); default solid.
    """
    config.check_choice("band", band, get_args(Band))
    config.check_choice("colour_by", colour_by, get_args(ColourBy))
    # variants: one panel per row beside its own (long) legend; methods: two per row, one figure legend
    fig, axes = (
        style.panel_grid(len(panels))
        if colour_by == "method"
        else style.panel_grid(len(panels), columns=1, height=VARIANT_PANEL_HEIGHT * len(panels))
    )
    for ax, (panel, curves) in zip(axes, panels.items()):
        for i, (label, values) in enumerate(curves.items()):
            colour = style.method_colour(label) if colour_by == "method" else style.variant_colour(panel, i)
            values = np.asarray(values, float)
            if colour_by == "method":
                names = (f"average {label} ({len(values)} trials)", f"{BAND_NAMES[band]} {label}")
            else:
                names = (f"{label} ({len(values)})", None)
            dash = line_styles[i % len(line_styles)] if line_styles else "-"
            _curve(ax, values, colour, names, band=band, log=log, x=x, ls=dash)
        if reference and panel in reference:
            ax.axhline(
                reference[panel], color=style.METHOD_COLOURS["thesis"], ls=":", lw=1.4, label="thesis (final)"
            )
        if log:
            style.log_axis(ax, "y")
        ax.set_title(panel)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, which="major")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        if colour_by == "variant":
            style.legend_outside(ax)
    if colour_by == "method":
        style.figure_legend(fig, axes)
    if title:
        fig.suptitle(title)
    return fig


def _curve(
    ax,
    values: np.ndarray,
    colour: str,
    names: tuple,
    *,
    band: Band,
    log: bool,
    x: Sequence[float] | None,
    ls: str = "-",
) -> None:
    """Mean ± ``band`` over the rows of ``values (n_trials, n_points)`` in ``colour``, at ``x``.

    ``names``: the legend labels of the mean and of the band (None: unnamed); ``x`` None: 0, 1, ...
    """
    x = np.arange(values.shape[1]) if x is None else np.asarray(x, float)
    if x.shape != (values.shape[1],):
        raise ValueError(f"x has shape {x.shape}; the curves have {values.shape[1]} points")
    mean, half = mean_band(values, band)
    if len(values) > 1:
        low = mean - half
        if log:
            positive = values[values > 0]
            low = np.maximum(low, positive.min() if positive.size else 1e-12)
        ax.fill_between(x, low, mean + half, color=colour, alpha=0.25, lw=0, label=names[1])
    ax.plot(x, mean, color=colour, lw=1.8, ls=ls, label=names[0])
