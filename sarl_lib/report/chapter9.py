"""Chapter 9 in the report: its record, Tables 9-1 ... 9-4 and the verdict sentences.

The record ``report/results/ch9_feedback.json`` holds, per group (a chapter-6 experiment and reward model),
every feedback variant's per-trial measures (:func:`sarl_lib.runs.chapter9.trial_measures`) and summary
(:func:`summary`), the costs per query kind and where they come from, and the 1 cm target. Tables
``report/tables/table-9-N.{csv,md}``:

* 9-1 (viapoint task) and 9-2 (viapoint + viaplane): one row per (model, variant): mean ± std (N - 1) of the
  final viapoint distance, viaplane SSE (600-800, as the thesis's tables), queries in all and by kind, the
  effort under the assumed costs; the queries to 1 cm (reached / censored, the Kaplan-Meier median and the
  mean with censored trials at their total, a lower bound when any is censored); Welch tests against the
  group's ratings-only variant.
* 9-3, at equal queries: each variant against ratings only (and the mixed ones against comparisons only),
  the viapoint distance both had reached at the same query budget (:func:`budget`), Welch tests.
* 9-4, the moonshot (issue 19 item 6): per variant, mean final distance and queries, and the distance
  reached within :data:`MOONSHOT_QUERIES` queries.

Like the chapter-6 and chapter-8 records, the record and tables hold only what the trials decide.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from sarl_lib import files, paths
from sarl_lib.report import records, stats, tables
from sarl_lib.runs import chapter9, measures

RECORD = "ch9_feedback.json"
#: Table number (table-9-N) of each table: the two tasks' (by chapter-6 experiment), then the two across both.
TABLES = {**chapter9.EXPERIMENTS, "equal_queries": 3, "moonshot": 4}
#: A short title of each table (the index page's headings).
TITLES = {
    "viapoint_computer": "the viapoint task (Table 6-2's setting)",
    "viaplane_computer": "viapoint + viaplane (Table 6-4's setting)",
    "equal_queries": "at equal queries",
    "moonshot": "the moonshot (<= 5 mm with <= 20 queries)",
}
#: The keys of :data:`TABLES` whose table is one task's (Tables 9-1, 9-2: :func:`feedback_table`).
TASKS = tuple(chapter9.EXPERIMENTS)
#: Table stems this module writes (the finish step requires them; the index shows them).
TABLE_STEMS = tuple(f"table-9-{n}" for n in TABLES.values())
SIGNIFICANT = 0.05
#: The moonshot of issue 19 item 6: mean final viapoint distance [m] and queries in all (means over trials).
MOONSHOT_DISTANCE = 5e-3
MOONSHOT_QUERIES = 20
#: The thesis's single GP on the viapoint task (Table 6-2): distance [m], queries.
THESIS_SINGLE = (1.5e-2, 20.5)
#: Measures averaged by :func:`summary`.
AVERAGED = (
    "viapoint_distance",
    "viaplane_sse_summary",
    "n_queries",
    "n_initial_queries",
    *(f"n_{k}" for k in chapter9.KINDS),
    "effort",
)
#: (measure key, column label) of the Welch tests against ratings only in Tables 9-1 and 9-2.
TESTED = (
    ("viapoint_distance", "viapoint distance"),
    ("viaplane_sse_summary", "viaplane SSE"),
    ("n_queries", "queries"),
    ("effort", "effort"),
)
#: Pairs of Table 9-3: (variant, against).
PAIRS = (
    ("comparisons", "ratings"),
    ("mixed", "ratings"),
    ("mixed", "comparisons"),
    ("mixed_cost", "ratings"),
    ("mixed_cost", "comparisons"),
)


def _finite(x: Any) -> bool:
    """A number that is neither NaN, infinite nor None (a stored record holds NaN as null)."""
    return x is not None and math.isfinite(x)


def _ms(values: Sequence[Any]) -> tuple[float, float]:
    vals = [v for v in values if v is not None]
    return measures.mean_std(vals) if vals else (float("nan"), float("nan"))


def summary(trials: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Mean and std over trials of the measures of Tables 9-N, and the queries to the target.

    ``<measure>_mean`` / ``_std`` (N - 1) of :data:`AVERAGED`; ``n_reached`` / ``n_censored`` trials;
    ``to_target_km_median`` the Kaplan-Meier median of the queries to the target (``inf``: more than half
    censored; :func:`sarl_lib.report.stats.kaplan_meier_median`); ``to_target_mean`` their mean with each
    censored trial at its total queries, a lower bound of the true mean when ``n_censored`` > 0."""
    out: dict[str, Any] = {"n_trials": len(trials)}
    for key in AVERAGED:
        out[f"{key}_mean"], out[f"{key}_std"] = _ms([t[key] for t in trials])
    times = [t["queries_to_target"] for t in trials]
    reached = [bool(t["reached_target"]) for t in trials]
    out["n_reached"], out["n_censored"] = sum(reached), len(reached) - sum(reached)
    out["to_target_km_median"] = stats.kaplan_meier_median(times, reached)
    out["to_target_mean"] = float(np.mean(times)) if times else float("nan")
    return out


def build_record(
    variants: Sequence[chapter9.Variant],
    trials: Mapping[str, Any],
    parameters: Mapping[str, Any],
    costs: chapter9.Costs,
    target: float,
) -> dict[str, Any]:
    """The chapter-9 record from the variants and their trials (:func:`sarl_lib.runs.chapter9.run_variants`).

    ``costs`` (:func:`sarl_lib.runs.chapter9.query_costs`) weigh the effort; ``target`` [m] is the viapoint
    distance the queries to the target are counted to."""
    record: dict[str, Any] = {
        "parameters": dict(parameters),
        "costs": costs.to_dict(),
        "target_distance": float(target),
        "groups": {},
    }
    for position, v in enumerate(variants):
        group = record["groups"].setdefault(
            v.group, {"experiment": v.experiment, "model": v.model, "variants": {}}
        )
        per_trial = [
            chapter9.trial_measures(r, costs=costs, target=target) for r in trials[v.spec_name].results
        ]
        group["variants"][v.name] = records.variant_entry(v, position, per_trial, summary=summary(per_trial))
    return record


def results_dir() -> Path:
    """``report/results`` (the chapter-6 records' folder)."""
    return paths.report_dir() / "results"


def save_record(record: Mapping[str, Any], folder: Path | None = None) -> Path:
    """Write the record to ``<folder>/ch9_feedback.json`` (default ``report/results``), atomically, as
    canonical JSON (sorted keys, NaN and infinity as null)."""
    return files.atomic_write(Path(folder or results_dir()) / RECORD, files.dumps(record))


def load_record(folder: Path | None = None) -> dict[str, Any] | None:
    path = Path(folder or results_dir()) / RECORD
    return json.loads(path.read_text()) if path.exists() else None


def ordered(variants: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """A group's variants in the order they were defined (a stored record has its keys sorted)."""
    return sorted(variants.items(), key=lambda item: item[1]["position"])


def groups(record: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """The record's groups in the order their variants were defined."""
    return sorted(
        record["groups"].items(),
        key=lambda item: min(v["position"] for v in item[1]["variants"].values()),
    )


def _number(x: Any) -> float:
    """A record's number: None (a NaN or an infinity written as null) is NaN."""
    return float("nan") if x is None else float(x)


def _against_ratings(v: Mapping[str, Any], ref: Mapping[str, Any] | None, key: str) -> tuple[float, float]:
    if ref is None or v is ref:
        return float("nan"), float("nan")
    return stats.welch([t[key] for t in v["trials"]], [t[key] for t in ref["trials"]])


# -- Tables 9-1 and 9-2: one task ------------------------------------------------------------------------
def feedback_table(record: Mapping[str, Any], experiment: str) -> pd.DataFrame:
    """Table 9-N of one task (chapter-6 ``experiment``): one row per (model, variant), Welch tests against
    the group's ratings-only variant."""
    rows = []
    for _, group in groups(record):
        if group["experiment"] != experiment:
            continue
        ref = group["variants"].get("ratings")
        for _, v in ordered(group["variants"]):
            s = v["summary"]
            row = {"model": f"{group['model']} GP", "variant": v["label"], "trials": s["n_trials"]}
            for key, label in (
                ("viapoint_distance", "viapoint distance [m]"),
                ("viaplane_sse_summary", "viaplane SSE [m^2]"),
                ("n_queries", "queries"),
            ):
                row[f"{label} mean"], row[f"{label} std"] = s[f"{key}_mean"], s[f"{key}_std"]
            row.update({f"{k}s mean": s[f"n_{k}_mean"] for k in chapter9.KINDS})
            row["effort [s, assumed costs] mean"] = s["effort_mean"]
            row["effort [s, assumed costs] std"] = s["effort_std"]
            row["reached 1 cm"], row["censored"] = s["n_reached"], s["n_censored"]
            km = _number(s["to_target_km_median"])
            row["queries to 1 cm, KM median"] = km if _finite(km) else float("nan")
            row["queries to 1 cm, mean (censored at total)"] = s["to_target_mean"]
            row["that mean is a lower bound"] = bool(s["n_censored"])
            for key, label in TESTED:
                row[f"Welch t {label}"], row[f"Welch p {label}"] = _against_ratings(v, ref, key)
            rows.append(row)
    return pd.DataFrame(rows)


def _cost_note(record: Mapping[str, Any]) -> str:
    c = record["costs"]
    what = "ASSUMED" if c["assumed"] else "measured"
    return (
        f"Effort: queries x cost per query, costs {what}: {tables.format_number(c['rating'])} s per rating, "
        f"{tables.format_number(c['comparison'])} s per comparison ({c['source']})."
    )


def table_caption(record: Mapping[str, Any], key: str) -> str:
    """The Markdown caption of Table 9-N (``key``: a chapter-6 experiment, "equal_queries" or
    "moonshot")."""
    n = TABLES[key]
    target = tables.format_number(record["target_distance"] * 100)
    if key in chapter9.EXPERIMENTS:
        return (
            f"Table 9-{n}: {chapter9.QUESTION} Task of `{key}` (chapter 6), single and multi GP. Mean "
            "and std (N - 1) over trials of the final noiseless rollout; queries include the initial ones; "
            f"{_cost_note(record)} Queries to {target} cm: until the validation rollout first comes within "
            f"{target} cm of the viapoint; a trial that never does is censored at its total queries; KM "
            "median = Kaplan-Meier median (empty: more than half censored); the mean counts censored trials "
            "at their total, a lower bound when any is censored. Welch tests (two-sided) against ratings "
            "only."
        )
    if key == "equal_queries":
        return (
            f"Table 9-{n}: at equal queries. Each variant against another at the query budget Q = the "
            "lower of their mean total queries (rounded down): the viapoint distance of each trial's last "
            "validation rollout asked with at most Q queries; Welch tests (two-sided)."
        )
    return (
        f"Table 9-{n}: the moonshot: a mean final viapoint distance <= {MOONSHOT_DISTANCE:g} m with <= "
        f"{MOONSHOT_QUERIES} queries in all (means over trials; the thesis's single GP: "
        f"{THESIS_SINGLE[0]:g} m at {THESIS_SINGLE[1]:g}); and the distance reached within "
        f"{MOONSHOT_QUERIES} queries."
    )


# -- Table 9-3: at equal queries ---------------------------------------------------------------------------
def budget(a: Mapping[str, Any], b: Mapping[str, Any]) -> int:
    """The query budget at which variants ``a`` and ``b`` are compared: the lower of their mean total
    queries, rounded down (a budget both spent on average, so neither is credited with queries it did not
    ask)."""
    return int(math.floor(min(a["summary"]["n_queries_mean"], b["summary"]["n_queries_mean"])))


def at_budget(v: Mapping[str, Any], q: float, measure: str = "viapoint_distance") -> list[float]:
    """Each trial's ``measure`` ("viapoint_distance" or "viaplane_sse") at query budget ``q``
    (:func:`sarl_lib.runs.chapter9.value_at_budget` of its validation curve)."""
    return [chapter9.value_at_budget(t[f"curve_{measure}"], t["curve_n_queries"], q) for t in v["trials"]]


def _outcome(a: float, b: float, p: float, name_a: str, name_b: str) -> str:
    if not _finite(p):
        return "not testable"
    if p >= SIGNIFICANT:
        return "no significant difference"
    return f"{name_a} beat {name_b}" if a < b else f"{name_b} beat {name_a}"


def equal_queries_table(record: Mapping[str, Any]) -> pd.DataFrame:
    """Table 9-3: every pair of :data:`PAIRS` per group, the viapoint distance at their common budget."""
    rows = []
    for _, group in groups(record):
        vs = group["variants"]
        for name, against in PAIRS:
            if name not in vs or against not in vs:
                continue
            q = budget(vs[name], vs[against])
            a, b = at_budget(vs[name], q), at_budget(vs[against], q)
            t, p = stats.welch(a, b)
            ma, mb = float(np.mean(a)), float(np.mean(b))
            rows.append(
                {
                    "experiment": group["experiment"],
                    "model": f"{group['model']} GP",
                    "variant": vs[name]["label"],
                    "against": vs[against]["label"],
                    "budget Q [queries]": q,
                    "variant distance at Q [m] mean": ma,
                    "against distance at Q [m] mean": mb,
                    "Welch t": t,
                    "Welch p": p,
                    "outcome": _outcome(ma, mb, p, name, against),
                }
            )
    return pd.DataFrame(rows)


# -- Table 9-4: the moonshot ---------------------------------------------------------------------------------
def moonshot_table(record: Mapping[str, Any]) -> pd.DataFrame:
    """Table 9-4: per variant the mean final distance and queries, whether they meet the moonshot, and
    the mean distance within :data:`MOONSHOT_QUERIES` queries (:func:`at_budget`)."""
    rows = []
    for _, group in groups(record):
        for _, v in ordered(group["variants"]):
            s = v["summary"]
            d, q = s["viapoint_distance_mean"], s["n_queries_mean"]
            rows.append(
                {
                    "experiment": group["experiment"],
                    "model": f"{group['model']} GP",
                    "variant": v["label"],
                    "final viapoint distance [m] mean": d,
                    "queries mean": q,
                    "meets the moonshot": bool(d <= MOONSHOT_DISTANCE and q <= MOONSHOT_QUERIES),
                    f"distance within {MOONSHOT_QUERIES} queries [m] mean": float(
                        np.mean(at_budget(v, MOONSHOT_QUERIES))
                    ),
                }
            )
    return pd.DataFrame(rows)


def chapter_tables(record: Mapping[str, Any]) -> dict[str, pd.DataFrame]:
    """Every Table 9-N of the record, by :data:`TABLES` key (a task without groups has none)."""
    out = {
        e: feedback_table(record, e)
        for e in chapter9.EXPERIMENTS
        if any(g["experiment"] == e for g in record["groups"].values())
    }
    out["equal_queries"] = equal_queries_table(record)
    out["moonshot"] = moonshot_table(record)
    return out


def save_tables(record: Mapping[str, Any], folder: Path | None = None) -> list[Path]:
    """Write ``table-9-N.{csv,md}`` (:func:`sarl_lib.report.tables.save_table`) for every table of the
    record."""
    written = []
    for key, df in chapter_tables(record).items():
        written += tables.save_table(
            df, f"table-9-{TABLES[key]}", folder=folder, caption=table_caption(record, key)
        )
    return written


# -- verdicts ------------------------------------------------------------------------------------------------
def _f(x: Any, digits: int = 2) -> str:
    return tables.format_number(float(x), digits) if _finite(x) else "n/a"


def _p(p: float) -> str:
    return f"p = {p:.2g}" if _finite(p) else "p n/a"


def _pair_verdict(group: Mapping[str, Any], name: str, against: str) -> str:
    """One pair of Table 9-3 as a sentence: distances at the common budget, Welch p, the outcome."""
    vs = group["variants"]
    q = budget(vs[name], vs[against])
    a, b = at_budget(vs[name], q), at_budget(vs[against], q)
    _, p = stats.welch(a, b)
    ma, mb = float(np.mean(a)), float(np.mean(b))
    return (
        f"at {q} queries {vs[name]['label']} reaches {_f(ma)} m against {vs[against]['label']}'s {_f(mb)} m "
        f"(Welch {_p(p)}): {_outcome(ma, mb, p, name, against)}"
    )


def _beats(group: Mapping[str, Any], name: str, against: str) -> bool:
    """Whether ``name`` is significantly closer to the viapoint than ``against`` at their common budget."""
    vs = group["variants"]
    q = budget(vs[name], vs[against])
    a, b = at_budget(vs[name], q), at_budget(vs[against], q)
    _, p = stats.welch(a, b)
    return _finite(p) and p < SIGNIFICANT and float(np.mean(a)) < float(np.mean(b))


def _reach(v: Mapping[str, Any], target_cm: str) -> str:
    s = v["summary"]
    km = _number(s["to_target_km_median"])
    median = f"median {_f(km, 3)} queries" if _finite(km) else "median not reached"
    return f"{v['label']} {median} ({s['n_censored']} of {s['n_trials']} never within {target_cm} cm)"


def group_verdicts(label: str, group: Mapping[str, Any], target_cm: str) -> list[str]:
    """The sentences of one group: comparisons against ratings, whether mixing beats both, the queries
    to the target."""
    vs, out = group["variants"], []
    if "comparisons" in vs and "ratings" in vs:
        out.append(f"{label}: {_pair_verdict(group, 'comparisons', 'ratings')}.")
    for mixed in ("mixed", "mixed_cost"):
        if not all(k in vs for k in (mixed, "ratings", "comparisons")):
            continue
        both = _beats(group, mixed, "ratings") and _beats(group, mixed, "comparisons")
        out.append(
            f"{label}: {vs[mixed]['label']} {'beats' if both else 'does not beat'} both: "
            f"{_pair_verdict(group, mixed, 'ratings')}; {_pair_verdict(group, mixed, 'comparisons')}."
        )
    out.append(
        f"{label}: queries until within {target_cm} cm of the viapoint (Kaplan-Meier): "
        + "; ".join(_reach(v, target_cm) for _, v in ordered(vs))
        + "."
    )
    return out


def moonshot_verdict(record: Mapping[str, Any]) -> str:
    """Issue 19 item 6: which variants meet the moonshot, or how far the best is."""
    df = moonshot_table(record)
    goal = f"a mean final viapoint distance <= {MOONSHOT_DISTANCE:g} m with <= {MOONSHOT_QUERIES} queries"
    if df.empty:
        return f"Moonshot ({goal}): no trials."
    name = df["experiment"] + " " + df["model"] + ": " + df["variant"]
    met = df[df["meets the moonshot"]]
    if len(met):
        return (
            f"Moonshot ({goal}): met by "
            + "; ".join(
                f"{n} ({_f(d)} m at {_f(q, 3)} queries)"
                for n, d, q in zip(
                    name[met.index], met["final viapoint distance [m] mean"], met["queries mean"]
                )
            )
            + "."
        )
    within = df[f"distance within {MOONSHOT_QUERIES} queries [m] mean"]
    i = int(within.idxmin())
    cheap = df[df["queries mean"] <= MOONSHOT_QUERIES]
    text = (
        f"Moonshot ({goal}): not met. Closest within {MOONSHOT_QUERIES} queries: {name[i]}, "
        f"{_f(within[i])} m ({_f(within[i] / MOONSHOT_DISTANCE)} x the goal; the thesis's single GP "
        f"{THESIS_SINGLE[0]:g} m at {THESIS_SINGLE[1]:g} queries)"
    )
    if len(cheap):
        j = int(cheap["final viapoint distance [m] mean"].idxmin())
        text += (
            f"; lowest final distance among variants with <= {MOONSHOT_QUERIES} queries on average: "
            f"{name[j]}, "
            f"{_f(df['final viapoint distance [m] mean'][j])} m at {_f(df['queries mean'][j], 3)} queries"
        )
    best = int(df["final viapoint distance [m] mean"].idxmin())
    if len(cheap) and best == int(cheap["final viapoint distance [m] mean"].idxmin()):
        return text + "; it is also the lowest final distance of all."
    return text + (
        f"; lowest final distance of all: {name[best]}, "
        f"{_f(df['final viapoint distance [m] mean'][best])} m at {_f(df['queries mean'][best], 3)} queries."
    )


def verdicts(record: Mapping[str, Any]) -> list[str]:
    """One sentence per finding, every number from the record: per group (in the record's order)
    :func:`group_verdicts`, then :func:`moonshot_verdict`."""
    target_cm = tables.format_number(record["target_distance"] * 100)
    out = []
    for label, group in groups(record):
        out += group_verdicts(label, group, target_cm)
    return out + [moonshot_verdict(record)]


# -- what the figures draw -------------------------------------------------------------------------------
#: Figure names (report/figures) and captions of chapter 9, in the notebook's order.
FIGURES = {
    "fig-9-1-accuracy-vs-queries": "final viapoint distance against the queries that bought it, every trial "
    "(faint) and each variant's mean ± standard error; the shaded corner is the moonshot, the open square "
    "the thesis's single GP (Table 6-2)",
    "fig-9-2-accuracy-vs-effort": "final viapoint distance against the effort under the ASSUMED costs per "
    "query kind, every trial and each variant's mean ± standard error",
    "fig-9-3-learning-curves-vs-queries": "learning curves against queries: the viapoint distance (and the "
    "viaplane SSE 601-800) each trial had reached with at most that many queries, mean ± standard error",
}
MEASURE_LABELS = {"viapoint_distance": "viapoint distance [m]", "viaplane_sse": "viaplane SSE 601-800 [m²]"}


def accuracy_panels(record: Mapping[str, Any], x: str = "n_queries") -> dict[str, dict[str, tuple]]:
    """Per group ("<experiment>: <model> GP") and variant, ``(x, final viapoint distance)`` of every trial
    (``x`` a trial measure: "n_queries" or "effort"), for
    :func:`sarl_lib.figures.query_efficiency.accuracy_vs_queries`."""
    return {
        f"{g['experiment']}: {g['model']} GP": {
            v["label"]: ([t[x] for t in v["trials"]], [t["viapoint_distance"] for t in v["trials"]])
            for _, v in ordered(g["variants"])
        }
        for _, g in groups(record)
    }


def moonshot_marks(record: Mapping[str, Any]) -> tuple[dict, dict]:
    """The goal corner and the thesis's single-GP point of the viapoint task's panels of
    :func:`accuracy_panels`: ``(goal, references)``."""
    titles = [f"{g['experiment']}: {g['model']} GP" for _, g in groups(record)]
    viapoint = [t for t in titles if t.startswith("viapoint_computer")]
    goal = {t: (MOONSHOT_QUERIES, MOONSHOT_DISTANCE) for t in viapoint}
    thesis = {t: {"thesis single GP (Table 6-2)": THESIS_SINGLE[::-1]} for t in viapoint if "single" in t}
    return goal, thesis


def query_budgets(record: Mapping[str, Any]) -> np.ndarray:
    """``0, 1, ..., the most queries any trial asked``: the x of the learning curves against queries."""
    most = max(
        max(t["n_queries"] for t in v["trials"]) for _, g in groups(record) for v in g["variants"].values()
    )
    return np.arange(int(most) + 1, dtype=float)


def curve_panels(record: Mapping[str, Any], budgets: Sequence[float]) -> dict[str, dict[str, np.ndarray]]:
    """Per group and measure (the viaplane SSE on the viaplane task only) and variant, ``(n_trials,
    len(budgets))`` values at each budget (:func:`at_budget`), for
    :func:`sarl_lib.figures.curves.learning_curves` with ``x = budgets``."""
    out = {}
    for _, g in groups(record):
        for measure, label in MEASURE_LABELS.items():
            if measure == "viaplane_sse" and "viaplane" not in g["experiment"]:
                continue
            out[f"{g['experiment']}: {g['model']} GP, {label}"] = {
                v["label"]: np.array([at_budget(v, q, measure) for q in budgets]).T
                for _, v in ordered(g["variants"])
            }
    return out


# -- the index page's tables ----------------------------------------------------------------------------
def _pm(mean: Any, std: Any) -> str:
    if not _finite(mean):
        return ""
    return (
        f"{tables.format_number(mean)} ± {tables.format_number(std)}"
        if _finite(std)
        else tables.format_number(mean)
    )


def compact_table(df: pd.DataFrame) -> pd.DataFrame:
    """Table 9-1 or 9-2 narrowed for the index page.

    Model and variant, trials, each measure as "mean ± std", the queries by kind, reached / censored and
    the Kaplan-Meier median of the queries to 1 cm, and the Welch p-values against ratings only in one
    column. The CSV and Markdown files keep every column."""
    rows = []
    for _, r in df.iterrows():
        out = {"model, variant": f"{r['model']}: {r['variant']}", "trials": int(r["trials"])}
        for label in ("viapoint distance [m]", "viaplane SSE [m^2]", "queries"):
            out[label] = _pm(r.get(f"{label} mean"), r.get(f"{label} std"))
        out["ratings / comparisons"] = " / ".join(
            tables.format_number(r[f"{k}s mean"]) for k in chapter9.KINDS
        )
        out["effort [s, ASSUMED costs]"] = _pm(
            r["effort [s, assumed costs] mean"], r["effort [s, assumed costs] std"]
        )
        out["within 1 cm / censored"] = f"{int(r['reached 1 cm'])} / {int(r['censored'])}"
        km = r["queries to 1 cm, KM median"]
        out["queries to 1 cm (KM median)"] = tables.format_number(km) if _finite(km) else "not reached"
        out["Welch p vs ratings: distance / SSE / queries"] = " / ".join(
            f"{p:.2g}" if _finite(p) else "–"
            for p in (r[f"Welch p {k}"] for k in ("viapoint distance", "viaplane SSE", "queries"))
        )
        rows.append(out)
    return pd.DataFrame(rows)
