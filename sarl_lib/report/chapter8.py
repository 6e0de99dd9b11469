"""Chapter 8 in the report: its record, Tables 8-1 ... 8-3, the verdict sentences and the index page's
section.

The record ``report/results/ch8_beyond.json`` holds, per question (:data:`sarl_lib.runs.chapter8.QUESTIONS`)
and group (the chapter-6 experiment and reward model it varies), every variant's per-trial measures
(:func:`sarl_lib.runs.chapter8.trial_measures`) and summary. Tables ``report/tables/table-8-N.{csv,md}`` have
one row per variant: mean ± std (N - 1) of the viapoint distance, the viaplane SSE (samples 600-800, as the
thesis's tables), the expert ratings, the per-segment shares of the active queries and the focus share,
and Welch tests (unequal variances, two-sided) of each measure against the group's thesis variant. Like the
chapter-6 records, the record and tables hold only what the trials decide: equal trials give equal bytes.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd
from markupsafe import Markup

from sarl_lib import files, paths
from sarl_lib.report import records, stats, tables
from sarl_lib.report.html import html_table
from sarl_lib.runs import cache, chapter8, measures, params

RECORD = "ch8_beyond.json"
#: Measures compared by Welch tests: (key in the trial measures, column label).
TESTED = (
    ("viapoint_distance", "viapoint distance"),
    ("viaplane_sse_summary", "viaplane SSE"),
    ("n_ratings", "ratings"),
    ("focus_share", "focus share"),
)
SIGNIFICANT = 0.05


def thesis_search(thesis_all: Mapping[str, Any]) -> dict[str, float]:
    """The thesis's single-GP query count that question 3 tests against.

    The thesis's single-GP query count of Table 6-2 (mean, std over n = 20 trials) from
    ``thesis_values.yaml``: what question 3 tests against."""
    col = thesis_all["table-6-2"]["columns"]["single_gp"]
    return {"mean": float(col["n_queries_mean"]), "std": float(col["n_queries_std"]), "n": 20}


#: Table stems this module writes (the index shows them in its chapter-8 section).
TABLE_STEMS = tuple(f"table-8-{n}" for n in chapter8.TABLES.values())


def _ms(values: Sequence[Any]) -> tuple[float, float]:
    vals = [v for v in values if v is not None]
    return measures.mean_std(vals) if vals else (float("nan"), float("nan"))


def summary(trials: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """Mean and std over trials of each measure of Tables 8-N.

    Mean and std over trials of each measure of the tables; segment shares averaged over the trials that
    asked active queries."""
    out: dict[str, float] = {"n_trials": len(trials)}
    for key in (
        "viapoint_distance",
        "viaplane_sse_summary",
        "n_ratings",
        "n_active_queries",
        "n_volunteered",
        "n_random",
        "focus_share",
    ):
        out[f"{key}_mean"], out[f"{key}_std"] = _ms([t[key] for t in trials])
    shares = [t["segment_shares"] for t in trials if t["segment_shares"] is not None]
    for s in range(4):
        out[f"share_{s + 1}"] = float(np.mean([x[s] for x in shares])) if shares else float("nan")
    searches = sum(t["n_searches"] for t in trials)
    out["searches_capped"] = (
        sum(t["n_searches_capped"] for t in trials) / searches if searches else float("nan")
    )
    return out


def build_record(
    variants: Sequence[chapter8.Variant],
    trials: Mapping[str, Any],
    parameters: Mapping[str, Any],
    rates: Mapping[str, float],
) -> dict[str, Any]:
    """The chapter-8 record from the variants and their trials
    (:func:`sarl_lib.runs.chapter8.run_variants`)."""
    record: dict[str, Any] = {
        "parameters": dict(parameters),
        "queries_per_update": {k: float(v) for k, v in rates.items()},
        "questions": {},
    }
    for position, v in enumerate(variants):
        q = record["questions"].setdefault(
            v.question, {"question": chapter8.QUESTIONS[v.question], "groups": {}}
        )
        per_trial = [chapter8.trial_measures(r) for r in trials[v.spec_name].results]
        q["groups"].setdefault(v.group, {})[v.name] = records.variant_entry(
            v, position, per_trial, trial_fn=cache.function_name(v.trial_fn), summary=summary(per_trial)
        )
    return record


def results_dir() -> Path:
    """``report/results`` (the chapter-6 records' folder)."""
    return paths.report_dir() / "results"


def save_record(record: Mapping[str, Any], folder: Path | None = None) -> Path:
    """Write the record to ``<folder>/ch8_beyond.json`` (default ``report/results``), atomically, as
    canonical JSON (sorted keys, NaN as null)."""
    return files.atomic_write(Path(folder or results_dir()) / RECORD, files.dumps(record))


def load_record(folder: Path | None = None) -> dict[str, Any] | None:
    path = Path(folder or results_dir()) / RECORD
    return json.loads(path.read_text()) if path.exists() else None


def ordered(variants: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """A group's variants in the order they were defined (a stored record has its keys sorted)."""
    return sorted(variants.items(), key=lambda item: item[1]["position"])


def question_table(record: Mapping[str, Any], question: str, thesis: Mapping[str, Any] | None = None):
    """Table 8-N of one question, with Welch tests.

    Table 8-N: one row per (group, variant); Welch tests against the group's ``thesis`` variant, and for
    the search question also against the thesis's published queries (``thesis``: mean, std, n)."""
    rows = []
    for group, variants in record["questions"][question]["groups"].items():
        ref = variants.get("thesis")
        for name, v in ordered(variants):
            s = v["summary"]
            row = {"experiment": group, "variant": v["label"], "trials": s["n_trials"]}
            for key, label in (
                ("viapoint_distance", "viapoint distance [m]"),
                ("viaplane_sse_summary", "viaplane SSE [m^2]"),
                ("n_ratings", "ratings"),
                ("focus_share", "focus share"),
            ):
                row[f"{label} mean"], row[f"{label} std"] = s[f"{key}_mean"], s[f"{key}_std"]
            row.update(
                {
                    "active queries mean": s["n_active_queries_mean"],
                    "random mean": s["n_random_mean"],
                    "volunteered mean": s["n_volunteered_mean"],
                }
            )
            row.update({f"share segment {k}": s[f"share_{k}"] for k in range(1, 5)})
            for key, label in TESTED:
                t, p = (
                    stats.welch([x[key] for x in v["trials"]], [x[key] for x in ref["trials"]])
                    if ref and name != "thesis"
                    else (float("nan"), float("nan"))
                )
                row[f"Welch t {label}"], row[f"Welch p {label}"] = t, p
            if question == "search":
                row["searches stopped by the cap"] = s["searches_capped"]
                if thesis:
                    row["Welch t ratings vs thesis"], row["Welch p ratings vs thesis"] = (
                        stats.welch_from_stats(
                            s["n_ratings_mean"],
                            s["n_ratings_std"],
                            s["n_trials"],
                            thesis["mean"],
                            thesis["std"],
                            thesis["n"],
                        )
                    )
            rows.append(row)
    return pd.DataFrame(rows)


def save_tables(
    record: Mapping[str, Any], thesis_search: Mapping[str, Any] | None = None, folder: Path | None = None
) -> list[Path]:
    """Write ``table-8-N.{csv,md}`` for every question of the record."""
    written = []
    for question in record["questions"]:
        n = chapter8.TABLES[question]
        caption = (
            f"Table 8-{n}: {chapter8.QUESTIONS[question]} Mean and std (N - 1) over trials of the final "
            "noiseless "
            "rollout; ratings include the initial and the volunteered ones; shares are of the active "
            "queries; "
            "Welch tests (two-sided) against the group's thesis variant."
        )
        df = question_table(record, question, thesis_search if question == "search" else None)
        written += tables.save_table(df, f"table-8-{n}", folder=folder, caption=caption)
    return written


# -- verdicts ------------------------------------------------------------------------------------------------
def _finite(x: Any) -> bool:
    """A number that is neither NaN, infinite nor None.

    A number that is not NaN or infinite (a stored record holds NaN as null: None is not finite)."""
    return x is not None and math.isfinite(x)


def _f(x: float | None, digits: int = 2) -> str:
    return tables.format_number(float(x), digits) if _finite(x) else "n/a"


def _pct(x: float | None) -> str:
    return f"{x:.0%}" if _finite(x) else "n/a"


def _change(v, ref, key, label, unit="") -> str:
    t, p = stats.welch([x[key] for x in v["trials"]], [x[key] for x in ref["trials"]])
    a, b = ref["summary"][f"{key}_mean"], v["summary"][f"{key}_mean"]
    sig = "" if not _finite(p) else (f", p = {p:.2g}" + ("" if p < SIGNIFICANT else ", not significant"))
    return f"{label} {_f(a)} → {_f(b)}{unit}{sig}"


def _focus(v, ref) -> str:
    """Whether variant ``v`` lowers the focus share, and at what cost.

    "<label> lowers the focus share from A to B (p = ..), at M more ratings per trial" or its negation."""
    a, b = ref["summary"]["focus_share_mean"], v["summary"]["focus_share_mean"]
    _, p = stats.welch([x["focus_share"] for x in v["trials"]], [x["focus_share"] for x in ref["trials"]])
    test = "" if not _finite(p) else f", p = {p:.2g}" + ("" if p < SIGNIFICANT else ", not significant")
    extra = v["summary"]["n_ratings_mean"] - ref["summary"]["n_ratings_mean"]
    cost = f"at {abs(extra):.1f} {'more' if extra >= 0 else 'fewer'} ratings per trial"
    if _finite(a) and _finite(b) and b < a:
        return f"{v['label']} lowers the focus share from {_pct(a)} to {_pct(b)}{test}, {cost}"
    return f"{v['label']} does not lower the focus share ({_pct(a)} → {_pct(b)}{test}), {cost}"


def _remedy_verdict(group: str, v: Mapping[str, Any], ref: Mapping[str, Any]) -> str:
    """Question 1: the focus share, viapoint distance and viaplane SSE of ``v`` against the thesis's EPD."""
    return (
        f"{group}: {_focus(v, ref)}; "
        + _change(v, ref, "viapoint_distance", "viapoint distance", " m")
        + "; "
        + _change(v, ref, "viaplane_sse_summary", "viaplane SSE", " m²")
        + "."
    )


def _baseline_verdict(group: str, v: Mapping[str, Any], ref: Mapping[str, Any]) -> str:
    """Question 2: the viapoint distance of baseline ``v`` against EPD's, at (about) equal ratings."""
    _, p = stats.welch(
        [x["viapoint_distance"] for x in v["trials"]], [x["viapoint_distance"] for x in ref["trials"]]
    )
    a, b = ref["summary"]["viapoint_distance_mean"], v["summary"]["viapoint_distance_mean"]
    if not _finite(p):
        verdict = "not testable (too few trials)"
    elif p < SIGNIFICANT:
        verdict = "EPD is more accurate" if a < b else "EPD is less accurate"
    else:
        verdict = "no significant difference"
    return (
        f"{group}: at {v['summary']['n_ratings_mean']:.1f} ratings "
        f"(EPD {ref['summary']['n_ratings_mean']:.1f}), "
        f"{v['label']} reaches a viapoint distance of {_f(b)} m against EPD's {_f(a)} m "
        f"(Welch p = {p:.2g}): {verdict}."
    )


def _search_verdict(
    group: str,
    v: Mapping[str, Any],
    ref: Mapping[str, Any],
    max_evals: Any,
    thesis_search: Mapping[str, Any] | None,
) -> str:
    """Question 3: the capped search's ratings against the search to the optimum and the thesis's."""
    s, r = v["summary"], ref["summary"]
    text = (
        f"{group}: with the search stopped after {max_evals} evaluations the "
        f"single GP needs {_f(s['n_ratings_mean'], 3)} ± {_f(s['n_ratings_std'], 3)} ratings (search to the "
        f"optimum {_f(r['n_ratings_mean'], 3)} ± {_f(r['n_ratings_std'], 3)}"
    )
    if not thesis_search:
        return text + ")."
    _, p = stats.welch_from_stats(
        s["n_ratings_mean"],
        s["n_ratings_std"],
        s["n_trials"],
        thesis_search["mean"],
        thesis_search["std"],
        thesis_search["n"],
    )
    inside = abs(s["n_ratings_mean"] - thesis_search["mean"]) <= thesis_search["std"]
    moved = stats.welch([x["n_ratings"] for x in v["trials"]], [x["n_ratings"] for x in ref["trials"]])[1]
    explains = inside and _finite(p) and p >= SIGNIFICANT and moved < SIGNIFICANT
    return text + (
        f"; thesis {_f(thesis_search['mean'], 3)} ± {_f(thesis_search['std'], 3)}, Welch p = {p:.2g}); "
        + (
            f"the cap stopped {_pct(s['searches_capped'])} of the searches: "
            if _finite(s["searches_capped"])
            else ""
        )
        + "the 100-evaluation search "
        + ("explains" if explains else "does not explain")
        + " Table 6-2's query count."
    )


def verdicts(record: Mapping[str, Any], thesis_search: Mapping[str, Any] | None = None) -> list[str]:
    """One sentence per finding, every number from the record.

    Per question (remedies, baselines, search) and group, one per variant other than the group's thesis
    variant, in the order the variants were defined."""
    max_evals = record["parameters"].get("gp_max_evals")
    sentence = {
        "remedies": _remedy_verdict,
        "baselines": _baseline_verdict,
        "search": lambda group, v, ref: _search_verdict(group, v, ref, max_evals, thesis_search),
    }
    out = []
    for question, say in sentence.items():
        for group, variants in record["questions"].get(question, {}).get("groups", {}).items():
            ref = variants["thesis"]
            out += [say(group, v, ref) for name, v in ordered(variants) if name != "thesis"]
    return out


#: The index page's compact Table 8-N: (heading, the CSV's mean column); the std column is the same name
#: with "std". The CSV and Markdown files keep every column.
COMPACT = (
    ("viapoint distance [m]", "viapoint distance [m] mean"),
    ("viaplane SSE [m²]", "viaplane SSE [m^2] mean"),
    ("ratings", "ratings mean"),
    ("focus share", "focus share mean"),
)
#: Welch p-values against the group's thesis variant, shown in one column in this order.
COMPACT_P = ("viapoint distance", "viaplane SSE", "ratings", "focus share")


def compact_table(df):
    """Table 8-N narrowed for the index page.

    Table 8-N narrowed for the index page (a 1024 px window): experiment and variant, trials, each measure
    as "mean ± std", and the Welch p-values against the thesis variant in one column."""

    def pm(row, mean_col):
        m, sd = row.get(mean_col), row.get(mean_col.replace(" mean", " std"))
        if m is None or not _finite(m):
            return ""
        return (
            f"{tables.format_number(m)} ± {tables.format_number(sd)}"
            if _finite(sd)
            else tables.format_number(m)
        )

    rows = []
    for _, row in df.iterrows():
        out = {"experiment, variant": f"{row['experiment']}: {row['variant']}", "trials": int(row["trials"])}
        out.update({head: pm(row, col) for head, col in COMPACT})
        ps = [row.get(f"Welch p {k}") for k in COMPACT_P]
        out["Welch p: distance / SSE / ratings / focus"] = " / ".join(
            f"{p:.2g}" if _finite(p) else "–" for p in ps
        )
        rows.append(out)
    return pd.DataFrame(rows)


#: Captions of the figures the chapter-8 notebook writes, by the kind that ends their stem
#: (``fig-8-<n>-<question>-<kind>``); the question is named before it.
FIGURE_KINDS = {
    "accuracy": "final viapoint distance (and viaplane SSE) against the expert ratings of every variant, "
    "mean ± standard error over trials",
    "segment-shares": "share of the multi GP's active queries that went to each segment, per variant",
    "learning-curves": "learning curves of every variant: each update's validation rollout, mean ± standard "
    "error over trials",
}


def figure_caption(stem: str) -> str:
    """The index page's caption of a chapter-8 figure ``fig-8-<n>-<question>-<kind>`` (the stem if it is
    none of :data:`FIGURE_KINDS`)."""
    m = re.fullmatch(r"fig-8-(\d+)-([a-z]+)-(.+)", stem)
    if not m or m.group(3) not in FIGURE_KINDS or m.group(2) not in chapter8.QUESTIONS:
        return stem
    number, question, kind = m.groups()
    return f"Fig. 8-{number} ({question}: {chapter8.QUESTIONS[question]}): {FIGURE_KINDS[kind]}."


def index_section(report: Path | None = None, thesis_all: Mapping[str, Any] | None = None) -> Markup:
    """The index page's chapter-8 section (HTML; empty without a record).

    The verdicts and, per question in table order (8-1, 8-2, 8-3), the compact Table 8-N
    (:func:`compact_table`) with links to the full table's CSV and Markdown files. Every text is escaped:
    the pieces are :class:`markupsafe.Markup`, so joining them never escapes HTML twice."""
    report = Path(report or paths.report_dir())
    record = load_record(report / "results")
    if record is None:
        return Markup("")
    out = [Markup("<ul>")]
    out += [
        Markup("<li>{}</li>").format(v)
        for v in verdicts(record, thesis_search(thesis_all or params.thesis_values()))
    ]
    out.append(Markup("</ul>"))
    for question in sorted(record["questions"], key=lambda q: chapter8.TABLES[q]):
        n = chapter8.TABLES[question]
        name = f"table-8-{n}"
        csv = report / "tables" / f"{name}.csv"
        if csv.exists():
            out.append(
                Markup("<h3 id='{}'>Table 8-{}: {}</h3>").format(name, n, chapter8.QUESTIONS[question])
                + html_table(compact_table(pd.read_csv(csv)))
                + Markup(
                    "<p>Every column: <a href='tables/{0}.csv'>{0}.csv</a>, "
                    "<a href='tables/{0}.md'>{0}.md</a>.</p>"
                ).format(name)
            )
    return Markup("\n").join(out)
