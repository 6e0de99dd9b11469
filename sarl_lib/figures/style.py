"""One figure style for the whole report.

A fixed colour per method and per task element, one font scale, legends outside the data, log axes without
crowded minor labels, and "PI^BB" typeset as PI with a superscript BB in every text of a figure
(:func:`typeset`, applied when a figure is saved).

Every figure function of :mod:`sarl_lib.figures` takes its colours from here and makes its figure with
:func:`subplots`, so every figure is :data:`WIDTH` inches wide: the report shows figures at one width, so
one width and one set of font sizes give one apparent font size whether a figure has one panel or four. The
rating window takes its colours from here too; its figures have the widths of its own layout.

Colours are the Okabe-Ito palette (distinguishable with the common colour-vision deficiencies):

* methods (:data:`METHOD_COLOURS`): PI^BB on the hand-coded return vermillion, the single GP blue, the multi
  GP bluish green, the thesis's values grey; :func:`method_of` tells a method from a legend label;
* the multi GP is bluish green in every figure (trajectories, convergence, EPD, curves, the glance figure);
  the single GP's blue is also the colour of a model whose layout is not known (:data:`MODEL_COLOUR`);
* elements: the viapoint and the reference return black, the viaplane reddish purple, segment borders grey
  dashed, the rated rollouts orange.
"""

from __future__ import annotations

from typing import Literal

import matplotlib as mpl
import matplotlib.pyplot as plt
from matplotlib.text import Text
from matplotlib.ticker import LogFormatterSciNotation

Method = Literal["pibb", "single", "multi", "thesis"]

#: One colour per method, in every figure.
METHOD_COLOURS: dict[str, str] = {
    "pibb": "#D55E00",
    "single": "#0072B2",
    "multi": "#009E73",
    "thesis": "#7F7F7F",
}
#: Task and model elements.
VIAPOINT_COLOUR = "#000000"
VIAPLANE_COLOUR = "#CC79A7"
SEGMENT_BORDER = dict(color="#7F7F7F", ls="--", lw=1.0)
REFERENCE_COLOUR = "#000000"  # the true (or the expert's) return the model is compared with
RATED_COLOUR = "#E69F00"
NEUTRAL = "#999999"  # context: other rollouts, current weights
#: The four time segments (segmentation figures): a sequence that none of the method colours is part of.
SEGMENT_COLOURS = ("#56B4E9", "#F0A830", "#8C6BB1", "#A6761D")
#: Variants of one method (chapter 8): the method's own variant (the thesis's) keeps the method colour, the
#: others take these in order.
VARIANT_COLOURS = ("#E69F00", "#56B4E9", "#CC79A7", "#000000", "#8C6BB1", "#A6761D")
#: Model colour of the reward-model figures when the model's layout is not known.
MODEL_COLOUR = METHOD_COLOURS["single"]
TRUE_COLOUR = REFERENCE_COLOUR

#: Width of every figure in inches, and the height of one row of panels.
WIDTH = 12.0
ROW_HEIGHT = 3.8
#: Font sizes (points) for figures of :data:`WIDTH`.
RC = {
    "font.size": 10,
    "axes.titlesize": 10,
    "axes.labelsize": 10,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "legend.fontsize": 8.5,
    "figure.titlesize": 11.5,
    "legend.framealpha": 0.9,
    "axes.grid": False,
}


def apply() -> None:
    """Set the report's font sizes in matplotlib's rcParams (idempotent; :func:`subplots` calls it)."""
    mpl.rcParams.update(RC)


def subplots(nrows: int = 1, ncols: int = 1, *, height: float | None = None, **kwargs):
    """``plt.subplots`` at the report's width and font sizes, with constrained layout.

    ``height`` defaults to :data:`ROW_HEIGHT` per row; other keyword arguments go to ``plt.subplots``.
    """
    apply()
    kwargs.setdefault("constrained_layout", True)
    return plt.subplots(nrows, ncols, figsize=(WIDTH, height or ROW_HEIGHT * nrows), **kwargs)


def method_of(label: str) -> Method | None:
    """The method a legend label names, or None.

    Labels such as "PI^BB ...", "... single GP ...", "... multi GP ...", "thesis ...".
    """
    text = label.lower()
    for method, keys in (
        ("thesis", ("thesis",)),
        ("pibb", ("pi^bb", "pibb", " rl")),
        ("multi", ("multi",)),
        ("single", ("single",)),
    ):
        if any(k in text for k in keys):
            return method  # type: ignore[return-value]
    return None


#: The report's plain-text spelling of the thesis's PI^BB, and its mathtext form in figures.
PIBB_TEXT, PIBB_MATH = "PI^BB", r"PI$^{BB}$"


def typeset(fig) -> None:
    """Write every "PI^BB" in ``fig``'s texts (titles, labels, legends, ticks) as mathtext ``PI$^{BB}$``.

    Labels are written in the report's plain spelling (they double as legend keys and in tests); only the
    drawn text changes. Text already inside ``$...$`` is left alone."""
    for text in fig.findobj(Text):
        old = text.get_text()
        if PIBB_TEXT not in old:
            continue
        parts = old.split("$")
        text.set_text(
            "$".join(p.replace(PIBB_TEXT, PIBB_MATH) if i % 2 == 0 else p for i, p in enumerate(parts))
        )


def method_colour(label: str, default: str = NEUTRAL) -> str:
    """The colour of the method ``label`` names (:func:`method_of`), ``default`` for none."""
    method = method_of(label)
    return METHOD_COLOURS[method] if method else default


def variant_colour(panel: str, i: int) -> str:
    """Colour of the ``i``-th variant in a panel naming its method.

    The first variant (the thesis's) takes the method's colour, the others :data:`VARIANT_COLOURS` in order.
    """
    if i == 0:
        return method_colour(panel, NEUTRAL)
    return VARIANT_COLOURS[(i - 1) % len(VARIANT_COLOURS)]


def panel_grid(n: int, *, height: float | None = None, columns: int = 2):
    """``n`` panels, ``columns`` per row (two by default): (fig, flat list of n axes).

    The unused last panel is hidden. One column leaves each panel the figure's width beside its own legend
    (panels with long legends, chapter 8's variants).
    """
    rows, cols = -(-n // columns), min(n, columns)
    fig, axes = subplots(rows, cols, height=height, squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def log_axis(ax, axis: Literal["x", "y"] = "y") -> None:
    """Log scale on ``axis``, every axis with tick labels.

    Labels on the decades; minor ticks are labelled only when the axis spans less than a decade (a subset
    below one decade, all below 0.4: matplotlib's ``minor_thresholds``), so an axis within one decade is
    never left without numbers and a wide one is not crowded.
    """
    (ax.set_yscale if axis == "y" else ax.set_xscale)("log")
    formatter = LogFormatterSciNotation(labelOnlyBase=False, minor_thresholds=(1, 0.4))
    (ax.yaxis if axis == "y" else ax.xaxis).set_minor_formatter(formatter)


def legend_outside(ax, **kwargs) -> None:
    """The legend of ``ax`` to the right of its data area.

    Constrained layout makes room for it.
    """
    kwargs.setdefault("loc", "upper left")
    kwargs.setdefault("bbox_to_anchor", (1.01, 1.0))
    kwargs.setdefault("borderaxespad", 0.0)
    ax.legend(**kwargs)


def figure_legend(fig, axes, **kwargs) -> None:
    """One legend for the labelled artists of all ``axes``.

    First label wins; outside the panels on the right of the figure.
    """
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if handles:
        kwargs.setdefault("loc", "outside right upper")
        fig.legend(handles, labels, **kwargs)
