"""The report's command line, the last step of ``make reproduce``.

``python -m sarl_lib.report tables | index | finish --started T --profile P | verdicts``: record the run's
wall time, check the required tables, rewrite the index page."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Sequence

from sarl_lib import paths
from sarl_lib.report import chapter9
from sarl_lib.report.conclusions import verdict_counts
from sarl_lib.report.index import write_index
from sarl_lib.report.records import load_records
from sarl_lib.report.tables import save_results_table
from sarl_lib.runs import provenance

#: The tables ``make reproduce`` must leave in report/tables (a contract with the users of the report): the
#: thesis's Tables 6-1 ... 6-7 and chapter 9's.
REQUIRED_TABLES = tuple(f"table-6-{n}" for n in range(1, 8)) + chapter9.TABLE_STEMS


def missing_tables(folder: Path | None = None) -> list[str]:
    """Files of :data:`REQUIRED_TABLES` (``.csv`` and ``.md``) missing from ``folder`` (report/tables)."""
    folder = Path(folder or paths.tables_dir())
    return [
        f"{t}.{ext}" for t in REQUIRED_TABLES for ext in ("csv", "md") if not (folder / f"{t}.{ext}").exists()
    ]


def verdict_line(counts: dict[str, int] | None = None) -> str:
    """The verdict counts of the conclusions as one line.

    "5 holds, 3 partly, 2 does not hold, 2 not testable" (of :func:`verdict_counts`; "no conclusions
    checked" without records)."""
    counts = verdict_counts() if counts is None else counts
    return ", ".join(f"{n} {v}" for v, n in counts.items()) or "no conclusions checked"


def finish(started: float, profile: str) -> dict[str, Any]:
    """End of ``make reproduce``: record, check the tables, rewrite the index.

    End of ``make reproduce``: record its wall time (:func:`sarl_lib.runs.provenance.record_reproduce`),
    check that every required table exists, and rewrite the index page (which shows the run records)."""
    rec = provenance.record_reproduce(started, profile)
    missing = missing_tables()
    if missing:
        raise SystemExit(
            f"error: make reproduce left no {', '.join(missing)} in {paths.relative(paths.tables_dir())}"
        )
    write_index()
    return rec


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sarl_lib.report")
    sub = parser.add_subparsers(dest="what", required=True)
    sub.add_parser("tables", help="rewrite Tables 6-2 ... 6-7 from report/results")
    sub.add_parser("index", help="rewrite report/index.html")
    sub.add_parser("verdicts", help="print the verdict counts of the conclusions")
    fin = sub.add_parser("finish", help="record a make reproduce run, check the tables, rewrite the index")
    fin.add_argument("--started", type=float, required=True)
    fin.add_argument("--profile", required=True)
    args = parser.parse_args(argv)
    if args.what == "tables":
        for record in load_records().values():
            for path in save_results_table(record):
                print(paths.relative(path))
    elif args.what == "index":
        print(paths.relative(write_index()))
    elif args.what == "verdicts":
        print(verdict_line())
    else:
        rec = finish(args.started, args.profile)
        print(
            f"reproduce ({args.profile}): {rec['wall_time_s']:.0f} s, {len(rec['notebooks_rebuilt'])} of "
            f"{rec['notebooks']} notebooks rebuilt, {rec['trials_computed']} trials computed, "
            f"{rec['trials_cached']} from the cache; report/index.html; conclusions: {verdict_line()}"
        )
    return 0
