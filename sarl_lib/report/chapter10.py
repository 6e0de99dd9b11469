"""Chapter 10 in the report: the ablations' record, Tables 10-N, the flags' verdicts, the decisions'
effects.

The record ``report/results/ch10_deviations.json`` holds, per cell (``"<experiment> <kind>"``, a chapter-6
computer-expert experiment and SARL method), its thesis table and every variant's per-trial measures
(:func:`sarl_lib.runs.measures.trial_measures`: final viapoint distance, viaplane SSE over samples 600-800
as the thesis's tables, expert queries with the initial ones). The "chapter6" variant is chapter 6's own
trials. Every comparison is in the thesis's units: an effect is (ablated mean - chapter 6's mean) / the
thesis's std of that cell; a mean is *inside* when it lies within the thesis's mean ± std (the flag rule of
:mod:`sarl_lib.report.tables`). Welch tests (two-sided, unequal variances) compare an ablation's trials with
chapter 6's, and its summary with the thesis's (mean, std, 20 trials).

Sampling as a cause (:func:`sampling`): with our trials shifted to the thesis's mean (the null: the same
distribution, centred there), the bootstrap probability that two 20-trial means differ by at least the
observed |ours - thesis| (both means drawn from the shifted trials, so the thesis's own sampling counts), and
Welch's test of our summary against the thesis's (the bootstrap needs MIN_BOOTSTRAP trials).

A flag's verdict (:func:`verdict`): *explained by X* when ablation X moves the mean significantly (p < 0.05
against chapter 6) into the thesis's spread and Welch's test no longer separates it from the thesis's
(p >= 0.05); else *consistent with chance* when the sampling test does not reject (p >= 0.05); else *not
explained by any of the N ablations tried*.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd
from markupsafe import escape

from sarl_lib import files, paths, seeding
from sarl_lib.report import records, stats, tables
from sarl_lib.report.records import THESIS_COLUMNS
from sarl_lib.runs import chapter10, measures, params

RECORD = "ch10_deviations.json"
NOTEBOOK_PAGE = "ch10_deviations.html"
SIGNIFICANT = 0.05
#: The measures of Tables 6-2 ... 6-7: (key of our trial measures, key of the thesis's column, label).
MEASURES = (
    ("viapoint_distance", "viapoint_distance_mean", "viapoint distance [m]"),
    ("viaplane_sse_summary", "viaplane_sse_mean", "viaplane SSE [m²]"),
    ("n_queries", "n_queries_mean", "expert queries"),
)
N_BOOTSTRAP = 20_000
#: Fewest trials the bootstrap resamples (below, only Welch's test speaks for sampling).
MIN_BOOTSTRAP = 5
THESIS_N = 20


def _ms(values: Sequence[float]) -> tuple[float, float]:
    return measures.mean_std(values) if len(values) else (float("nan"), float("nan"))


def _finite(x: Any) -> bool:
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def _p(p: float) -> str:
    return f"{p:.2g}" if _finite(p) else "n/a (too few trials)"


def build_record(
    variants: Sequence[chapter10.Variant],
    trials: Mapping[str, Any],
    tables_of: Mapping[str, str],
    parameters: Mapping[str, Any],
) -> dict[str, Any]:
    """The record from the variants, their trials (:func:`sarl_lib.runs.chapter10.run_variants`) and each
    cell's thesis table (``tables_of``: cell -> "table-6-N")."""
    record: dict[str, Any] = {"parameters": dict(parameters), "cells": {}}
    for position, v in enumerate(variants):
        cell = record["cells"].setdefault(v.cell, {"table": tables_of[v.cell], "variants": {}})
        point = chapter10.BY_NAME[v.ablation].point if v.ablation in chapter10.BY_NAME else ""
        per_trial = [measures.trial_measures(r) for r in trials[v.spec_name].results]
        kept = [{k: t[k] for k in (*(m for m, _, _ in MEASURES), "viaplane_sse")} for t in per_trial]
        cell["variants"][v.ablation] = records.variant_entry(v, position, kept, point=point)
    return record


def save_record(record: Mapping[str, Any], folder: Path | None = None) -> Path:
    """``<folder>/ch10_deviations.json`` (default ``report/results``), canonical JSON, atomically."""
    return files.atomic_write(Path(folder or paths.report_dir() / "results") / RECORD, files.dumps(record))


def load_record(folder: Path | None = None) -> dict[str, Any] | None:
    path = Path(folder or paths.report_dir() / "results") / RECORD
    return json.loads(path.read_text()) if path.exists() else None


def thesis_cell(thesis_all: Mapping[str, Any], table: str, cell: str) -> dict[str, tuple[float, float]]:
    """The thesis's (mean, std) of each measure of :data:`MEASURES` that ``table`` gives for ``cell``."""
    column = thesis_all[table]["columns"][THESIS_COLUMNS[cell.split()[1]]]
    out = {}
    for ours, key, _ in MEASURES:
        std_key = key[: -len("_mean")] + "_std"
        if key in column and std_key in column:
            out[ours] = (float(column[key]), float(column[std_key]))
    return out


def values(variant: Mapping[str, Any], measure: str) -> list[float]:
    return [float(t[measure]) for t in variant["trials"] if t[measure] is not None]


def ordered(variants: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """A cell's variants in the order they were defined (a stored record has its keys sorted)."""
    return sorted(variants.items(), key=lambda item: item[1]["position"])


def flags(record: Mapping[str, Any], thesis_all: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The (cell, measure) whose chapter-6 mean lies outside the thesis's mean ± std."""
    out = []
    for cell, c in record["cells"].items():
        for measure, (t_mean, t_std) in thesis_cell(thesis_all, c["table"], cell).items():
            m, _ = _ms(values(c["variants"]["chapter6"], measure))
            if tables.flag_status(m, t_mean, t_std) == "outside":
                out.append((cell, measure))
    return out


def sampling(ours: Sequence[float], t_mean: float, t_std: float, *, seed: int) -> dict[str, float]:
    """Sampling as the cause of |mean(ours) - t_mean| (module docstring): bootstrap and Welch p.

    ``N_BOOTSTRAP`` resamples of two THESIS_N-trial means from ``ours`` shifted to mean ``t_mean`` (stream
    ``bootstrap`` of ``seed``); ``bootstrap p`` is the share whose difference is at least the observed one
    (NaN below MIN_BOOTSTRAP trials).
    """
    x = np.asarray(ours, float)
    m, s = _ms(x)
    _, p_welch = stats.welch_from_stats(m, s, len(x), t_mean, t_std, THESIS_N)
    if len(x) < MIN_BOOTSTRAP:  # resampling two or three trials says nothing
        return {"mean": m, "std": s, "n": len(x), "bootstrap p": float("nan"), "Welch p vs thesis": p_welch}
    rng = seeding.stream(seed, "bootstrap")
    centred = x - m + t_mean
    a = rng.choice(centred, size=(N_BOOTSTRAP, THESIS_N)).mean(axis=1)
    b = rng.choice(centred, size=(N_BOOTSTRAP, THESIS_N)).mean(axis=1)
    observed = abs(m - t_mean)
    p_boot = float(np.mean(np.abs(a - b) >= observed - 1e-12 * max(1.0, observed)))
    return {"mean": m, "std": s, "n": len(x), "bootstrap p": p_boot, "Welch p vs thesis": p_welch}


def variant_row(v: Mapping[str, Any], base: Mapping[str, Any], measure: str, thesis: tuple[float, float]):
    """One ablation's numbers on one (cell, measure): mean ± std, effects and tests (module docstring)."""
    t_mean, t_std = thesis
    xs, ref = values(v, measure), values(base, measure)
    m, s = _ms(xs)
    ref_m, _ = _ms(ref)
    _, p_ch6 = stats.welch(xs, ref) if v is not base else (float("nan"), float("nan"))
    _, p_thesis = stats.welch_from_stats(m, s, len(xs), t_mean, t_std, THESIS_N)
    return {
        "variant": v["label"],
        "decision": v["point"],
        "trials": len(xs),
        "mean": m,
        "std": s,
        "difference from chapter 6": m - ref_m,
        "difference / thesis std": (m - ref_m) / t_std if t_std > 0 else float("nan"),
        "Welch p vs chapter 6": p_ch6,
        "Welch p vs thesis": p_thesis,
        "inside the thesis's spread": tables.flag_status(m, t_mean, t_std) == "within",
    }


def cell_table(record: Mapping[str, Any], cell: str, measure: str, thesis_all: Mapping[str, Any]):
    """Every variant of ``cell`` on ``measure``: one :func:`variant_row` each, chapter 6's first."""
    c = record["cells"][cell]
    thesis = thesis_cell(thesis_all, c["table"], cell)[measure]
    base = c["variants"]["chapter6"]
    return pd.DataFrame([variant_row(v, base, measure, thesis) for _, v in ordered(c["variants"])])


def effects(record: Mapping[str, Any], thesis_all: Mapping[str, Any]) -> pd.DataFrame:
    """Long table of every ablation's effect: cell, table, measure, ablation, decision, effect in thesis
    stds, Welch p against chapter 6."""
    rows = []
    for cell, c in record["cells"].items():
        for measure, thesis in thesis_cell(thesis_all, c["table"], cell).items():
            base = c["variants"]["chapter6"]
            for name, v in ordered(c["variants"]):
                if name == "chapter6":
                    continue
                r = variant_row(v, base, measure, thesis)
                rows.append(
                    {
                        "cell": cell,
                        "table": c["table"],
                        "measure": measure,
                        "ablation": name,
                        "decision": v["point"],
                        "effect / thesis std": r["difference / thesis std"],
                        "Welch p vs chapter 6": r["Welch p vs chapter 6"],
                    }
                )
    return pd.DataFrame(
        rows,
        columns=[
            "cell",
            "table",
            "measure",
            "ablation",
            "decision",
            "effect / thesis std",
            "Welch p vs chapter 6",
        ],
    )


def verdict(record: Mapping[str, Any], cell: str, measure: str, thesis_all: Mapping[str, Any]) -> str:
    """The flag's verdict sentence (module docstring), every number from the record."""
    c = record["cells"][cell]
    t_mean, t_std = thesis_cell(thesis_all, c["table"], cell)[measure]
    df = cell_table(record, cell, measure, thesis_all)
    base, rest = df.iloc[0], df.iloc[1:]
    head = (
        f"{c['table']} {cell}, {measure}: {tables.format_number(base['mean'])} ± "
        f"{tables.format_number(base['std'])} against the thesis's {tables.format_number(t_mean)} ± "
        f"{tables.format_number(t_std)}"
    )
    explains = rest[
        rest["inside the thesis's spread"]
        & (rest["Welch p vs chapter 6"] < SIGNIFICANT)
        & (rest["Welch p vs thesis"] >= SIGNIFICANT)
    ]
    if len(explains):
        parts = [
            f"{r['variant']} ({tables.format_number(r['mean'])}, p = {r['Welch p vs chapter 6']:.2g} against "
            f"chapter 6)"
            for _, r in explains.iterrows()
        ]
        return f"{head}: explained by {'; '.join(parts)}."
    s = sampling(
        values(c["variants"]["chapter6"], measure), t_mean, t_std, seed=record["parameters"]["master_seed"]
    )
    boot_ok = not _finite(s["bootstrap p"]) or s["bootstrap p"] >= SIGNIFICANT
    if s["Welch p vs thesis"] >= SIGNIFICANT and boot_ok:
        return (
            f"{head}: consistent with chance (p = {s['Welch p vs thesis']:.2g}, Welch; bootstrap p = "
            f"{_p(s['bootstrap p'])})."
        )
    return (
        f"{head}: not explained by any of the {len(rest)} ablations tried (sampling: Welch p = "
        f"{s['Welch p vs thesis']:.2g}, bootstrap p = {_p(s['bootstrap p'])})."
    )


#: The decisions-table point measured on chapter 6's own trials: the viaplane SSE summed over 601-800.
SSE_POINT = "Viaplane SSE of the tables"


def decision_effects(record: Mapping[str, Any] | None, thesis_all: Mapping[str, Any]) -> dict[str, float]:
    """Per decision (``point``), the largest |effect| in thesis stds over the cells and measures it ran on.

    The viaplane SSE's samples (:data:`SSE_POINT`) need no ablation: the expert's 601-800 sum against the
    tables' 600-800 sum of chapter 6's trials."""
    if record is None:
        return {}
    df = effects(record, thesis_all)
    df = df[df["effect / thesis std"].apply(_finite)]
    out = {k: float(g["effect / thesis std"].abs().max()) for k, g in df.groupby("decision")}
    for a in chapter10.ABLATIONS:  # the points one change covers together
        out.update({point: out[a.point] for point in a.also if a.point in out})
    sse = []
    for cell, c in record["cells"].items():
        thesis = thesis_cell(thesis_all, c["table"], cell).get("viaplane_sse_summary")
        base = c["variants"]["chapter6"]
        if thesis and thesis[1] > 0:
            a, b = _ms(values(base, "viaplane_sse")), _ms(values(base, "viaplane_sse_summary"))
            sse.append(abs(a[0] - b[0]) / thesis[1])
    if sse:
        out[SSE_POINT] = max(sse)
    return out


def largest_effects(
    record: Mapping[str, Any], thesis_all: Mapping[str, Any], n: int = 3
) -> list[tuple[str, float]]:
    """The ``n`` decisions with the largest measured effect, largest first."""
    return sorted(decision_effects(record, thesis_all).items(), key=lambda kv: -kv[1])[:n]


# -- tables and the index page ----------------------------------------------------------------------------
def sampling_table(record: Mapping[str, Any], thesis_all: Mapping[str, Any]) -> pd.DataFrame:
    """Table 10-1: per flagged cell, chapter 6's mean ± std, the thesis's, and the sampling tests."""
    rows = []
    for cell, measure in flags(record, thesis_all):
        c = record["cells"][cell]
        t_mean, t_std = thesis_cell(thesis_all, c["table"], cell)[measure]
        s = sampling(
            values(c["variants"]["chapter6"], measure),
            t_mean,
            t_std,
            seed=record["parameters"]["master_seed"],
        )
        rows.append(
            {
                "table": c["table"],
                "cell": cell,
                "measure": measure,
                "chapter 6 mean": s["mean"],
                "chapter 6 std": s["std"],
                "trials": s["n"],
                "thesis mean": t_mean,
                "thesis std": t_std,
                "bootstrap p": s["bootstrap p"],
                "Welch p vs thesis": s["Welch p vs thesis"],
            }
        )
    return pd.DataFrame(rows)


def unflagged_table(record: Mapping[str, Any], thesis_all: Mapping[str, Any], top: int = 3) -> pd.DataFrame:
    """Per unflagged (cell, measure), the ``top`` ablations with the largest |effect| in thesis stds."""
    flagged = set(flags(record, thesis_all))
    df = effects(record, thesis_all)
    rows = []
    for (cell, measure), g in df.groupby(["cell", "measure"], sort=False):
        if (cell, measure) in flagged:
            continue
        g = g[g["effect / thesis std"].apply(_finite)]
        g = g.reindex(g["effect / thesis std"].abs().sort_values(ascending=False).index).head(top)
        rows += g.to_dict("records")
    return pd.DataFrame(rows, columns=df.columns)


def decisions_table(
    record: Mapping[str, Any] | None, thesis_all: Mapping[str, Any], points, ran
) -> pd.DataFrame:
    """The decisions table's points: the ablation or why none, and the largest |effect| in thesis stds."""
    measured = decision_effects(record, thesis_all)
    rows = chapter10.coverage(points, ran)
    for r in rows:
        r["largest |effect| / thesis std"] = measured.get(r["point"], float("nan"))
    return pd.DataFrame(rows)


def save_tables(record: Mapping[str, Any], thesis_all: Mapping[str, Any], points, folder: Path | None = None):
    """Tables 10-1 (sampling), 10-2 ... (one per flagged cell), then the unflagged cells' largest effects and
    the decisions table; returns the written paths."""
    ran = {n for c in record["cells"].values() for n in c["variants"]}
    out = tables.save_table(
        sampling_table(record, thesis_all),
        "table-10-1",
        folder=folder,
        caption="Table 10-1: sampling as the cause of each flag: the bootstrap probability that two "
        "20-trial means of chapter 6's trials, centred on the thesis's mean, differ as much as ours and the "
        "thesis's, and Welch's test of our mean ± std against the thesis's (n = 20).",
    )
    n = 2
    for cell, measure in flags(record, thesis_all):
        out += tables.save_table(
            cell_table(record, cell, measure, thesis_all),
            f"table-10-{n}",
            folder=folder,
            caption=f"Table 10-{n}: every ablation of {cell}, {measure}: mean ± std (N - 1), the difference "
            "from chapter 6 (also in thesis stds), Welch p against chapter 6's trials and the thesis's "
            "summary, and whether the mean lies within the thesis's mean ± std.",
        )
        n += 1
    out += tables.save_table(
        unflagged_table(record, thesis_all),
        f"table-10-{n}",
        folder=folder,
        caption=f"Table 10-{n}: per unflagged cell and measure, the three ablations that move it most "
        "(difference from chapter 6 in thesis stds).",
    )
    out += tables.save_table(
        decisions_table(record, thesis_all, points, ran),
        f"table-10-{n + 1}",
        folder=folder,
        caption=f"Table 10-{n + 1}: the decisions table, ablated.",
    )
    return out


def index_section(report: Path | None = None, thesis_all: Mapping[str, Any] | None = None) -> str:
    """The index page's chapter-10 section (HTML): the verdicts and the three largest effects; "" without a
    record. Every text from the record is escaped."""
    record = load_record(Path(report or paths.report_dir()) / "results")
    if record is None:
        return ""
    thesis_all = thesis_all or params.thesis_values()
    items = [verdict(record, cell, measure, thesis_all) for cell, measure in flags(record, thesis_all)]
    items = items or ["No chapter-6 mean of these cells lies outside the thesis's spread."]
    top = "; ".join(f"{point} ({v:.2g} thesis stds)" for point, v in largest_effects(record, thesis_all))
    items.append(f"Largest measured effects of following the other side: {top or 'none measured'}.")
    return "<ul>" + "".join(f"<li>{escape(i)}</li>" for i in items) + "</ul>"
