"""Tables of runs beside the thesis's: Table 6-1 as used, the results tables, Markdown and CSV files.

Files are written with :func:`sarl_lib.files.atomic_write`; they hold only what the trials decide (no
wall times), so two runs give byte-identical tables.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from sarl_lib import files, paths


def table_6_1(pibb_cfg: Any, thesis: dict[str, Any]) -> "pd.DataFrame":
    """Thesis Table 6-1 as used: every field of ``pibb_cfg`` (a PIBBConfig) beside the thesis's value
    (``thesis_values.yaml`` table-6-1; "-" where the table has no row)."""
    import pandas as pd

    rows = thesis["rows"]
    out = []
    for field, value in dataclasses.asdict(pibb_cfg).items():
        row = rows.get(field, {})
        out.append(
            {
                "parameter": field,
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


#: Rows of the results tables: (measure, unit, key in :func:`extended_summary`, key in the thesis's column of
#: ``thesis_values.yaml``). The thesis's viaplane SSE is the original summary's sum over samples 600..800
#: (facts §7.2), so it sits on that row, not on the expert's 601..800 one.
RESULT_ROWS = (
    ("Average distance viapoint", "m", "viapoint_distance_mean", "viapoint_distance_mean"),
    ("Standard deviation distance viapoint", "m", "viapoint_distance_std", "viapoint_distance_std"),
    ("Average SSE viaplane (samples 601-800, the expert's)", "m^2", "viaplane_sse_mean", None),
    ("Standard deviation SSE viaplane (samples 601-800)", "m^2", "viaplane_sse_std", None),
    (
        "Average SSE viaplane (samples 600-800, the original's summary)",
        "m^2",
        "viaplane_sse_summary_mean",
        "viaplane_sse_mean",
    ),
    (
        "Standard deviation SSE viaplane (samples 600-800)",
        "m^2",
        "viaplane_sse_summary_std",
        "viaplane_sse_std",
    ),
    ("Initial number expert queries", "-", "n_initial_queries", "n_initial_queries"),
    ("Average number expert queries", "-", "n_queries_mean", "n_queries_mean"),
    ("Standard deviation number expert queries", "-", "n_queries_std", "n_queries_std"),
    ("Rollouts per trial", "-", "n_rollouts", None),
    ("Trials", "-", "n_trials", None),
)


def comparison_table(columns: Sequence[tuple[str, dict[str, float], str, dict[str, Any]]]) -> "pd.DataFrame":
    """A results table: for each ``(label, summary, thesis_label, thesis_column)`` a "this run" column and
    the thesis's column beside it (empty where the thesis gives no number); rows :data:`RESULT_ROWS`."""
    import pandas as pd

    data: dict[str, list] = {"measure": [r[0] for r in RESULT_ROWS], "unit": [r[1] for r in RESULT_ROWS]}
    for label, summary, thesis_label, thesis in columns:
        data[label] = [summary.get(ours, float("nan")) for _, _, ours, _ in RESULT_ROWS]
        data[thesis_label] = [
            thesis.get(theirs, float("nan")) if theirs else float("nan") for _, _, _, theirs in RESULT_ROWS
        ]
    return pd.DataFrame(data)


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


def markdown_table(df: "pd.DataFrame", digits: int = 3) -> str:
    """GitHub-flavoured Markdown of ``df`` (no extra dependency)."""
    header = "| " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    body = [
        "| " + " | ".join(format_number(v, digits).replace("|", "\\|") for v in row) + " |"
        for row in df.itertuples(index=False)
    ]
    return "\n".join([header, rule, *body]) + "\n"


def save_table(
    df: "pd.DataFrame",
    name: str,
    *,
    folder: Path | None = None,
    caption: str = "",
    digits: int = 3,
    markdown: "pd.DataFrame | None" = None,
) -> list[Path]:
    """Write ``df`` as ``<folder>/<name>.csv`` (full precision) and ``<name>.md`` (``digits`` significant
    digits, ``caption`` above); folder defaults to ``report/tables``. Each file atomically
    (:func:`sarl_lib.files.atomic_write`: nothing is left behind on failure).

    ``markdown`` (same shape as ``df``, e.g. with marked cells as text) replaces ``df`` in the ``.md`` only."""
    folder = Path(folder or paths.tables_dir())
    texts = {
        "csv": df.to_csv(index=False),
        "md": (f"{caption}\n\n" if caption else "")
        + markdown_table(df if markdown is None else markdown, digits),
    }
    return [files.atomic_write(folder / f"{name}.{suffix}", text) for suffix, text in texts.items()]


def save_timings(df: "pd.DataFrame", name: str, *, folder: Path | None = None) -> Path:
    """Write wall times ``df`` as ``<folder>/<name>-timings.csv`` (default ``report/logs``): timings differ
    between runs, so they stay out of ``report/tables``, whose files two runs must give byte-identical."""
    folder = Path(folder or paths.report_dir() / "logs")
    return files.atomic_write(folder / f"{name}-timings.csv", df.to_csv(index=False))
