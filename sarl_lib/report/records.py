"""The record of a chapter-6 run: every trial's measures per method, written to
``report/results/<experiment>.json``.

A record holds only what the trials decide (no wall times, no dates): two cold runs, or runs with one or two
workers, give byte-identical files. Layout::

    {"experiment", "section", "table", "parameters", "methods": {"single" | "multi" | "pibb": {"source",
     "config", "expert", "sessions", "trials", "summary"}}}

``trials`` holds :func:`sarl_lib.runs.measures.trial_measures` of each trial, ``summary`` their
:func:`~sarl_lib.runs.measures.measures_summary`. NaN is written as null (strict JSON).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from sarl_lib import files, paths
from sarl_lib.runs import cache, measures
from sarl_lib.thesis import SECTIONS

METHODS = ("single", "multi", "pibb")
METHOD_LABELS = {"single": "single GP", "multi": "multi GP", "pibb": "PI^BB RL"}
#: The column of each method in the thesis's tables (``thesis_values.yaml``).
THESIS_COLUMNS = {"single": "single_gp", "multi": "multi_gp", "pibb": "pibb"}
#: Who answered: a computer expert, the simulated rater, recorded human sessions, or the true return (PI^BB).
SOURCE_LABELS = {"computer": "", "simulated": " (simulated rater)", "human": " (human expert)", "true": ""}
SARL = ("single", "multi")


def results_dir() -> Path:
    """``report/results``: one JSON record per chapter-6 experiment."""
    return paths.report_dir() / "results"


def column_label(method: str, source: str) -> str:
    """Label of a method's columns: "single GP", "multi GP (simulated rater)", "PI^BB RL"."""
    return METHOD_LABELS[method] + SOURCE_LABELS[source]


def method_record(
    results: Sequence[Any],
    *,
    source: str,
    config: Mapping[str, Any] | None,
    expert: Mapping[str, Any] | None,
    sessions: Sequence[str] = (),
) -> dict[str, Any]:
    """One method of an experiment: its trials' measures and their summary. ``source`` is "computer",
    "simulated" (the simulated rater), "human" (recorded sessions, named in ``sessions``) or "true" (PI^BB on
    the programmed return)."""
    if source not in SOURCE_LABELS:
        raise ValueError(f"source must be one of {', '.join(map(repr, SOURCE_LABELS))}; got {source!r}")
    trials = [measures.trial_measures(r) for r in results]
    return {
        "source": source,
        "config": files.plain(config, nan="none"),
        "expert": files.plain(expert, nan="none"),
        "sessions": list(sessions),
        "trials": trials,
        "summary": measures.measures_summary(trials),
    }


def variant_entry(variant: Any, position: int, trials: list[dict], **extra: Any) -> dict[str, Any]:
    """One variant of a chapter-8, -9 or -10 record: ``variant``'s label, its ``position`` among the
    chapter's variants, its learner config and expert (plain JSON, :func:`sarl_lib.runs.cache.config_dict`),
    its ``trials``' measures and the chapter's ``extra`` fields (a summary, the trial function, ...)."""
    return {
        "label": variant.label,
        "position": position,
        "config": variant.cfg.to_dict(),
        "expert": cache.config_dict(variant.expert),
        "trials": trials,
        **extra,
    }


def experiment_record(experiment: str, parameters: Mapping[str, Any], methods: Mapping[str, dict]) -> dict:
    """The record of one chapter-6 run: its parameters and one :func:`method_record` per method."""
    section = SECTIONS[experiment]
    missing = [m for m in METHODS if m not in methods]
    if missing:
        raise ValueError(f"{experiment}: no record for method(s) {', '.join(missing)}")
    return {
        "experiment": experiment,
        "section": section.section,
        "table": section.table,
        "parameters": files.plain(dict(parameters), nan="none"),
        "methods": {m: methods[m] for m in METHODS},
    }


def dumps(record: Mapping[str, Any]) -> str:
    """Canonical JSON text of a record (sorted keys, NaN as null): equal records give equal bytes."""
    return files.dumps(dict(record), indent=1, nan="none")


def save_record(record: Mapping[str, Any], folder: Path | None = None) -> Path:
    """Write ``record`` to ``<folder>/<experiment>.json`` (default ``report/results``), atomically."""
    return files.atomic_write(Path(folder or results_dir()) / f"{record['experiment']}.json", dumps(record))


def load_records(folder: Path | None = None) -> dict[str, dict]:
    """The records present under ``folder`` (default ``report/results``), in :data:`SECTIONS` order."""
    folder = Path(folder or results_dir())
    return {
        name: json.loads((folder / f"{name}.json").read_text())
        for name in SECTIONS
        if (folder / f"{name}.json").exists()
    }


def sources(record: Mapping[str, Any]) -> set[str]:
    """Who rated for the two SARL methods of ``record`` ({"computer"}, {"simulated"}, ...)."""
    return {record["methods"][m]["source"] for m in SARL}


def values(record: Mapping[str, Any], method: str, key: str) -> list:
    """``key`` of every trial of ``method``."""
    return [t[key] for t in record["methods"][method]["trials"]]


def mean(record: Mapping[str, Any], method: str, key: str) -> float:
    """Mean of ``key`` over the trials of ``method``."""
    return float(np.mean(values(record, method, key)))


def typical_trial(trials: Sequence[Mapping[str, Any]]) -> int:
    """Index of the trial with the median viapoint distance.

    Index of the trial with the median viapoint distance (the lower median for an even number): the
    typical run whose convergence and reward surfaces the figures show."""
    order = sorted(range(len(trials)), key=lambda i: (trials[i]["viapoint_distance"], i))
    return order[(len(order) - 1) // 2]


def number(value: Any) -> float:
    """A record's number as a float (None, i.e. a NaN written as null, is NaN)."""
    return float("nan") if value is None else float(value)
