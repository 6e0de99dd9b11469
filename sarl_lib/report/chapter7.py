"""Chapter 7's steps: gather the records, check them, say what they show.

For ``notebooks/ch7_conclusions.ipynb``: gather the chapter-6 records, check that they ran with Table
6-1's PI^BB design, and say what the reproduction shows."""

from __future__ import annotations

import json
from typing import Any, Mapping

import pandas as pd

from sarl_lib.report import prose
from sarl_lib.report.records import METHOD_LABELS, METHODS, load_records, sources
from sarl_lib.thesis import SECTIONS

COMPUTER_TABLES = ("table-6-2", "table-6-4", "table-6-6")


def gather(profile: str, require_all: bool = True) -> dict[str, dict]:
    """The chapter-6 records of one profile, all of them if required.

    The chapter-6 records (report/results); a RuntimeError when one is missing (``require_all``) or one
    was made with another profile than ``profile``."""
    records = load_records()
    missing = [name for name in SECTIONS if name not in records]
    if missing and require_all:
        raise RuntimeError(
            f"no chapter-6 record for {', '.join(missing)} (report/results/); run make reproduce"
        )
    profiles = {r["parameters"]["profile"] for r in records.values()}
    if profiles - {profile}:
        raise RuntimeError(
            f"the chapter-6 records were made with profile(s) {sorted(profiles)}, this run is {profile!r}"
        )
    return records


def overview(records: Mapping[str, Mapping[str, Any]]):
    """Per record: section, table, and per method who rated and how many trials (a DataFrame)."""
    return pd.DataFrame(
        {
            name: {
                "section": r["section"],
                "table": r["table"],
                **{f"{METHOD_LABELS[m]}: source": r["methods"][m]["source"] for m in METHODS},
                **{f"{METHOD_LABELS[m]}: trials": r["methods"][m]["summary"]["n_trials"] for m in METHODS},
            }
            for name, r in records.items()
        }
    ).T


def check_pibb_design(records: Mapping[str, Mapping[str, Any]], table_6_1) -> dict[str, Any]:
    """The PI^BB settings every chapter-6 method ran with, checked.

    The PI^BB settings every chapter-6 method ran with; a RuntimeError when they differ between methods
    or from ``table_6_1`` (chapter 2's Table 6-1 as a DataFrame, column "this run")."""
    used = {
        json.dumps(r["methods"][m]["config"]["pibb"], sort_keys=True)
        for r in records.values()
        for m in METHODS
    }
    if len(used) != 1:
        raise RuntimeError(
            f"the chapter-6 methods ran with {len(used)} different PI^BB settings: {sorted(used)}"
        )
    pibb_used = json.loads(used.pop())
    table_values = dict(zip(table_6_1["parameter"], table_6_1["this run"]))
    differ = {
        k: (v, table_values.get(k))
        for k, v in pibb_used.items()
        if not float(table_values.get(k, "nan")) == float(v)
    }
    if differ:
        raise RuntimeError(f"Table 6-1 (chapter 2) and the chapter-6 runs differ: {differ}")
    return pibb_used


def reproduction_shows(
    records: Mapping[str, Mapping[str, Any]], conclusions_table, outside, profile: str
) -> str:
    """The closing Markdown of chapter 7: what the reproduction shows.

    The closing Markdown: what the thesis concludes, the verdict counts, the flagged means of the
    computer-expert tables, why numbers can differ, and which human sections used the simulated rater."""
    verdicts = conclusions_table["verdict"].value_counts().to_dict()
    computer = outside[outside["table"].isin(COMPUTER_TABLES)] if len(outside) else outside
    simulated = sorted(n for n, r in records.items() if "simulated" in sources(r))
    which = "; ".join(
        f"{r['method']} {r['measure'].lower()} in {r['table']}, {r['reproduced']:.3g} against "
        f"{r['thesis']:.3g} ± {r['thesis std']:.3g}"
        for _, r in computer.iterrows()
    )
    return "\n".join(
        [
            "**What the thesis concludes.** SARL is feasible: reasonable accuracy, few queries, few "
            "rollouts; segment ratings",
            "pay off only when the task is not simple; a person can shape a steeper reward than the "
            "programmed one.",
            "",
            f"**What this reproduction shows** (profile `{profile}`): of {len(conclusions_table)} checks, "
            f"{', '.join(f'{n} {v}' for v, n in sorted(verdicts.items()))}.",
            f"{len(computer)} reproduced mean(s) of the computer-expert Tables 6-2, 6-4 and 6-6 lie outside "
            "the thesis's",
            f"mean ± std{': ' + which if len(computer) else ''}.",
            "",
            prose.why_different(),
            "The human-expert sections "
            + ", ".join(simulated)
            + " used the SIMULATED rater, so the claims about people "
            "are not tested here."
            if simulated
            else "",
        ]
    )
