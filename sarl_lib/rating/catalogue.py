"""Which recorded sessions count, per protocol and rater.

The finished sessions under ``ratings/``. Only a finished session saved to ``ratings/`` counts (thesis 6-1-2
human-expert runs). Sessions being rated, or started only to try the window, live in the drafts folder
(:data:`DRAFTS`, ignored by git) until they finish; a session under ``ratings/`` that is unfinished (e.g.
undone after it finished) is listed with the word "unfinished" and never used. Anything named ``*.jsonl``
there that is not a regular file (directory, FIFO, symbolic link) is refused by name and never followed or
read; two files with the same session content (a copy whose header was edited to the new name) are counted
once, with a note naming both.

``python -m sarl_lib.rating.catalogue`` prints the finished sessions' paths, one a line (``make reproduce``
depends on the stamp of every entry instead: :mod:`sarl_lib.runs.ratings_stamp`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sarl_lib import files, paths
from sarl_lib.rating.reader import Contents, flatten, read_session, refuse_irregular
from sarl_lib.rating.records import SessionError, final_done

#: Where the rating window creates new sessions by default: ``ratings/drafts/`` (ignored by git, not read
#: by ``make reproduce``). A finished session is moved from here to ``ratings/`` (:func:`publish`).
DRAFTS: Path = paths.RATINGS / "drafts"


@dataclass(frozen=True)
class Entry:
    """One ``*.jsonl`` entry of a ratings folder.

    Attributes
    ----------
    path : the file.
    contents : its validated contents, or None when it was refused.
    problem : why it does not count (unreadable, not a regular file, a duplicate), or None.
    """

    path: Path
    contents: Contents | None
    problem: str | None = None

    @property
    def finished(self) -> bool:
        return self.contents is not None and final_done(self.contents.events) is not None

    @property
    def rater(self) -> str:
        return self.contents.header.rater if self.contents else ""

    def label(self) -> str:
        """``<file> (rater <name>)`` for notes and tables."""
        return f"{self.path.name} (rater {self.rater or 'not named'})"


def content_key(contents: Contents) -> str:
    """A digest of a session's content apart from its name.

    Header (config, seed, rater, creation time) and every event with its time. Two files with the same key are
    one session recorded once.
    """
    header = {k: v for k, v in contents.header.to_json().items() if k != "session"}
    events = [dataclasses.asdict(e) for e in contents.events]
    text = json.dumps([header, events], sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def scan(ratings_dir: str | os.PathLike | None = None) -> list[Entry]:
    """Every ``*.jsonl`` entry of ``ratings_dir`` in name order.

    ``ratings_dir`` defaults to ``ratings/``; never modifies an entry.
    """
    folder = Path(ratings_dir or paths.RATINGS)
    entries: list[Entry] = []
    seen: dict[str, Path] = {}
    for path in sorted(folder.glob("*.jsonl")):
        try:
            refuse_irregular(path)
            contents = read_session(path)
        except SessionError as exc:
            entries.append(Entry(path, None, f"not used ({exc})"))
            continue
        key = content_key(contents)
        if key in seen:
            entries.append(
                Entry(
                    path,
                    contents,
                    f"not used: the same session as {seen[key].name} (same header and "
                    f"ratings), counted once as {seen[key].name}",
                )
            )
            continue
        seen[key] = path
        entries.append(Entry(path, contents))
    return entries


def differences(stored: Any, cfg: Any) -> list[str]:
    """Dotted config keys where the session's config differs from ``cfg``.

    The seed apart.
    """
    a = flatten(dataclasses.replace(stored, seed=cfg.seed).to_dict())
    b = flatten(cfg.to_dict())
    return [
        f"{k} {a.get(k)!r} (this run: {b.get(k)!r})" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)
    ]


def finished_sessions(
    protocol: str, cfg: Any = None, ratings_dir: str | os.PathLike | None = None
) -> tuple[list[Entry], list[str]]:
    """The finished sessions of ``protocol`` with config ``cfg``, and notes.

    The finished sessions of manual ``protocol`` under ``ratings_dir`` (default ``ratings/``) whose learner
    config equals ``cfg`` apart from the seed (any config when ``cfg`` is None), and one note for every other
    entry of that protocol or of no readable protocol: refused, duplicate, unfinished, other settings.

    Returns ``(entries, notes)``; ``entry.path``, ``entry.rater`` and ``entry.label()`` name a session. The
    human-expert tables take the mean and std over the returned sessions and list them.
    """
    found, notes = [], []
    for entry in scan(ratings_dir):
        if entry.contents is None:
            notes.append(f"{entry.path.name}: {entry.problem}")
            continue
        if entry.contents.header.protocol != protocol:
            continue
        if entry.problem:
            notes.append(f"{entry.label()}: {entry.problem}")
            continue
        why = [] if entry.finished else [f"unfinished ({len(entry.contents.effective)} rating(s) so far)"]
        if cfg is not None:
            diff = differences(entry.contents.header.learner_config(), cfg)
            if diff:
                why.append("recorded with other settings than this run: " + ", ".join(diff[:3]))
        if why:
            notes.append(f"{entry.label()}: not used, " + "; ".join(why))
        else:
            found.append(entry)
    return found, notes


def finished_paths(ratings_dir: str | os.PathLike | None = None) -> list[Path]:
    """The finished, counted sessions of every protocol."""
    return [e.path for e in scan(ratings_dir) if e.problem is None and e.finished]


def publish(session_path: Path, ratings_dir: str | os.PathLike | None = None) -> Path:
    """Move a finished session file from drafts to ``ratings_dir``.

    ``ratings_dir`` defaults to ``ratings/``; the name is kept and nothing is overwritten. The file keeps its
    inode, so an open session keeps its lock and handle. Returns the new path.
    """
    target = Path(ratings_dir or paths.RATINGS) / session_path.name
    refuse_irregular(session_path)
    try:
        os.link(session_path, target, follow_symlinks=False)
    except FileExistsError:
        raise SessionError(
            f"{paths.relative(target)} exists already: the finished session stays at "
            f"{paths.relative(session_path)} (rename one of them by hand)"
        ) from None
    os.unlink(session_path)
    files.fsync_dir(target.parent)
    files.fsync_dir(session_path.parent)
    return target


if __name__ == "__main__":  # python -m sarl_lib.rating.catalogue [folder]
    import sys

    for p in finished_paths(sys.argv[1] if len(sys.argv) > 1 else None):
        print(paths.relative(p))
