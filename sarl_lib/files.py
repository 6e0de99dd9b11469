"""Files written so that a crash never leaves half of one, and the one JSON conversion of the library.

Every file the library writes (tables, records, resolved parameters, cache entries, session headers) goes
through :func:`atomic_write`: the bytes go to a temporary file in the same folder, are flushed and fsynced,
the temporary file is renamed over the target and the folder is fsynced, so a reader sees the old file or
the new one, never a part. A failure removes the temporary file and re-raises; ``ENOSPC`` is reported as a
full disk naming the file.
"""

from __future__ import annotations

import dataclasses
import errno
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np


class DiskFullError(OSError):
    """The disk (or quota) was full while writing the named file; nothing of the new content was kept."""


def fsync_dir(folder: Path) -> None:
    """fsync a folder so a rename inside it survives a power cut (a no-op where folders cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write(path: Path | str, data: bytes | str) -> Path:
    """Write ``data`` (str is UTF-8 encoded) to ``path`` atomically and durably; returns the path.

    The parent folder is created if needed. Raises :class:`DiskFullError` on a full disk; any other
    ``OSError`` propagates. The temporary file never outlives the call."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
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
        raise
    fsync_dir(path.parent)
    return path


class _suppress_missing:
    def __enter__(self):
        return self

    def __exit__(self, kind, value, tb):
        return kind is not None and issubclass(kind, FileNotFoundError)


def plain(value: Any, *, nan: Any = "keep") -> Any:
    """``value`` converted to JSON types: dataclasses and mappings to dicts, tuples and arrays to lists,
    numpy scalars to Python numbers, Paths to strings. ``nan="none"`` turns NaN and infinities into
    ``None`` (strict JSON); by default they stay floats (Python's json writes them as NaN/Infinity)."""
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
    """Deterministic JSON text of ``value`` (:func:`plain`, sorted keys, strict by default) ending in a newline."""
    return json.dumps(plain(value, nan=nan), indent=indent, sort_keys=True, allow_nan=nan != "none") + "\n"


def write_json(path: Path | str, value: Any, **kwargs: Any) -> Path:
    """:func:`dumps` ``value`` into ``path`` with :func:`atomic_write`."""
    return atomic_write(path, dumps(value, **kwargs))
