"""One chapter-6 experiment, step by step, for ``notebooks/ch6_experiments.ipynb``: :func:`run_experiment`
(configs, experts, trials, the record), :func:`write_tables` (the record, Table 6-N, the details table),
the figures (:func:`draw_trajectories`, :func:`draw_convergence`, :func:`draw_reward_surfaces`,
:func:`draw_learning_curves`) and :func:`run_shows` (the "what this run shows" text).

The task and the variance features come from the experiment (:data:`~sarl_lib.thesis.SECTIONS`),
not from the parameters; they are written into the record's parameters as before.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

import sarl_lib.report.records as rec
import sarl_lib.report.tables as tables
from sarl_lib.runs import params
from sarl_lib.runs import trials as experiments
from sarl_lib.thesis import SECTIONS, Section

LABEL = {"single": "single GP", "multi": "multi GP"}
#: Parameters that do not change the numbers and so stay out of the record.
NOT_RECORDED = ("n_jobs", "scheduler")


@dataclass(frozen=True)
class Run:
    """One experiment's run: what it ran with and what came out.

    Attributes: ``section``; ``parameters`` (as given); ``configs`` / ``experts`` per SARL method and the
    ``baseline_cfg``; ``source`` per method ("computer", "simulated", "human"); ``results`` (TrialResults per
    method), ``baseline`` (the PI^BB Trials), ``trials`` (every Trials computed or read here), ``notes``
    (sessions not used), the ``record`` (:func:`sarl_lib.report.records.experiment_record`) and the recorded
    ``sessions`` replayed per method (paths; no key where the computer expert or the simulated rater answered)."""

    section: Section
    parameters: Mapping[str, Any]
    configs: Mapping[str, Any]
    experts: Mapping[str, Any]
    baseline_cfg: Any
    source: Mapping[str, str]
    results: Mapping[str, list]
    baseline: Any
    trials: tuple
    notes: tuple[str, ...]
    record: Mapping[str, Any]
    sessions: Mapping[str, tuple] = field(default_factory=dict)

    @property
    def task(self) -> str:
        return self.section.task

    def tag(self, kind: str) -> str:
        """ ", SIMULATED rater" / ", human expert" / "" for labels of ``kind``'s lines."""
        return {"computer": "", "simulated": ", SIMULATED rater", "human": ", human expert"}[
            self.source[kind]
        ]

    def settings_table(self):
        """Protocol, reward model, lambda_a, expert and its noise per SARL method (a DataFrame)."""
        import pandas as pd

        p = self.parameters
        return pd.DataFrame(
            {
                LABEL[k]: {
                    "protocol (original)": p[f"protocol_{k}"],
                    "reward model": k,
                    "lambda_a": c.tol,
                    "expert": type(self.experts[k]).__name__,
                    "sigma": self.experts[k].cfg.sigma,
                    "noise": self.experts[k].cfg.noise
                    if p["expert"] == "computer"
                    else "gaussian (0-10 scale)",
                    "w_point": p["w_point"],
                    "w_plane": p["w_plane"],
                }
                for k, c in self.configs.items()
            }
        ).T

    def trials_table(self):
        """Trials, computed now, from the cache and wall time of every experiment run here."""
        import pandas as pd

        return pd.DataFrame(
            {
                t.name: {
                    "trials": len(t),
                    "computed now": t.n_computed,
                    "from the cache": t.n_cached,
                    "wall time [s]": round(t.wall_time, 1),
                }
                for t in self.trials
            }
        ).T


def configure(section: Section, p: Mapping[str, Any]):
    """``(configs, experts, baseline_cfg)`` of an experiment from its parameters ``p``."""
    from sarl_lib import pibb, tasks
    from sarl_lib.experts import ExpertConfig, make_expert
    from sarl_lib.learner import LearnerConfig

    task_cfg = tasks.TaskConfig(task=section.task, w_point=p["w_point"], w_plane=p["w_plane"])
    configs = {
        k: LearnerConfig(
            task=task_cfg,
            reward=k,
            variance_features=section.variance_features,
            tol=p[f"tol_{k}"],
            n_initial=p["n_initial"],
            pibb=pibb.PIBBConfig(n_updates=p["n_updates"]),
        )
        for k in LABEL
    }
    experts = {
        k: make_expert(task_cfg, ExpertConfig(kind=p["expert"], sigma=p[f"sigma_{k}"], noise=p[f"noise_{k}"]))
        for k in LABEL
    }
    baseline = experiments.baseline_config(
        section.task,
        n_updates=p["n_updates"],
        w_point=p["baseline_w_point"],
        w_plane=p["baseline_w_plane"] if section.task == "viapoint_viaplane" else 1.0,
    )
    return configs, experts, baseline


def _sessions(p: Mapping[str, Any], configs: Mapping[str, Any]):
    """Per SARL method the recorded sessions used (paths) and the notes on those left out."""
    found, notes = {}, []
    for kind in LABEL:
        paths_, skipped = (
            experiments.recorded_sessions(p[f"protocol_{kind}"], configs[kind])
            if p["use_sessions"]
            else ([], [])
        )
        found[kind], notes = paths_, notes + skipped
    return found, notes


def run_experiment(parameters: Mapping[str, Any], provenance: Any = None) -> Run:
    """Run experiment ``parameters["experiment"]``: recorded sessions replayed where there are any (human
    sections), else the computer expert or the simulated rater, both SARL methods and the PI^BB baseline in
    one pool of workers (cached per trial); ``provenance`` (a :class:`sarl_lib.runs.provenance.Provenance`)
    records every experiment's trials. Returns the :class:`Run` with its record."""
    from sarl_lib.rating import sessions

    p = dict(parameters)
    section = SECTIONS[p["experiment"]]
    configs, experts, baseline_cfg = configure(section, p)
    found, notes = _sessions(p, configs)
    name = {k: f"{section.experiment} {LABEL[k]}" for k in LABEL}
    source = {
        k: "human" if found[k] else ("simulated" if p["expert"] == "simulated_human" else "computer")
        for k in LABEL
    }
    specs = [
        experiments.Spec(configs[k], experts[k], p["n_trials"], p["master_seed"], name[k])
        for k in LABEL
        if not found[k]
    ]
    specs.append(
        experiments.Spec(
            baseline_cfg, None, p["baseline_n_trials"], p["baseline_master_seed"], f"PI^BB {section.task}"
        )
    )
    done = experiments.run_many(specs, n_jobs=p["n_jobs"], scheduler=p["scheduler"] or None)
    for t in done if provenance is not None else ():
        provenance.add_trials(t)
    by_name = {t.name: t for t in done}
    results = {
        k: [sessions.session_results(f) for f in found[k]] if found[k] else list(by_name[name[k]].results)
        for k in LABEL
    }
    baseline = by_name[f"PI^BB {section.task}"]
    methods = {
        k: rec.method_record(
            results[k],
            source=source[k],
            config=configs[k].to_dict(),
            expert=experiments.config_dict(experts[k]) if source[k] != "human" else None,
            sessions=[f.name for f in found[k]],
        )
        for k in LABEL
    }
    methods["pibb"] = rec.method_record(
        baseline.results, source="true", config=baseline_cfg.to_dict(), expert=None
    )
    recorded = {k: v for k, v in p.items() if k not in NOT_RECORDED}
    recorded.update(task=section.task, variance_features=section.variance_features)
    record = rec.experiment_record(section.experiment, recorded, methods)
    return Run(
        section,
        p,
        configs,
        experts,
        baseline_cfg,
        source,
        results,
        baseline,
        tuple(done),
        tuple(notes),
        record,
        {k: tuple(found[k]) for k in LABEL if found[k]},
    )


def rater_comparisons(run: Run, reference: str = "simulated_human") -> dict[str, list]:
    """Per SARL method with recorded sessions, each session's ratings beside the noise-free ``reference``'s
    (:func:`sarl_lib.rating.compare.compare_session`): "simulated_human" (the rater's scale) or "computer"."""
    from sarl_lib.rating.compare import compare_session

    return {k: [compare_session(f, reference) for f in files] for k, files in run.sessions.items()}


def rater_table(comparisons: Mapping[str, list]):
    """One row per method, session and segment (and "all"): ratings, Pearson and Spearman correlation with
    the reference, mean absolute difference (a DataFrame; None without sessions)."""
    import pandas as pd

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


def details_caption(section: Section) -> str:
    return (
        f"Section {section.section}: measures the thesis's table does not give (expert's viaplane SSE over 601-800, "
        "queries during learning and per segment, rollouts per trial, final model - true return of the validation rollout)."
    )


def write_tables(run: Run) -> dict[str, str]:
    """Write the record (``report/results``), Table 6-N and the details table (``report/tables``); returns
    their Markdown: ``{"caption", "table", "details"}``."""
    rec.save_record(run.record)
    tables.save_results_table(run.record)
    table, flags = tables.results_table(run.record)
    details = tables.details_table(run.record)
    experiments.save_table(
        details, f"ch6-{run.section.experiment}-details", caption=details_caption(run.section)
    )
    return {
        "caption": tables.table_caption(run.record),
        "table": experiments.markdown_table(tables.marked_table(table, flags, run.record)),
        "details": experiments.markdown_table(details),
    }


def typical(run: Run) -> dict[str, int]:
    """Per SARL method the index of the trial the convergence and surface figures show (median distance)."""
    return {k: rec.typical_trial(run.record["methods"][k]["trials"]) for k in LABEL}


def _pm(summary: Mapping[str, Any], key: str) -> str:
    f = experiments.format_number
    return f(summary[f"{key}_mean"]) + (f" ± {f(summary[f'{key}_std'])}" if summary["n_trials"] > 1 else "")


def _thesis_value(column: Mapping[str, Any], key: str) -> str:
    f = experiments.format_number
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
    f = experiments.format_number
    lines = []
    for kind in rec.METHODS:
        m, c = record["methods"][kind], cols[rec.THESIS_COLUMNS[kind]]
        s = m["summary"]
        line = (
            f"* **{rec.column_label(kind, m['source'])}**: viapoint distance {_pm(s, 'viapoint_distance')} m "
            f"(thesis {_thesis_value(c, 'viapoint_distance')})"
        )
        if section.task == "viapoint_viaplane":
            line += f", viaplane SSE {_pm(s, 'viaplane_sse_summary')} m² (thesis {_thesis_value(c, 'viaplane_sse')})"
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
    """The "what the thesis claims, and what this run shows" Markdown of an experiment's record."""
    section = SECTIONS[record["experiment"]]
    p = record["parameters"]
    f = experiments.format_number
    flags = (
        "; ".join(
            f"{o['method']}: {o['measure'].lower()} {f(o['reproduced'])} (thesis {f(o['thesis'])})"
            for o in tables.flagged(record, thesis_all)
        )
        or "none"
    )
    who = (
        f"{record['methods']['single']['summary']['n_trials']} trials per method"
        if "simulated" not in rec.sources(record)
        else "ONE simulated-rater trial per method: the simulated rater stands in for the author and is not a person, "
        "so this run says how the method fares with a rater of this kind, not how a human fares"
    )
    if "simulated" in rec.sources(record) and record["methods"]["single"]["summary"]["n_trials"] != 1:
        who = who.replace(
            "ONE simulated-rater trial",
            f"{record['methods']['single']['summary']['n_trials']} simulated-rater trials",
        )
    return "\n".join(
        [
            f"**What the thesis claims** (Section {section.section}, Table {section.table.split('-', 1)[1]}). {section.claim}",
            "",
            f"**What this run shows** (profile `{p.get('profile', '?')}`, {p.get('n_updates', '?')} updates; {who}):",
            "",
            *method_lines(record, thesis_all),
            "",
            f"Outside the thesis's mean ± std: {flags}.",
            "" if not notes else "Sessions not used: " + "; ".join(notes),
        ]
    )
