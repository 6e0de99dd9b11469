"""HTML pieces of the report: inline markup, numbers and tables.

Inline markup of the report's prose, numbers with one format per column, and tables (plain, and the
reproduced-beside-thesis tables with flags as a mark and a colour)."""

from __future__ import annotations

import math
import re
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from markupsafe import Markup, escape

from sarl_lib.report.tables import FLAG

_INLINE = (
    (re.compile(r"PI\^BB"), "PI<sup>BB</sup>"),
    (re.compile(r"m\^2"), "m²"),
    (re.compile(r"`([^`]+)`"), r"<code>\1</code>"),
    (re.compile(r"(?<![\w*])\*(\S[^*]*?)\*(?![\w*])"), r"<em>\1</em>"),
    (re.compile(r"\*\*(\S[^*]*?)\*\*"), r"<strong>\1</strong>"),
    (re.compile(r"lambda_a"), "λ<sub>a</sub>"),
)


def inline(text: Any) -> Markup:
    """``text`` escaped, with the report's inline markup rendered: ``PI^BB``, ``m^2``, ``*em*``,
    ``**strong**``, ```code```, ``lambda_a``."""
    out = str(escape(str(text)))
    for pattern, repl in (_INLINE[4], *_INLINE[:4], _INLINE[5]):
        out = pattern.sub(repl, out)
    return Markup(out)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def _fixed(v: float, digits: int) -> str:
    text = f"{v:#.{digits}g}"
    return text[:-1] if text.endswith(".") else text


def _scientific(v: float, digits: int) -> str:
    mantissa, exponent = f"{v:.{digits - 1}e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def column_format(values: Sequence[Any], digits: int = 3) -> Callable[[Any], str]:
    """One number format for a whole column.

    One number format for a column: whole numbers as integers, the others with ``digits`` significant
    digits, in scientific notation for the whole column when any of its non-zero values is below 0.01 or
    from 10^4 up, else fixed. NaN is an empty cell; text stays text."""
    nums = [float(v) for v in values if _is_number(v) and math.isfinite(float(v))]
    scientific = any(v != 0 and not 1e-2 <= abs(v) < 1e4 for v in nums if not float(v).is_integer())

    def fmt(value: Any) -> str:
        if not _is_number(value):
            return "" if value is None else str(value)
        v = float(value)
        if not math.isfinite(v):
            return ""
        if v.is_integer() and abs(v) < 1e6:
            return str(int(v))
        return _scientific(v, digits) if scientific else _fixed(v, digits)

    return fmt


def _cell(text: str, classes: Sequence[str], tag: str = "td") -> str:
    cls = " ".join(c for c in classes if c)
    return f"<{tag} class='{cls}'>{text}</{tag}>" if cls else f"<{tag}>{text}</{tag}>"


def html_table(
    df,
    cell_classes: Mapping[tuple[int, str], str] | None = None,
    *,
    marks: Mapping[tuple[int, str], str] | None = None,
    header: str | None = None,
    css: str = "",
    by_row: bool = False,
) -> Markup:
    """A DataFrame as an HTML table, one number format per column.

    ``df`` as an HTML table: one number format per column (:func:`column_format`; per row with ``by_row``,
    for tables whose rows are different measures), numbers right-aligned; ``cell_classes[(row, column)]`` adds
    a CSS class and ``marks[(row, column)]`` a mark after a cell's number; ``header`` replaces the header row
    (e.g. grouped headers)."""
    cell_classes, marks = cell_classes or {}, marks or {}
    if by_row:
        row_fmt = [column_format(list(row)) for row in df.itertuples(index=False)]
    else:
        formats = {c: column_format(list(df[c])) for c in df.columns}
    head = header or "<tr>" + "".join(f"<th>{inline(c)}</th>" for c in df.columns) + "</tr>"
    body = []
    for i, row in enumerate(df.itertuples(index=False)):
        cells = []
        for col, value in zip(df.columns, row):
            fmt = row_fmt[i] if by_row else formats[col]
            text = escape(fmt(value)) if _is_number(value) or value is None else inline(value)
            mark = marks.get((i, col), "")
            cells.append(
                _cell(
                    f"{text}{' ' + mark if mark else ''}",
                    (cell_classes.get((i, col), ""), "num" if _is_number(value) else ""),
                )
            )
        body.append("<tr>" + "".join(cells) + "</tr>")
    return Markup(f"<table class='{css}'><thead>{head}</thead><tbody>{''.join(body)}</tbody></table>")


def results_html(
    table, flags: Mapping[tuple[str, str], str], columns: Sequence[tuple[str, str, str]]
) -> Markup:
    """A reproduced-beside-thesis table as HTML, flags marked and coloured.

    A reproduced-beside-thesis table (:func:`sarl_lib.report.tables.beside_thesis`) with grouped headers:
    ``columns`` lists ``(key, reproduced header, thesis header)`` per method, the group named after the
    reproduced header. A reproduced mean outside the thesis's spread gets :data:`FLAG` and a red cell; one
    within it a green cell unless it merely equals the thesis's number (8 = 8, 0 = 0)."""
    classes, marks = {}, {}
    for key, ours, theirs in columns:
        for i, measure in enumerate(table["measure"]):
            classes[(i, theirs)] = "thesis"
            status = flags.get((measure, key), "")
            if status == "outside":
                classes[(i, ours)], marks[(i, ours)] = "outside", FLAG
            elif status == "within" and table.loc[i, ours] != table.loc[i, theirs]:
                classes[(i, ours)] = "within"
    groups = "".join(f"<th colspan='2'>{inline(ours.rsplit(': ', 1)[0])}</th>" for _, ours, _ in columns)
    subs = "".join("<th>reproduced</th><th class='thesis'>thesis</th>" for _ in columns)
    header = f"<tr><th rowspan='2'>measure</th><th rowspan='2'>unit</th>{groups}</tr><tr>{subs}</tr>"
    return html_table(table, classes, marks=marks, header=header, css="results", by_row=True)
