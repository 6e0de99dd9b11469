"""The catalogue stamp of ``ratings/``: what the human-expert runs of ``make reproduce`` depend on.

:func:`stamp` lists every ``*.jsonl`` entry of the ratings folder (:func:`sarl_lib.paths.ratings_dir`) as
:func:`sarl_lib.rating.catalogue.scan` sees it: its file name, the SHA-256 of its bytes (None for an entry
that is not a regular file, which is never read), its status (:data:`STATUSES`) and why it is not used.
Given a profile, a finished session that fits no chapter-6 run of that profile
(:func:`sarl_lib.runs.session_fit.why_not_counted`) has the status "other settings" and that reason.

``python -m sarl_lib.runs.ratings_stamp OUT [--profile P]`` writes the stamp to ``OUT``
(``report/logs/ratings.json``) only when its content changed and prints one line per entry that is not used,
naming the file and the reason. The human-expert runs depend on ``OUT``: Make never rebuilds a target whose
prerequisite vanished, but a stamp that changes when a session appears, changes, is damaged or is deleted
rebuilds them, and an unchanged one (same bytes, same time stamp) rebuilds nothing. The index page lists the
entries not used.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path
from typing import Any, Sequence

from sarl_lib import files, paths
from sarl_lib.rating import catalogue
from sarl_lib.rating.reader import read_regular
from sarl_lib.rating.records import SessionError
from sarl_lib.runs import session_fit

#: An entry's status: counted ("finished") or not used, and why.
STATUSES = ("finished", "unfinished", "refused", "duplicate", "other settings")
#: The stamp's name under ``report/logs``.
NAME = "ratings.json"


def _sha256(path: Path) -> str | None:
    try:
        return hashlib.sha256(read_regular(path)).hexdigest()
    except SessionError:  # not a regular file: refused by name, never read
        return None


def _status(entry: catalogue.Entry, profile: str | None = None) -> tuple[str, str | None]:
    """``(status, why it is not used)`` of a catalogue entry (None for a counted session); with ``profile``
    a finished session is checked against that profile's chapter-6 runs."""
    if entry.contents is None:
        return "refused", entry.problem.removeprefix("not used (").removesuffix(")")
    if entry.problem:
        return "duplicate", entry.problem.removeprefix("not used: ")
    if not entry.finished:
        return "unfinished", f"unfinished ({len(entry.contents.effective)} rating(s) so far)"
    why = session_fit.why_not_counted(entry.contents.header, profile) if profile else None
    return ("other settings", why) if why else ("finished", None)


def stamp(ratings_dir: Path | None = None, profile: str | None = None) -> dict[str, Any]:
    """The stamp of ``ratings_dir`` (default :func:`sarl_lib.paths.ratings_dir`), finished sessions checked
    against ``profile``'s chapter-6 runs when given.

    ``{"folder": <folder>, "sessions": [{"file", "sha256", "status", "reason"}, ...]}`` in name order;
    ``reason`` (why the entry is not used) is None for a finished, counted session. No times in it."""
    folder = Path(ratings_dir or paths.ratings_dir())
    entries = []
    for entry in catalogue.scan(folder):
        status, reason = _status(entry, profile)
        entries.append(
            {"file": entry.path.name, "sha256": _sha256(entry.path), "status": status, "reason": reason}
        )
    return {"folder": paths.relative(folder), "sessions": entries}


def write(
    out: Path, ratings_dir: Path | None = None, profile: str | None = None
) -> tuple[dict[str, Any], bool]:
    """Write :func:`stamp` to ``out`` unless it holds the same already; ``(stamp, written)``."""
    made = stamp(ratings_dir, profile)
    text = files.dumps(made)
    out = Path(out)
    if out.exists() and out.read_text(encoding="utf-8") == text:
        return made, False
    files.atomic_write(out, text)
    return made, True


def load(path: Path) -> dict[str, Any] | None:
    """The stamp written at ``path``, or None when there is none (or it is not one)."""
    try:
        made = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return made if isinstance(made, dict) and isinstance(made.get("sessions"), list) else None


def not_used(made: dict[str, Any]) -> list[dict[str, Any]]:
    """The entries of a stamp that no run uses (refused, duplicate, unfinished, other settings)."""
    return [e for e in made["sessions"] if e.get("reason")]


def printable(text: str) -> str:
    """``text`` with every character that is not printable written as an escape (``\\x1b``, ``\\n``), so a
    file name cannot move the cursor or colour a terminal."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def lines(made: dict[str, Any]) -> list[str]:
    """One terminal line per entry of a stamp not used: ``<folder>/<file> is not used: <reason>``."""
    return [printable(f"{made['folder']}/{e['file']} is not used: {e['reason']}") for e in not_used(made)]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sarl_lib.runs.ratings_stamp")
    parser.add_argument("out", type=Path, help="the stamp file (report/logs/ratings.json)")
    parser.add_argument("--ratings", type=Path, default=None, help="the ratings folder (default ratings/)")
    parser.add_argument("--profile", default=None, help="check finished sessions against this profile's runs")
    args = parser.parse_args(argv)
    made, _ = write(args.out, args.ratings, args.profile)
    clear = "\r\x1b[K" if sys.stderr.isatty() else ""  # over a status line of the notebook executor
    for line in lines(made):
        sys.stderr.write(f"{clear}warning: {line}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
