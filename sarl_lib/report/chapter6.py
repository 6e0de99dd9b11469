"""One chapter-6 experiment in the report: its record, tables and the verdict text.

For ``notebooks/ch6_experiments.ipynb``, after :func:`sarl_lib.runs.chapter6.run_experiment` ran the
trials: :func:`record` (every trial's measures), :func:`write_tables` (the record, Table 6-N, the details
table), the settings and trials tables, the rater comparison of recorded sessions and :func:`run_shows`
(the "what this run shows" text). Its figures: :mod:`sarl_lib.report.chapter6_figures`.
"""

from __future__ import annotations

from typing import Any, Mapping

import pandas as pd

from sarl_lib.rating.compare import compare_session, session_seconds
from sarl_lib.report import records, tables
from sarl_lib.report.untrusted import markdown_text
from sarl_lib.runs import cache, params
from sarl_lib.runs.chapter6 import LABEL, Run
from sarl_lib.thesis import SECTIONS, Section

#: Parameters that do not change the numbers and so stay out of the record.
NOT_RECORDED = ("n_jobs", "scheduler")


def record(run: Run) -> dict[str, Any]:
    """The record of ``run`` (:func:`sarl_lib.report.records.experiment_record`): every trial's measures.

    The task and the variance features come from the experiment, not from the parameters; they are written
    into the record's parameters, which leave out :data:`NOT_RECORDED`."""
    methods = {
        k: records.method_record(
            run.results[k],
            source=run.source[k],
            config=run.configs[k].to_dict(),
            expert=cache.config_dict(run.experts[k]) if run.source[k] != "human" else None,
            sessions=[f.name for f in run.sessions.get(k, ())],
        )
        for k in LABEL
    }
    methods["pibb"] = records.method_record(
        run.baseline.results, source="true", config=run.baseline_cfg.to_dict(), expert=None
    )
    recorded = {k: v for k, v in run.parameters.items() if k not in NOT_RECORDED}
    recorded.update(task=run.section.task, variance_features=run.section.variance_features)
    return records.experiment_record(run.section.experiment, recorded, methods)


def settings_table(run: Run):
    """Protocol, reward model, lambda_a, expert and its noise per SARL method (a DataFrame)."""
    p = run.parameters
    return pd.DataFrame(
        {
            LABEL[k]: {
                "protocol (original)": p[f"protocol_{k}"],
                "reward model": k,
                "lambda_a": c.tol,
                "expert": type(run.experts[k]).__name__,
                "sigma": run.experts[k].cfg.sigma,
                "noise": run.experts[k].cfg.noise if p["expert"] == "computer" else "gaussian (0-10 scale)",
                "w_point": p["w_point"],
                "w_plane": p["w_plane"],
            }
            for k, c in run.configs.items()
        }
    ).T


def trials_table(run: Run):
    """Trials, computed now, from the cache and wall time of every experiment run here."""
    return pd.DataFrame(
        {
            t.name: {
                "trials": len(t),
                "computed now": t.n_computed,
                "from the cache": t.n_cached,
                "wall time [s]": round(t.wall_time, 1),
            }
            for t in run.trials
        }
    ).T


def rater_comparisons(run: Run, reference: str = "simulated_human") -> dict[str, list]:
    """Each recorded session's ratings beside a noise-free reference's.

    Per SARL method with recorded sessions, each session's ratings beside the noise-free ``reference``'s
    (:func:`sarl_lib.rating.compare.compare_session`): "simulated_human" (the rater's scale) or "computer"."""
    return {k: [compare_session(f, reference) for f in files] for k, files in run.sessions.items()}


def rater_table(comparisons: Mapping[str, list]):
    """The rater comparisons as a table, per method, session and segment.

    One row per method, session and segment (and "all"): ratings, Pearson and Spearman correlation with
    the reference, mean absolute difference (a DataFrame; None without sessions)."""
    rows = [
        {
            "method": LABEL[k],
            "session": c.session,
            "segment": r["group"],
            "ratings": r["n"],
            "Pearson r": r["pearson"],
            "Spearman r": r["spearman"],
            "mean |rater - reference|": r["mean_abs_difference"],
        }
        for k, comps in comparisons.items()
        for c in comps
        for r in c.per_segment()
    ]
    return pd.DataFrame(rows).set_index(["method", "session", "segment"]) if rows else None


def seconds_table(run: Run):
    """The seconds a person took per query of the recorded sessions, per method, session and query kind.

    One row per method, session and kind with timed answers (format version 4,
    :func:`sarl_lib.rating.compare.session_seconds`): answers, median and quartiles in seconds from the
    query fully drawn to the answer (a DataFrame; None when no session timed its queries)."""
    rows = [
        {
            "method": LABEL[k],
            "session": r["session"],
            "query kind": r["kind"],
            "answers": r["n"],
            "median [s]": r["median"],
            "q25 [s]": r["q25"],
            "q75 [s]": r["q75"],
        }
        for k, files in run.sessions.items()
        for f in files
        for r in session_seconds(f).rows()
    ]
    return pd.DataFrame(rows).set_index(["method", "session", "query kind"]) if rows else None


def details_caption(section: Section) -> str:
    return (
        f"Section {section.section}: measures the thesis's table does not give (expert's viaplane SSE over "
        "601-800, "
        "queries during learning and per segment, rollouts per trial, final model - true return of the "
        "validation rollout)."
    )


def write_tables(record: Mapping[str, Any]) -> dict[str, str]:
    """Write an experiment's record, Table 6-N and its details table.

    Write the record (``report/results``), Table 6-N and the details table (``report/tables``); returns
    their Markdown: ``{"caption", "table", "details"}``."""
    section = SECTIONS[record["experiment"]]
    records.save_record(record)
    tables.save_results_table(record)
    table, flags = tables.results_table(record)
    details = tables.details_table(record)
    tables.save_table(details, f"ch6-{section.experiment}-details", caption=details_caption(section))
    return {
        "caption": tables.table_caption(record),
        "table": tables.markdown_table(tables.marked_table(table, flags, record)),
        "details": tables.markdown_table(details),
    }


def typical(record: Mapping[str, Any]) -> dict[str, int]:
    """Per SARL method the index of the trial the convergence and surface figures show (median distance)."""
    return {k: records.typical_trial(record["methods"][k]["trials"]) for k in LABEL}


def _pm(summary: Mapping[str, Any], key: str) -> str:
    f = tables.format_number
    return f(summary[f"{key}_mean"]) + (f" ± {f(summary[f'{key}_std'])}" if summary["n_trials"] > 1 else "")


def _thesis_value(column: Mapping[str, Any], key: str) -> str:
    f = tables.format_number
    return (
        f"{f(column[f'{key}_mean'])} ± {f(column[f'{key}_std'])}"
        if f"{key}_mean" in column
        else f(column[key])
    )


def method_lines(record: Mapping[str, Any], thesis_all: Mapping[str, Any] | None = None) -> list[str]:
    """One Markdown bullet per method: the reproduced measures of the table beside the thesis's."""
    thesis_all = thesis_all or params.thesis_values()
    section = SECTIONS[record["experiment"]]
    cols = thesis_all[section.table]["columns"]
    f = tables.format_number
    lines = []
    for kind in records.METHODS:
        m, c = record["methods"][kind], cols[records.THESIS_COLUMNS[kind]]
        s = m["summary"]
        line = (
            f"* **{records.column_label(kind, m['source'])}**: viapoint distance "
            f"{_pm(s, 'viapoint_distance')} m "
            f"(thesis {_thesis_value(c, 'viapoint_distance')})"
        )
        if section.task == "viapoint_viaplane":
            line += (
                f", viaplane SSE {_pm(s, 'viaplane_sse_summary')} m² "
                f"(thesis {_thesis_value(c, 'viaplane_sse')})"
            )
        if kind != "pibb":
            line += (
                f", queries {_pm(s, 'n_queries')} (thesis {_thesis_value(c, 'n_queries')}; "
                f"{f(s['n_active_queries_mean'])} during learning)"
            )
        lines.append(line)
    return lines


def run_shows(
    record: Mapping[str, Any], notes: tuple[str, ...] = (), thesis_all: Mapping[str, Any] | None = None
) -> str:
    """The "what the thesis claims, and what this run shows" Markdown of an experiment's record.

    ``notes`` (on the sessions not used; they quote file names, rater names and file bytes) are shown as
    text (:func:`~sarl_lib.report.untrusted.markdown_text`)."""
    section = SECTIONS[record["experiment"]]
    p = record["parameters"]
    f = tables.format_number
    flags = (
        "; ".join(
            f"{o['method']}: {o['measure'].lower()} {f(o['reproduced'])} (thesis {f(o['thesis'])})"
            for o in tables.flagged(record, thesis_all)
        )
        or "none"
    )
    who = (
        f"{record['methods']['single']['summary']['n_trials']} trials per method"
        if "simulated" not in records.sources(record)
        else "ONE simulated-rater trial per method: the simulated rater stands in for the author and is not "
        "a person, "
        "so this run says how the method fares with a rater of this kind, not how a human fares"
    )
    if "simulated" in records.sources(record) and record["methods"]["single"]["summary"]["n_trials"] != 1:
        who = who.replace(
            "ONE simulated-rater trial",
            f"{record['methods']['single']['summary']['n_trials']} simulated-rater trials",
        )
    return "\n".join(
        [
            f"**What the thesis claims** (Section {section.section}, Table "
            f"{section.table.split('-', 1)[1]}). {section.claim}",
            "",
            f"**What this run shows** (profile `{p.get('profile', '?')}`, {p.get('n_updates', '?')} updates; "
            f"{who}):",
            "",
            *method_lines(record, thesis_all),
            "",
            f"Outside the thesis's mean ± std: {flags}.",
            "" if not notes else "Sessions not used: " + "; ".join(map(markdown_text, notes)),
        ]
    )
