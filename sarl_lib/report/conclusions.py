"""The thesis's conclusions (Sections 6-3 ... 6-5, 7-1, 7-2, 7-3), checked against the chapter-6 records.

Each conclusion is a :class:`Check`: the records it needs and a small function that measures and decides.
:func:`conclusions` runs them in a loop; the claims, where the thesis draws them and the rules are prose in
``params/conclusions.yaml`` (:mod:`sarl_lib.report.prose`). Verdicts: "holds", "partly", "does not hold",
"not testable", "see tables" or "missing" (a run the check needs has no record).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from sarl_lib.report import prose, stats, tables
from sarl_lib.report.records import SARL, load_records, mean, sources, values
from sarl_lib.thesis import SECTIONS

COMPUTER = ("viapoint_computer", "viaplane_computer", "viaplane_var_computer")
HUMAN = ("viapoint_human", "viaplane_human", "viaplane_var_human")
VERDICTS = ("holds", "partly", "does not hold", "not testable", "see tables", "missing")
Records = Mapping[str, Mapping[str, Any]]


@dataclass(frozen=True)
class Finding:
    """What a check measured, and its verdict.

    What a check measured (text), its verdict, and a rule other than the claim's own (None: the
    claim's)."""

    measured: str
    verdict: str
    rule: str | None = None


@dataclass(frozen=True)
class Check:
    """One conclusion of the thesis and the function deciding it.

    A conclusion (``key`` in conclusions.yaml), the records it needs (all of ``needs``, or any of
    ``needs_any``) and the function deciding it."""

    key: str
    run: Callable[[Records], Finding]
    needs: tuple[str, ...] = ()
    needs_any: tuple[str, ...] = ()

    def ready(self, records: Records) -> bool:
        return all(n in records for n in self.needs) and (
            not self.needs_any or any(n in records for n in self.needs_any)
        )


def _fmt(x: float, digits: int = 2) -> str:
    return tables.format_number(float(x), digits)


def _all_any(ok: Sequence[bool]) -> str:
    return "holds" if all(ok) else ("partly" if any(ok) else "does not hold")


def _name(experiment: str) -> str:
    return experiment.replace("_", " ")


def _sarl(records: Records) -> list[tuple[str, str]]:
    return [(n, m) for n in (*COMPUTER, *HUMAN) if n in records for m in SARL]


def accuracy(records: Records) -> Finding:
    means = [mean(records[n], m, "viapoint_distance") for n in COMPUTER for m in SARL]
    initial = float(
        np.mean(
            [
                t["initial_viapoint_distance"]
                for n in COMPUTER
                for t in records[n]["methods"]["single"]["trials"]
            ]
        )
    )
    worst = max(means)
    return Finding(
        f"mean viapoint distance {_fmt(min(means))}-{_fmt(worst)} m over the six computer-expert methods "
        f"(initial policy: {_fmt(initial)} m)",
        "holds" if worst <= prose.numbers()["reasonable_distance"] else "does not hold",
    )


def queries_rarely_above_50(records: Records) -> Finding:
    sarl = _sarl(records)
    counts = [c for n, m in sarl for c in values(records[n], m, "n_queries")]
    over = sum(c > 50 for c in counts)
    per = ", ".join(
        f"{_name(n)} {m}: {sum(c > 50 for c in values(records[n], m, 'n_queries'))}"
        f"/{len(values(records[n], m, 'n_queries'))}"
        for n, m in sarl
    )
    return Finding(
        f"{over} of {len(counts)} SARL trials above 50 ({per}); most {max(counts)}",
        "holds" if over <= len(counts) * prose.numbers()["rarely_share"] else "does not hold",
    )


def rollouts(records: Records) -> Finding:
    sarl = _sarl(records)
    sarl_max = max(r for n, m in sarl for r in values(records[n], m, "n_rollouts"))
    pibb = [r for n in records for r in values(records[n], "pibb", "n_rollouts")]
    init = max(q for n, m in sarl if m == "single" for q in values(records[n], m, "n_initial_queries"))
    verdict = "holds" if sarl_max <= 250 else ("partly" if sarl_max - init <= 250 else "does not hold")
    return Finding(
        f"SARL {sarl_max} rollouts per trial ({init} initial demonstrations + {sarl_max - init} for the "
        f"policy updates); PI^BB {max(pibb) if pibb else '-'}",
        verdict,
    )


def viapoint_single_vs_multi(records: Records) -> Finding:
    r = records["viapoint_computer"]
    tq, _ = stats.welch(values(r, "multi", "n_queries"), values(r, "single", "n_queries"))
    td, _ = stats.welch(values(r, "single", "viapoint_distance"), values(r, "multi", "viapoint_distance"))
    measured = (
        f"queries single {_fmt(mean(r, 'single', 'n_queries'), 3)} vs multi "
        f"{_fmt(mean(r, 'multi', 'n_queries'), 3)} "
        f"(t = {tq:.1f}); distance single {_fmt(mean(r, 'single', 'viapoint_distance'))} vs multi "
        f"{_fmt(mean(r, 'multi', 'viapoint_distance'))} m (t = {td:.1f})"
    )
    fewer, similar = tq > 2, abs(td) < 2 or td < 0
    verdict = "holds" if fewer and similar else ("partly" if fewer or similar else "does not hold")
    return Finding(measured, verdict if not math.isnan(tq) else "not testable")


def segments_vs_whole(records: Records) -> Finding:
    parts, similar = [], []
    for n in ("viaplane_computer", "viaplane_var_computer"):
        r = records[n]
        for key, unit in (("viapoint_distance", "m"), ("viaplane_sse_summary", "m^2")):
            t, _ = stats.welch(values(r, "single", key), values(r, "multi", key))
            similar.append(abs(t) < 2 if not math.isnan(t) else None)
            parts.append(
                f"{_name(n)} {key.split('_')[0]}: single {_fmt(mean(r, 'single', key))} vs "
                f"multi {_fmt(mean(r, 'multi', key))} {unit} (t = {t:.1f})"
            )
    return Finding("; ".join(parts), "not testable" if None in similar else _all_any(similar))


def single_less_accurate_fewer_queries(records: Records) -> Finding:
    acc = [
        mean(records[n], "single", "viapoint_distance") > mean(records[n], "multi", "viapoint_distance")
        for n in COMPUTER
    ]
    q = [mean(records[n], "single", "n_queries") < mean(records[n], "multi", "n_queries") for n in COMPUTER]
    verdict = "holds" if all(acc) and all(q) else ("partly" if any(acc) or any(q) else "does not hold")
    return Finding(
        f"single GP farther from the viapoint in {sum(acc)} of 3 computer experiments; fewer queries "
        f"in {sum(q)} of 3",
        verdict,
    )


def multi_fewer_during_learning(records: Records) -> Finding:
    parts, ok = [], []
    for n in COMPUTER:
        s, m = mean(records[n], "single", "n_active_queries"), mean(records[n], "multi", "n_active_queries")
        ok.append(m < s)
        parts.append(f"{_name(n)}: single {_fmt(s, 3)} vs multi {_fmt(m, 3)}")
    return Finding("; ".join(parts), _all_any(ok))


def pibb_better(records: Records) -> Finding:
    ok, parts = [], []
    for n in COMPUTER:
        r = records[n]
        keys = ("viapoint_distance",) + (("viaplane_sse_summary",) if SECTIONS[n].task != "viapoint" else ())
        ok += [all(mean(r, "pibb", key) < mean(r, m, key) for m in SARL) for key in keys]
        parts.append(
            f"{_name(n)}: PI^BB {_fmt(mean(r, 'pibb', 'viapoint_distance'))} m vs "
            f"{_fmt(mean(r, 'single', 'viapoint_distance'))} / {_fmt(mean(r, 'multi', 'viapoint_distance'))} "
            "m"
        )
    return Finding("; ".join(parts), _all_any(ok))


def variance_features_help(records: Records) -> Finding:
    a, b = records["viaplane_computer"], records["viaplane_var_computer"]
    ok, parts = [], []
    for m in SARL:
        ok += [mean(b, m, key) < mean(a, m, key) for key in ("viaplane_sse_summary", "viapoint_distance")]
        parts.append(
            f"{m} GP: SSE {_fmt(mean(a, m, 'viaplane_sse_summary'))} -> "
            f"{_fmt(mean(b, m, 'viaplane_sse_summary'))} m^2, "
            f"distance {_fmt(mean(a, m, 'viapoint_distance'))} -> {_fmt(mean(b, m, 'viapoint_distance'))} m"
        )
    wa, wb = a["parameters"].get("w_plane"), b["parameters"].get("w_plane")
    note = (
        ""
        if wa == wb
        else f" (expert's plane weight {wa:g} -> {wb:g}, as in the original's runs: not the features alone)"
    )
    return Finding("; ".join(parts) + note, _all_any(ok))


def acquisition_focuses(records: Records) -> Finding:
    shares = [
        max(seg) / sum(seg)
        for n in ("viaplane_computer", "viaplane_var_computer")
        if n in records
        for seg in values(records[n], "multi", "active_by_segment")
        if seg and sum(seg) > 0
    ]
    share = float(np.mean(shares)) if shares else float("nan")
    verdict = (
        "not testable"
        if not shares
        else ("holds" if share >= prose.numbers()["focus_share"] else "does not hold")
    )
    return Finding(
        f"the most-queried segment takes {share:.0%} of a multi-GP trial's active queries on average "
        "(two-objective computer experiments)",
        verdict,
    )


def _about_people(experiment: str) -> Callable[[Records], Finding]:
    def check(records: Records) -> Finding:
        r = records[experiment]
        d = ", ".join(f"{m} {_fmt(mean(r, m, 'viapoint_distance'))} m" for m in SARL)
        if sources(r) != {"human"}:
            return Finding(
                f"simulated rater: viapoint distance {d}", "not testable", prose.rule_without_person()
            )
        return Finding(f"recorded sessions: viapoint distance {d}", "see tables")

    return check


CHECKS: tuple[Check, ...] = (
    Check("accuracy", accuracy, needs=COMPUTER),
    Check("queries_rarely_above_50", queries_rarely_above_50, needs_any=COMPUTER + HUMAN),
    Check("rollouts", rollouts, needs_any=COMPUTER + HUMAN),
    Check("viapoint_single_vs_multi", viapoint_single_vs_multi, needs=("viapoint_computer",)),
    Check("segments_vs_whole", segments_vs_whole, needs=("viaplane_computer", "viaplane_var_computer")),
    Check("single_less_accurate_fewer_queries", single_less_accurate_fewer_queries, needs=COMPUTER),
    Check("multi_fewer_during_learning", multi_fewer_during_learning, needs=COMPUTER),
    Check("pibb_better", pibb_better, needs=COMPUTER),
    Check(
        "variance_features_help", variance_features_help, needs=("viaplane_computer", "viaplane_var_computer")
    ),
    Check(
        "acquisition_focuses", acquisition_focuses, needs_any=("viaplane_computer", "viaplane_var_computer")
    ),
    Check("human_beats_computer", _about_people("viapoint_human"), needs=("viapoint_human",)),
    Check("variance_features_human", _about_people("viaplane_var_human"), needs=("viaplane_var_human",)),
)


def conclusions(records: Records):
    """The thesis's conclusions checked, one row per :data:`CHECKS` entry.

    The thesis's conclusions as a DataFrame (#, claim, thesis, measured, rule, verdict), one row per
    :data:`CHECKS` entry. Deterministic given the records."""
    rows = []
    for check in CHECKS:
        text = prose.claim(check.key)
        found = check.run(records) if check.ready(records) else Finding("", "missing", "")
        rows.append(
            {
                "claim": text.claim,
                "thesis": text.thesis,
                "measured": found.measured,
                "rule": text.rule if found.rule is None else found.rule,
                "verdict": found.verdict,
            }
        )
    table = pd.DataFrame(rows)
    table.insert(0, "#", range(1, len(table) + 1))
    return table


def verdict_counts(table=None, records: Records | None = None) -> dict[str, int]:
    """How many conclusions got each verdict.

    ``{verdict: number of conclusions}`` in :data:`VERDICTS` order (verdicts that occur only) -- of
    ``table`` (a :func:`conclusions` table), else of the records under report/results (the make reproduce
    summary line, e.g. ``{"holds": 5, "partly": 3, ...}``)."""
    if table is None:
        table = conclusions(load_records() if records is None else records)
    counts = Counter(table["verdict"])
    return {v: counts[v] for v in VERDICTS if counts[v]}
