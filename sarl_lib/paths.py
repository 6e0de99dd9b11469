"""Where things live, resolved from the package, never the cwd.

papermill, nbmake and JupyterLab each start kernels in a different folder, so every path the library
writes or reads is derived from this file's location: ``ROOT`` is the folder that holds ``sarl_lib/``.

Environment variables redirect folders, so that the test suite can execute the chapter notebooks without
touching the real report, trial cache or recorded sessions:

- ``SARL_REPORT_DIR``: replaces ``report/`` (tables, figures, executed notebooks, provenance);
- ``SARL_CACHE_DIR``: replaces ``.cache/trials`` (the trial cache, :mod:`sarl_lib.runs.cache`);
- ``SARL_RATINGS_DIR``: replaces ``ratings/`` as the recorded sessions the chapter-6 runs read (never
  written: the rating window keeps :data:`RATINGS`).

They are read at call time (the functions below), so a test may set them after import.
"""

from __future__ import annotations

import os
from pathlib import Path

#: Repository root: the parent of the ``sarl_lib`` package folder.
ROOT: Path = Path(__file__).resolve().parent.parent
#: Library sources (the cache key hashes them).
LIB: Path = ROOT / "sarl_lib"
#: Chapter notebooks (committed with outputs stripped).
NOTEBOOKS: Path = ROOT / "notebooks"
#: Parameter files: ``<notebook>.yaml``, ``<notebook>/<run>.yaml``, ``profiles/<profile>.yaml``.
PARAMS: Path = ROOT / "params"
#: Recorded human rating sessions: data, committed, never regenerated.
RATINGS: Path = ROOT / "ratings"
#: The hash-pinned lock file the environment is built from.
LOCK: Path = ROOT / "environment.lock"


def report_dir() -> Path:
    """``report/`` (or ``$SARL_REPORT_DIR``): everything ``make reproduce`` regenerates."""
    return Path(os.environ.get("SARL_REPORT_DIR") or ROOT / "report")


def ratings_dir() -> Path:
    """``ratings/`` (or ``$SARL_RATINGS_DIR``): the recorded sessions the human-expert runs replay."""
    return Path(os.environ.get("SARL_RATINGS_DIR") or RATINGS)


def tables_dir() -> Path:
    """``report/tables``: CSV + Markdown tables."""
    return report_dir() / "tables"


def figures_dir() -> Path:
    """``report/figures``: PNG (+ PDF) figures."""
    return report_dir() / "figures"


def cache_dir() -> Path:
    """``.cache/trials`` (or ``$SARL_CACHE_DIR``): one checked entry per finished trial (runs.cache)."""
    return Path(os.environ.get("SARL_CACHE_DIR") or ROOT / ".cache" / "trials")


def ensure(path: Path) -> Path:
    """Create folder ``path`` (and its parents) if needed and return it."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    return path


def relative(path: Path) -> str:
    """``path`` relative to the repository root, when inside it.

    For messages and provenance; a path outside the repository is returned whole.
    """
    path = Path(path).resolve()
    try:
        return path.relative_to(ROOT).as_posix()
    except ValueError:
        return str(path)
