"""The "replication at a glance" figure: for every measure of Tables 6-2 ... 6-7, the reproduced mean ± std
beside the thesis's mean ± std (a dot-and-whisker chart, one panel per kind of measure, log scale for the
distances and sums of squares), simulated-rater rows marked.

Colours are the report's (:mod:`sarl_lib.figures.style`): each reproduced point in its method's colour, the
thesis's grey; a row reproduced with the simulated rater in place of a person has a hollow point and a "*"."""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import matplotlib.pyplot as plt
from matplotlib.lines import Line2D

from sarl_lib import files
from sarl_lib.figures import style
from sarl_lib.report.records import METHOD_LABELS, METHODS, THESIS_COLUMNS, number
from sarl_lib.runs import params
from sarl_lib.thesis import SECTIONS

NAME = "replication-at-a-glance"
#: The panels: (title, thesis key of the mean, our summary key, log scale).
PANELS = (
    ("viapoint distance [m]", "viapoint_distance", "viapoint_distance", True),
    ("viaplane SSE, samples 600-800 [m²]", "viaplane_sse", "viaplane_sse_summary", True),
    ("expert queries (initial included)", "n_queries", "n_queries", False),
)
THESIS_COLOUR = style.METHOD_COLOURS["thesis"]


@dataclass(frozen=True)
class Point:
    """One row of a panel of the summary figure.

    One row of a panel: which table and method, the reproduced and the thesis's mean and std (NaN std:
    none), and whether a simulated rater stood in for the person."""

    label: str
    ours: float
    ours_std: float
    thesis: float
    thesis_std: float
    simulated: bool
    method: str  # pibb / single / multi: the colour of the reproduced point


def _thesis(column: Mapping[str, Any], key: str) -> tuple[float, float]:
    if f"{key}_mean" in column:
        return number(column[f"{key}_mean"]), number(column.get(f"{key}_std"))
    return number(column.get(key)), float("nan")


def points(
    records: Mapping[str, Mapping[str, Any]], thesis_all: Mapping[str, Any] | None = None
) -> dict[str, list[Point]]:
    """The summary figure's points per panel, in the thesis's order.

    ``{panel title: [Point ...]}`` over the records, in the thesis's table order; a measure a table does
    not have, and all-zero rows (PI^BB asks no queries), are left out."""
    thesis_all = thesis_all or params.thesis_values()
    out: dict[str, list[Point]] = {title: [] for title, *_ in PANELS}
    for name, record in records.items():
        table = SECTIONS[name].table
        keys = {row[2] for row in thesis_all[table]["rows"]}
        for title, key, ours_key, _log in PANELS:
            if not ({key, f"{key}_mean"} & keys):
                continue
            for method in METHODS:
                m = record["methods"][method]
                t, ts = _thesis(thesis_all[table]["columns"][THESIS_COLUMNS[method]], key)
                o, os_ = (
                    number(m["summary"].get(f"{ours_key}_mean")),
                    number(m["summary"].get(f"{ours_key}_std")),
                )
                if o == 0 and t == 0:
                    continue
                label = METHOD_LABELS[method].replace("PI^BB", "PI$^{BB}$")
                out[title].append(
                    Point(
                        f"{table.replace('table-', '')} {label}",
                        o,
                        os_,
                        t,
                        ts,
                        m["source"] == "simulated",
                        method,
                    )
                )
    return out


def _whisker(
    ax, y: float, mean: float, std: float, *, colour: str, marker: str, filled: bool, log: bool, label: str
):
    lo = mean - std if math.isfinite(std) else mean
    hi = mean + std if math.isfinite(std) else mean
    if log:  # a whisker below zero runs off a log axis: clip it at a tenth of the mean
        lo = max(lo, mean / 10)
    if math.isfinite(std):
        ax.plot([lo, hi], [y, y], color=colour, lw=1.6, solid_capstyle="butt")
    ax.plot(
        [mean],
        [y],
        marker=marker,
        color=colour,
        markersize=6,
        linestyle="none",
        label=label,
        markerfacecolor=colour if filled else "white",
        markeredgewidth=1.4,
    )


def _panel(ax, title: str, rows: list[Point], log: bool) -> None:
    for i, p in enumerate(rows):
        y = len(rows) - 1 - i
        _whisker(
            ax,
            y + 0.17,
            p.ours,
            p.ours_std,
            colour=style.METHOD_COLOURS[p.method],
            marker="o",
            filled=not p.simulated,
            log=log,
            label=f"reproduced: {METHOD_LABELS[p.method]}".replace("PI^BB", "PI$^{BB}$"),
        )
        _whisker(
            ax,
            y - 0.17,
            p.thesis,
            p.thesis_std,
            colour=THESIS_COLOUR,
            marker="s",
            filled=False,
            log=log,
            label="thesis mean ± std",
        )
    ax.set_yticks(
        range(len(rows)), [p.label + (" *" if p.simulated else "") for p in reversed(rows)], fontsize=9
    )
    ax.set_ylim(-0.7, len(rows) - 0.3)
    if log:
        style.log_axis(ax, "x")
    ax.set_title(title)
    ax.grid(axis="x", color="0.9", which="major")
    tables = [p.label.split(" ", 1)[0] for p in reversed(rows)]
    for y in range(len(rows)):  # alternate shading per table
        if sorted(set(tables), key=tables.index).index(tables[y]) % 2 == 0:
            ax.axhspan(y - 0.5, y + 0.5, color="0.95", zorder=0, lw=0)


def glance_figure(records: Mapping[str, Mapping[str, Any]], thesis_all: Mapping[str, Any] | None = None):
    """The figure (matplotlib), one panel per measure kind of :data:`PANELS` that has rows."""
    data = {t: rows for t, rows in points(records, thesis_all).items() if rows}
    logs = {title: log for title, _, _, log in PANELS}
    n = max(1, len(data))
    height = 1.1 + 0.23 * max([len(r) for r in data.values()] or [1])
    fig, axes = style.subplots(1, n, height=height, squeeze=False)
    for ax, (title, rows) in zip(axes[0], data.items()):
        _panel(ax, title, rows, logs[title])
    keep: dict[str, Any] = {}
    for ax in axes[0]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            keep.setdefault(lab, h)
    if any(p.simulated for rows in data.values() for p in rows):
        keep["hollow, *: reproduced with the SIMULATED rater"] = Line2D(
            [],
            [],
            marker="o",
            color=style.NEUTRAL,
            markerfacecolor="white",
            markeredgewidth=1.4,
            linestyle="none",
        )
    fig.legend(keep.values(), keep.keys(), loc="outside lower center", ncols=min(len(keep), 5), frameon=False)
    fig.supylabel("thesis table, method")
    return fig


def save_glance(
    records: Mapping[str, Mapping[str, Any]], folder: Path, thesis_all: Mapping[str, Any] | None = None
) -> Path:
    """Draw :func:`glance_figure` into ``<folder>/replication-at-a-glance.png`` (the index page's summary)."""
    fig = glance_figure(records, thesis_all)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return files.atomic_write(Path(folder) / f"{NAME}.png", buffer.getvalue())
