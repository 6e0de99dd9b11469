"""The chapter-6 runs: their configs and experts, and their trials.

One :func:`configure` builds every chapter-6 learner, expert and PI^BB baseline from a run's parameters
(``params/ch6_experiments/<experiment>.yaml``); chapter 5's two runs and chapter 8's thesis variants build
theirs with the same functions (:func:`method_config`, :func:`method_expert`), so equal parameters give
equal configs and the same cached trials. :func:`run_experiment` runs one experiment: recorded sessions
replayed where there are any (human sections), else the computer expert or the simulated rater, both SARL
methods and the PI^BB baseline in one pool of workers. Its record, tables and verdicts are
:mod:`sarl_lib.report.chapter6`'s.

The task and the variance features come from the experiment (:data:`~sarl_lib.thesis.SECTIONS`), not from
the parameters.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from sarl_lib import paths, pibb, tasks
from sarl_lib.experts import ExpertConfig, make_expert
from sarl_lib.learner import LearnerConfig
from sarl_lib.rating import catalogue, sessions
from sarl_lib.runs import params, trials
from sarl_lib.thesis import SECTIONS, Section

#: The two SARL methods of every chapter-6 experiment and their labels.
LABEL = {"single": "single GP", "multi": "multi GP"}


def method_config(
    kind: str, task_cfg: tasks.TaskConfig, p: Mapping[str, Any], *, variance_features: bool
) -> LearnerConfig:
    """The learner of SARL method ``kind`` ("single" or "multi") from parameters ``p``.

    ``p`` gives ``tol_<kind>`` (lambda_a), ``n_initial`` and ``n_updates``; the other settings are the
    library defaults (Table 6-1 for PI^BB)."""
    return LearnerConfig(
        task=task_cfg,
        reward=kind,
        variance_features=variance_features,
        tol=p[f"tol_{kind}"],
        n_initial=p["n_initial"],
        pibb=pibb.PIBBConfig(n_updates=p["n_updates"]),
    )


def method_expert(kind: str, task_cfg: tasks.TaskConfig, p: Mapping[str, Any], *, who: str):
    """The expert of SARL method ``kind``: ``who`` ("computer" or "simulated_human") with ``p``'s
    ``sigma_<kind>`` and ``noise_<kind>``."""
    return make_expert(task_cfg, ExpertConfig(kind=who, sigma=p[f"sigma_{kind}"], noise=p[f"noise_{kind}"]))


def configure(section: Section, p: Mapping[str, Any]):
    """``(configs, experts, baseline_cfg)`` of experiment ``section`` from its parameters ``p``.

    ``configs`` and ``experts`` per SARL method (:data:`LABEL`); the baseline is chapter 2's PI^BB run
    (``baseline_w_point``, and ``baseline_w_plane`` on the two-objective task), so its trials are reused."""
    task_cfg = tasks.TaskConfig(task=section.task, w_point=p["w_point"], w_plane=p["w_plane"])
    configs = {k: method_config(k, task_cfg, p, variance_features=section.variance_features) for k in LABEL}
    experts = {k: method_expert(k, task_cfg, p, who=p["expert"]) for k in LABEL}
    baseline = trials.baseline_config(
        section.task,
        n_updates=p["n_updates"],
        w_point=p["baseline_w_point"],
        w_plane=p["baseline_w_plane"] if section.task == "viapoint_viaplane" else 1.0,
    )
    return configs, experts, baseline


def computer_method(experiment: str, kind: str, profile: str, overrides: Mapping[str, Any]):
    """The learner and expert of SARL method ``kind`` of computer-expert run ``experiment``.

    Read from ``params/ch6_experiments/<experiment>.yaml`` resolved for ``profile``, with ``overrides`` (e.g.
    another chapter's ``n_trials``, ``master_seed``, ``n_updates``, ``n_initial``) replacing its keys; so a
    later chapter's variant of it is built by :func:`configure`, as chapter 6's. Returns ``(config, expert,
    same)``: ``same`` is True when every override equals chapter 6's value (its trials are chapter 6's)."""
    p = params.resolve(paths.PARAMS / "ch6_experiments" / f"{experiment}.yaml", profile)
    if p["expert"] != "computer":
        raise ValueError(f"{experiment}: a computer-expert run is needed; it has expert {p['expert']!r}")
    unknown = sorted(set(overrides) - set(p))
    if unknown:
        raise ValueError(f"{experiment}: overrides of unknown parameter(s) {unknown}")
    configs, experts, _ = configure(SECTIONS[experiment], {**p, **overrides})
    return configs[kind], experts[kind], all(p[k] == v for k, v in overrides.items())


def recorded_sessions(
    protocol: str, cfg: Any, ratings_dir: Path | None = None
) -> tuple[list[Path], list[str]]:
    """The finished rating sessions of manual ``protocol`` recorded with ``cfg``'s settings.

    Sessions under ``ratings_dir`` (default :func:`sarl_lib.paths.ratings_dir`) whose learner config equals
    ``cfg`` apart from the seed, and a note for each session of that protocol that was left out (unfinished,
    other settings, unreadable, a duplicate): :func:`sarl_lib.rating.catalogue.finished_sessions`."""
    found, notes = catalogue.finished_sessions(protocol, cfg, ratings_dir or paths.ratings_dir())
    return [e.path for e in found], notes


def sessions_used(p: Mapping[str, Any], configs: Mapping[str, Any]):
    """Per SARL method the recorded sessions used (paths) and the notes on those left out (each once: a
    refused file is a note of both methods' protocols)."""
    found, notes = {}, []
    for kind in LABEL:
        paths_, skipped = (
            recorded_sessions(p[f"protocol_{kind}"], configs[kind]) if p["use_sessions"] else ([], [])
        )
        found[kind], notes = paths_, notes + [n for n in skipped if n not in notes]  # a refusal once
    return found, notes


@dataclass(frozen=True)
class Run:
    """One experiment's run: what it ran with and what came out.

    Attributes: ``section``; ``parameters`` (as given); ``configs`` / ``experts`` per SARL method and the
    ``baseline_cfg``; ``source`` per method ("computer", "simulated", "human"); ``results`` (TrialResults per
    method), ``baseline`` (the PI^BB Trials), ``trials`` (every Trials computed or read here), ``notes``
    (sessions not used) and the recorded ``sessions`` replayed per method (paths; no key where the computer
    expert or the simulated rater answered)."""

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
    sessions: Mapping[str, tuple] = field(default_factory=dict)

    @property
    def task(self) -> str:
        return self.section.task

    def tag(self, kind: str) -> str:
        """ ", SIMULATED rater" / ", human expert" / "" for labels of ``kind``'s lines."""
        return {"computer": "", "simulated": ", SIMULATED rater", "human": ", human expert"}[
            self.source[kind]
        ]


def run_experiment(parameters: Mapping[str, Any], provenance: Any = None) -> Run:
    """Run experiment ``parameters["experiment"]``: its trials, or its recorded sessions replayed.

    Recorded sessions are replayed where there are any (human sections), else the computer expert or the
    simulated rater answers; both SARL methods and the PI^BB baseline run in one pool of workers (cached
    per trial); ``provenance`` (a :class:`sarl_lib.runs.provenance.Provenance`) records every experiment's
    trials."""
    p = dict(parameters)
    section = SECTIONS[p["experiment"]]
    configs, experts, baseline_cfg = configure(section, p)
    found, notes = sessions_used(p, configs)
    name = {k: f"{section.experiment} {LABEL[k]}" for k in LABEL}
    source = {
        k: "human" if found[k] else ("simulated" if p["expert"] == "simulated_human" else "computer")
        for k in LABEL
    }
    specs = [
        trials.Spec(configs[k], experts[k], p["n_trials"], p["master_seed"], name[k])
        for k in LABEL
        if not found[k]
    ]
    specs.append(
        trials.Spec(
            baseline_cfg, None, p["baseline_n_trials"], p["baseline_master_seed"], f"PI^BB {section.task}"
        )
    )
    done = trials.run_many(specs, n_jobs=p["n_jobs"], scheduler=p["scheduler"] or None)
    for t in done if provenance is not None else ():
        provenance.add_trials(t)
    by_name = {t.name: t for t in done}
    results = {
        k: [sessions.session_results(f) for f in found[k]] if found[k] else list(by_name[name[k]].results)
        for k in LABEL
    }
    return Run(
        section,
        p,
        configs,
        experts,
        baseline_cfg,
        source,
        results,
        by_name[f"PI^BB {section.task}"],
        tuple(done),
        tuple(notes),
        {k: tuple(found[k]) for k in LABEL if found[k]},
    )
