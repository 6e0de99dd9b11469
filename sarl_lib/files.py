"""Crash-safe file writes and the library's one JSON conversion.

:func:`atomic_write` is the one way the library writes a file (tables, records, figures, provenance, cache
entries): a reader sees the old file or the new one, never a part of either. :func:`plain` and
:func:`dumps` turn results into JSON types and deterministic JSON text.
"""

from __future__ import annotations

import dataclasses
import errno
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np


class DiskFullError(OSError):
    """The disk or quota was full while writing the named file.

    Nothing of the new content was kept: the target is unchanged.
    """


def fsync_dir(folder: Path) -> None:
    """fsync ``folder`` so that a rename inside it survives a power cut.

    A no-op where folders cannot be opened.
    """
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


#: A writer for :func:`atomic_write`: writes the whole content into the temporary file at the path given.
Writer = Callable[[Path], object]


def atomic_write(path: Path | str, data: bytes | str | Writer) -> Path:
    """Write ``data`` to ``path`` atomically and durably; returns ``path``.

    ``data`` is bytes, a str (UTF-8 encoded) or a :data:`Writer` callback, called with the path of the
    temporary file for writers that want a file name: ``atomic_write(out, lambda tmp: fig.savefig(tmp,
    format="png"))``. The temporary file's name ends in ``.tmp``, so a writer that infers a format from the
    name must be given it.

    Contract: the content goes to a temporary file in the target's folder (created if needed), is fsynced,
    renamed over ``path``, and the folder is fsynced, so a reader or a crash sees the old file or the new
    one. On any failure (an exception of the writer included) the temporary file is removed and the target
    is left as it was; the exception propagates with a note naming ``path``, and a full disk or quota is
    raised as :class:`DiskFullError` naming it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = None if callable(data) else data.encode("utf-8") if isinstance(data, str) else bytes(data)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        if raw is None:
            os.close(fd)
            data(Path(tmp))
            _fsync_file(tmp)
        else:
            with os.fdopen(fd, "wb") as handle:
                handle.write(raw)
                handle.flush()
                os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        with _suppress_missing():
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
            raise DiskFullError(
                exc.errno, f"disk full while writing {path}; the file was not changed"
            ) from exc
        if isinstance(exc, Exception):
            exc.add_note(f"while writing {path} (the file was not changed)")
        raise
    fsync_dir(path.parent)
    return path


def _fsync_file(name: str) -> None:
    """fsync the file ``name`` (what a :data:`Writer` wrote through its own handle)."""
    fd = os.open(name, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class _suppress_missing:
    def __enter__(self):
        return self

    def __exit__(self, kind, value, tb):
        return kind is not None and issubclass(kind, FileNotFoundError)


def plain(value: Any, *, nan: Any = "keep") -> Any:
    """``value`` converted to JSON types, recursively.

    Dataclasses (their fields) and mappings become dicts, tuples and arrays lists, numpy scalars Python
    numbers, Paths strings. ``nan="none"`` turns NaN and infinities into ``None`` (strict JSON); by default
    they stay floats (Python's json writes them as NaN/Infinity).
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): plain(v, nan=nan) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v, nan=nan) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist(), nan=nan)
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, Path):
        return value.as_posix()
    if isinstance(value, float) and nan == "none" and not math.isfinite(value):
        return None
    return value


def dumps(value: Any, *, indent: int | None = 1, nan: Any = "none") -> str:
    """Deterministic JSON text of ``value``, ending in a newline.

    :func:`plain` first, keys sorted, strict JSON (NaN as null) by default.
    """
    return json.dumps(plain(value, nan=nan), indent=indent, sort_keys=True, allow_nan=nan != "none") + "\n"


def write_json(path: Path | str, value: Any, **kwargs: Any) -> Path:
    """:func:`dumps` ``value`` into ``path`` with :func:`atomic_write`."""
    return atomic_write(path, dumps(value, **kwargs))
