"""Whether a rating session fits a chapter-6 run: the settings its human-expert runs replay sessions with.

A session counts in ``make reproduce`` only when its learner config equals, apart from the seed, the config
of a chapter-6 run that replays sessions of its protocol (``use_sessions: true`` in
``params/ch6_experiments/<run>.yaml``) under the profile asked (default ``full``, the thesis's settings:
what ``make reproduce`` runs). :func:`why_not_counted` says why a session does not; the rating window asks it
before it moves a finished draft to ``ratings/`` (:func:`publish_check`), so a session recorded to try the
window (fewer updates) stays in ``ratings/drafts/`` and never rebuilds a chapter; the catalogue stamp of
``make reproduce`` (:mod:`sarl_lib.runs.ratings_stamp`) lists a finished session under ``ratings/`` that fits
no run as "other settings".
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from sarl_lib import paths
from sarl_lib.rating import catalogue
from sarl_lib.runs import chapter6, params
from sarl_lib.thesis import SECTIONS


def run_configs(protocol: str, profile: str = params.FULL, params_dir: Path | None = None) -> dict[str, Any]:
    """``{run name: LearnerConfig}`` of the chapter-6 runs that replay sessions of manual ``protocol``.

    Every run of ``params/ch6_experiments/`` resolved for ``profile`` whose ``use_sessions`` is true and whose
    ``protocol_single`` or ``protocol_multi`` is ``protocol``; the config is the one the run compares the
    session with (:func:`sarl_lib.runs.chapter6.configure`)."""
    found = {}
    for run in params.runs(params_dir):
        if run.notebook != "ch6_experiments":
            continue
        p = params.resolve(run.params_file, profile, params_dir=params_dir)
        if not p.get("use_sessions"):
            continue
        kinds = [k for k in chapter6.LABEL if p[f"protocol_{k}"] == protocol]
        if kinds:
            configs, _, _ = chapter6.configure(SECTIONS[p["experiment"]], p)
            found[run.name] = configs[kinds[0]]
    return found


def why_not_counted(header: Any, profile: str = params.FULL, params_dir: Path | None = None) -> str | None:
    """Why a session with ``header`` (a :class:`sarl_lib.rating.records.Header`) fits no chapter-6 run under
    ``profile``, or None when it fits one: "no chapter-6 run replays ..." or "recorded with other settings
    than the chapter-6 run <run> (<profile> profile): <key> <value> (this run: <value>), ..." (three keys
    at most)."""
    configs = run_configs(header.protocol, profile, params_dir)
    if not configs:
        return f"no chapter-6 run replays sessions of protocol {header.protocol!r} ({profile} profile)"
    stored = header.learner_config()
    diffs = {name: catalogue.differences(stored, cfg) for name, cfg in configs.items()}
    name, diff = min(diffs.items(), key=lambda item: len(item[1]))
    if not diff:
        return None
    return f"recorded with other settings than the chapter-6 run {name} ({profile} profile): " + ", ".join(
        diff[:3]
    )


def publish_check(profile: str = params.FULL) -> Callable[[Any], str | None]:
    """The rating window's check before a finished draft moves to ``ratings/``: :func:`why_not_counted`
    under ``profile`` (the parameter files are read when it is called, at the end of a session)."""

    def check(header: Any) -> str | None:
        return why_not_counted(header, profile, paths.PARAMS)

    return check
