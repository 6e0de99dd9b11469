"""Tables beside the thesis: one builder, the flags, and the table files.

One table builder (:func:`beside_thesis`) for every table that puts reproduced numbers next to the
thesis's -- Tables 6-2 ... 6-7 (chapter 6, :func:`results_table`), the PI^BB baseline columns (chapter 2)
and one run beside Table 6-2 (chapter 5) -- and the flags; Table 6-1 as used (:func:`table_6_1`); the
writers of every chapter's tables (:func:`save_table`: CSV and Markdown under ``report/tables``, written
atomically; :func:`save_timings`: wall times under ``report/logs``, since two runs must give
byte-identical ``report/tables``).

A reproduced mean is *flagged* when it lies outside the thesis's mean ± one standard deviation (the thesis's
trial-to-trial spread); standard-deviation rows are not flagged. The human-expert tables have one trial per
method and no spread, except their PI^BB column, whose spread is that of the corresponding computer-expert
table (the same twenty baseline runs).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from sarl_lib import files, paths
from sarl_lib.report.records import (
    METHOD_LABELS,
    METHODS,
    SARL,
    THESIS_COLUMNS,
    column_label,
    number,
    sources,
)
from sarl_lib.report.untrusted import markdown_text
from sarl_lib.runs import params

FLAG = "†"
#: The reproduced summary entry (:func:`sarl_lib.runs.measures.measures_summary`) behind each key of a thesis
#: column; the thesis's viaplane SSE is the original summary's 600..800 sum (facts §7.2).
OURS = {
    "viapoint_distance_mean": "viapoint_distance_mean",
    "viapoint_distance_std": "viapoint_distance_std",
    "viaplane_sse_mean": "viaplane_sse_summary_mean",
    "viaplane_sse_std": "viaplane_sse_summary_std",
    "n_initial_queries": "n_initial_queries_mean",
    "n_queries_mean": "n_queries_mean",
    "n_queries_std": "n_queries_std",
    # human-expert tables: one trial per method in the thesis; the mean over this run's trials
    "viapoint_distance": "viapoint_distance_mean",
    "viaplane_sse": "viaplane_sse_summary_mean",
    "n_queries": "n_queries_mean",
}
#: Where the spread of a human-expert table's PI^BB column comes from (the same baseline runs).
SPREAD_FROM = {"table-6-3": "table-6-2", "table-6-5": "table-6-4", "table-6-7": "table-6-4"}


@dataclass(frozen=True)
class Row:
    """One measure of a table beside the thesis.

    One measure: its name and unit, its key in our summaries and in the thesis's column (None: the
    thesis does not give it)."""

    measure: str
    unit: str
    ours: str
    thesis: str | None


@dataclass(frozen=True)
class Column:
    """One method or run of a table beside the thesis.

    One method or run: the headers of its two columns, our summary, the thesis's column, and the
    thesis's spread of each row that can be flagged (keyed by the row's thesis key; absent: not flagged)."""

    key: str
    ours_label: str
    thesis_label: str
    summary: Mapping[str, Any]
    thesis: Mapping[str, Any]
    spreads: Mapping[str, float | None] = field(default_factory=dict)


def flag_status(value: float, thesis: float, spread: float | None) -> str:
    """ "outside" if ``value`` lies outside ``thesis`` ± ``spread``, "within" if inside, "" without a
    spread."""
    if spread is None or not all(map(math.isfinite, (number(value), number(thesis), number(spread)))):
        return ""
    return "outside" if abs(value - thesis) > spread + 1e-12 * max(1.0, abs(thesis)) else "within"


def beside_thesis(rows: Sequence[Row], columns: Sequence[Column]):
    """The one table of reproduced numbers beside the thesis's.

    The one "ours beside the thesis" table: a ``measure`` and a ``unit`` column, then per column its
    reproduced values and the thesis's beside them (NaN where a side gives no number).

    Returns ``(table, flags)``: a pandas DataFrame and ``{(measure, column key): "within" | "outside" | ""}``.
    """
    data: dict[str, list] = {"measure": [r.measure for r in rows], "unit": [r.unit for r in rows]}
    flags: dict[tuple[str, str], str] = {}
    for col in columns:
        ours = [number(col.summary.get(r.ours)) for r in rows]
        theirs = [number(col.thesis.get(r.thesis)) if r.thesis else float("nan") for r in rows]
        for r, a, b in zip(rows, ours, theirs):
            flags[(r.measure, col.key)] = flag_status(a, b, col.spreads.get(r.thesis))
        data[col.ours_label], data[col.thesis_label] = ours, theirs
    return pd.DataFrame(data), flags


def thesis_rows(table: str, thesis_all: Mapping[str, Any] | None = None) -> tuple[Row, ...]:
    """The rows of thesis table ``table`` ("table-6-2"), each with the summary key it is reproduced by."""
    thesis_all = thesis_all or params.thesis_values()
    return tuple(Row(measure, unit, OURS[key], key) for measure, unit, key in thesis_all[table]["rows"])


def thesis_spread(table: str, method: str, key: str, thesis_all: Mapping[str, Any]) -> float | None:
    """The thesis's spread of row ``key`` of ``method`` in ``table`` (None: the row is not flagged)."""
    column = thesis_all[table]["columns"][THESIS_COLUMNS[method]]
    if key == "n_initial_queries":
        return 0.0
    if key.endswith("_mean"):
        return column.get(key[: -len("_mean")] + "_std")
    if key.endswith("_std"):
        return None
    if method == "pibb" and table in SPREAD_FROM:  # the same baseline runs as the computer-expert table
        return thesis_all[SPREAD_FROM[table]]["columns"]["pibb"].get(f"{key}_std")
    return None


def method_column(
    table: str,
    method: str,
    summary: Mapping[str, Any],
    ours_label: str,
    thesis_label: str,
    thesis_all: Mapping[str, Any] | None = None,
) -> Column:
    """The :class:`Column` of ``method`` beside its column of thesis ``table``, with the thesis's spreads."""
    thesis_all = thesis_all or params.thesis_values()
    keys = [key for _, _, key in thesis_all[table]["rows"]]
    return Column(
        method,
        ours_label,
        thesis_label,
        summary,
        thesis_all[table]["columns"][THESIS_COLUMNS[method]],
        {k: thesis_spread(table, method, k, thesis_all) for k in keys},
    )


def results_table(record: Mapping[str, Any], thesis_all: Mapping[str, Any] | None = None):
    """The thesis's table of a chapter-6 record, reproduced.

    The thesis's table of ``record``'s experiment, reproduced (:func:`beside_thesis`): one row per
    measure of the thesis's table, per method the reproduced value ("<label>: reproduced") and the thesis's
    ("<method>: thesis"). Returns ``(table, flags)``."""
    thesis_all = thesis_all or params.thesis_values()
    name = record["table"]
    columns = [
        method_column(
            name,
            m,
            record["methods"][m]["summary"],
            f"{column_label(m, record['methods'][m]['source'])}: reproduced",
            f"{METHOD_LABELS[m]}: thesis",
            thesis_all,
        )
        for m in METHODS
    ]
    return beside_thesis(thesis_rows(name, thesis_all), columns)


def reproduced_column(record: Mapping[str, Any], method: str) -> str:
    """The header of ``method``'s reproduced column in :func:`results_table`."""
    return f"{column_label(method, record['methods'][method]['source'])}: reproduced"


def marked_table(table, flags: Mapping[tuple[str, str], str], record: Mapping[str, Any], digits: int = 3):
    """``table`` as text with :data:`FLAG` after each reproduced value outside the thesis's spread."""
    out = table.astype(object).copy()
    for method in METHODS:
        col = reproduced_column(record, method)
        for i, measure in enumerate(table["measure"]):
            text = format_number(table.loc[i, col], digits)
            out.loc[i, col] = f"{text} {FLAG}" if flags.get((measure, method)) == "outside" else text
    return out


def table_caption(record: Mapping[str, Any], thesis_all: Mapping[str, Any] | None = None) -> str:
    """The caption of a reproduced table: the thesis's, what was run, what the marks mean. Deterministic."""
    thesis_all = thesis_all or params.thesis_values()
    name = record["table"]
    p = record["parameters"]
    parts = [
        f"Table {name.split('-', 1)[1]} (thesis Section {record['section']}): {thesis_all[name]['caption']}",
        f"Reproduced with profile `{p.get('profile', '?')}`: "
        + "; ".join(
            f"{METHOD_LABELS[m]} {record['methods'][m]['summary']['n_trials']} trial(s)" for m in METHODS
        )
        + f"; {p.get('n_updates', '?')} policy updates.",
    ]
    if "simulated" in sources(record):
        parts.append(
            "SIMULATED: no recorded human session, so a simulated rater stands in for the person "
            "(sarl_lib.experts.SimulatedHumanExpert: its own 0-10 scale, monotone in the true return, "
            f"judgement noise sigma = {p.get('sigma_single', '?')}); the thesis's column is one session of "
            "its author."
        )
    if "human" in sources(record):
        names = sorted({s for m in SARL for s in record["methods"][m]["sessions"]})
        parts.append(f"Human expert: recorded sessions {', '.join(map(markdown_text, names))} (ratings/).")
    parts.append(
        f"{FLAG} = reproduced mean outside the thesis's mean ± one standard deviation (its trial-to-trial "
        "spread; rows without a thesis spread are not marked)."
    )
    if any(r[2].startswith("viaplane") for r in thesis_all[name]["rows"]):
        parts.append(
            "Viaplane SSE over samples 600-800, the original summary's sum that the thesis reports "
            "(the expert sums 601-800); the thesis prints its unit as m, it is m^2."
        )
    parts.append("Expert queries include the initial demonstrations, as the thesis counts them.")
    return " ".join(parts)


def save_results_table(
    record: Mapping[str, Any], folder: Path | None = None, thesis_all: Mapping[str, Any] | None = None
) -> list[Path]:
    """Write ``report/tables/table-6-N.csv`` (numbers only) and ``.md`` (marked) for ``record``."""
    table, flags = results_table(record, thesis_all)
    return save_table(
        table,
        record["table"],
        folder=folder,
        caption=table_caption(record, thesis_all),
        markdown=marked_table(table, flags, record),
    )


def flagged(record: Mapping[str, Any], thesis_all: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:
    """The reproduced numbers of a record outside the thesis's spread.

    The reproduced numbers of ``record``'s table outside the thesis's spread, one dict each (table,
    measure, method, reproduced, thesis, thesis std, the difference in thesis stds and in standard errors
    of the thesis's 20-run mean)."""
    thesis_all = thesis_all or params.thesis_values()
    table, flags = results_table(record, thesis_all)
    keys = {r[0]: r[2] for r in thesis_all[record["table"]]["rows"]}
    out = []
    for (measure, method), status in flags.items():
        if status != "outside":
            continue
        row = table[table["measure"] == measure].iloc[0]
        ours, theirs = (
            float(row[reproduced_column(record, method)]),
            float(row[f"{METHOD_LABELS[method]}: thesis"]),
        )
        spread = number(thesis_spread(record["table"], method, keys[measure], thesis_all))
        out.append(
            {
                "table": record["table"],
                "measure": measure,
                "method": column_label(method, record["methods"][method]["source"]),
                "reproduced": ours,
                "thesis": theirs,
                "thesis std": spread,
                "difference / thesis std": (ours - theirs) / spread if spread > 0 else float("nan"),
                "difference / standard error of the thesis's 20-run mean": (ours - theirs)
                / (spread / math.sqrt(20))
                if spread > 0
                else float("nan"),
            }
        )
    return out


def all_flagged(records: Mapping[str, Mapping[str, Any]], thesis_all: Mapping[str, Any] | None = None):
    """:func:`flagged` over every record, as one DataFrame (empty with its columns when nothing is
    flagged)."""
    rows = [f for r in records.values() for f in flagged(r, thesis_all)]
    return (
        pd.DataFrame(rows)
        if rows
        else pd.DataFrame(columns=["table", "measure", "method", "reproduced", "thesis", "thesis std"])
    )


def details_table(record: Mapping[str, Any]):
    """The measures of an experiment that the thesis's table lacks.

    Measures of an experiment that the thesis's table lacks: the expert's 601-800 SSE, queries during
    learning and per segment, rollouts per trial, the final model-vs-true return gap."""
    rows = []
    for method in METHODS:
        rec = record["methods"][method]
        s, trials = rec["summary"], rec["trials"]
        by_seg = [t["active_by_segment"] for t in trials if t["active_by_segment"] is not None]
        gaps = [
            t["final_model_return"] - t["final_true_return"]
            for t in trials
            if t["final_model_return"] is not None
        ]
        rows.append(
            {
                "method": column_label(method, rec["source"]),
                "trials": int(s["n_trials"]),
                "SSE viaplane 601-800 mean [m^2]": s["viaplane_sse_mean"],
                "SSE viaplane 601-800 std [m^2]": s["viaplane_sse_std"],
                "queries during learning, mean": s["n_active_queries_mean"],
                "queries during learning, std": s["n_active_queries_std"],
                **{
                    f"queries in segment {k + 1}, mean": (
                        float(np.mean([b[k] for b in by_seg])) if by_seg else float("nan")
                    )
                    for k in range(4)
                },
                "trials with more than 50 queries": sum(t["n_queries"] > 50 for t in trials),
                "rollouts per trial": int(max(t["n_rollouts"] for t in trials)),
                "final model - true return, mean": float(np.mean(gaps)) if gaps else float("nan"),
            }
        )
    return pd.DataFrame(rows)


#: The PI^BB baseline table of chapter 2: the thesis's rows and what the thesis lacks (the expert's 601-800
#: SSE, rollouts and trials). The thesis's viaplane SSE is the original summary's 600..800 sum (facts §7.2).
BASELINE_ROWS = (
    Row("Average distance viapoint", "m", "viapoint_distance_mean", "viapoint_distance_mean"),
    Row("Standard deviation distance viapoint", "m", "viapoint_distance_std", "viapoint_distance_std"),
    Row("Average SSE viaplane (samples 601-800, the expert's)", "m^2", "viaplane_sse_mean", None),
    Row("Standard deviation SSE viaplane (samples 601-800)", "m^2", "viaplane_sse_std", None),
    Row(
        "Average SSE viaplane (samples 600-800, the original's summary)",
        "m^2",
        "viaplane_sse_summary_mean",
        "viaplane_sse_mean",
    ),
    Row(
        "Standard deviation SSE viaplane (samples 600-800)",
        "m^2",
        "viaplane_sse_summary_std",
        "viaplane_sse_std",
    ),
    Row("Initial number expert queries", "-", "n_initial_queries", "n_initial_queries"),
    Row("Average number expert queries", "-", "n_queries_mean", "n_queries_mean"),
    Row("Standard deviation number expert queries", "-", "n_queries_std", "n_queries_std"),
    Row("Rollouts per trial", "-", "n_rollouts", None),
    Row("Trials", "-", "n_trials", None),
)


def in_thesis_stds(value: float, mean: float, std: float) -> float:
    """How many of the thesis's standard deviations ``value`` lies from its mean (NaN without a spread)."""
    return (value - mean) / std if std and math.isfinite(std) else float("nan")


def versus_thesis(
    ours_mean: float, ours_std: float, n_ours: int, thesis_mean: float, thesis_std: float, n_thesis: int = 20
) -> tuple[float, float]:
    """Our mean against the thesis's: ratio and difference in standard errors.

    ``(ratio, z)``: our mean over the thesis's, and the difference in standard errors of the difference
    of two means (``sqrt(s1^2/n1 + s2^2/n2)``; NaN when it is 0)."""
    se = math.sqrt(ours_std**2 / n_ours + thesis_std**2 / n_thesis)
    return ours_mean / thesis_mean, (ours_mean - thesis_mean) / se if se > 0 else float("nan")


# -- Table 6-1 and the table files ------------------------------------------------------------------------
def table_6_1(pibb_cfg: Any, thesis: dict[str, Any]) -> pd.DataFrame:
    """Thesis Table 6-1 beside the PI^BB settings as used.

    Thesis Table 6-1 as used: every field of ``pibb_cfg`` (a PIBBConfig) beside the thesis's value
    (``thesis_values.yaml`` table-6-1; "-" where the table has no row)."""
    rows = thesis["rows"]
    out = []
    for name, value in dataclasses.asdict(pibb_cfg).items():
        row = rows.get(name, {})
        out.append(
            {
                "parameter": name,
                "measure": row.get("measure", ""),
                "this run": value,
                "thesis (Table 6-1)": row.get("value", "-"),
                "unit": row.get("unit", "-"),
                "note": row.get("note", ""),
            }
        )
    missing = sorted(set(rows) - {r["parameter"] for r in out})
    if missing:
        raise ValueError(f"Table 6-1 rows {missing} name no field of {type(pibb_cfg).__name__}")
    return pd.DataFrame(out)


def format_number(value: Any, digits: int = 3) -> str:
    """``value`` for a Markdown table: floats with ``digits`` significant digits, NaN as an empty cell."""
    if isinstance(value, (bool, np.bool_)):
        return str(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        if not np.isfinite(value):
            return ""
        if value == int(value) and abs(value) < 1e6:
            return str(int(value))
        return f"{value:#.{digits}g}" if 1e-2 <= abs(value) < 1e4 else f"{value:.{digits - 1}e}"
    return str(value)


def markdown_table(df: pd.DataFrame, digits: int = 3) -> str:
    """GitHub-flavoured Markdown of ``df`` (no extra dependency)."""
    header = "| " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    body = [
        "| " + " | ".join(format_number(v, digits).replace("|", "\\|") for v in row) + " |"
        for row in df.itertuples(index=False)
    ]
    return "\n".join([header, rule, *body]) + "\n"


def save_table(
    df: pd.DataFrame,
    name: str,
    *,
    folder: Path | None = None,
    caption: str = "",
    digits: int = 3,
    markdown: pd.DataFrame | None = None,
) -> list[Path]:
    """Write a table as CSV and Markdown under ``report/tables``.

    Write ``df`` as ``<folder>/<name>.csv`` (full precision) and ``<name>.md`` (``digits`` significant
    digits, ``caption`` above); folder defaults to ``report/tables``. Each file atomically
    (:func:`sarl_lib.files.atomic_write`: nothing is left behind on failure).

    ``markdown`` (same shape as ``df``, e.g. with marked cells as text) replaces ``df`` in the ``.md``
    only."""
    folder = Path(folder or paths.tables_dir())
    texts = {
        "csv": df.to_csv(index=False),
        "md": (f"{caption}\n\n" if caption else "")
        + markdown_table(df if markdown is None else markdown, digits),
    }
    return [files.atomic_write(folder / f"{name}.{suffix}", text) for suffix, text in texts.items()]


def save_timings(df: pd.DataFrame, name: str, *, folder: Path | None = None) -> Path:
    """Write wall times under ``report/logs``, out of the tables.

    Write wall times ``df`` as ``<folder>/<name>-timings.csv`` (default ``report/logs``): timings differ
    between runs, so they stay out of ``report/tables``, whose files two runs must give byte-identical."""
    folder = Path(folder or paths.report_dir() / "logs")
    return files.atomic_write(folder / f"{name}-timings.csv", df.to_csv(index=False))
