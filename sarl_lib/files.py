"""Crash-safe file writes and the library's one JSON conversion.

:func:`atomic_write` is the one way the library writes a file (tables, records, figures, provenance, cache
entries): a reader sees the old file or the new one, never a part of either, and a new file gets the
umask's mode. Its temporary files have unique names that :func:`is_temporary` recognises, so nothing counts
or publishes them. :func:`plain` and :func:`dumps` turn results into JSON types and deterministic JSON text.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import json
import math
import os
import re
import secrets
from pathlib import Path
from typing import Any, Callable

import numpy as np

from sarl_lib import config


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

#: The name of every temporary file this module makes: ``.<name>.<8 hex digits>.tmp`` and a writer's suffix.
_TEMPORARY = re.compile(r"\..+\.[0-9a-f]{8}\.tmp(?:\.[A-Za-z0-9]+)*")


def atomic_write(path: Path | str, data: bytes | str | Writer, *, suffix: str = "") -> Path:
    """Write ``data`` to ``path`` atomically and durably; returns ``path``.

    ``data`` is bytes, a str (UTF-8 encoded) or a :data:`Writer` callback, called with the path of the
    temporary file for writers that want a file name: ``atomic_write(out, lambda tmp: fig.savefig(tmp,
    format="png"))``. The temporary file is ``.<name>.<8 hex digits>.tmp`` followed by ``suffix`` (for a
    writer that infers a format from the name, e.g. ``".ipynb"``), unique to this call.

    Contract: the content goes to a temporary file in the target's folder (created if needed), is fsynced,
    renamed over ``path``, and the folder is fsynced, so a reader or a crash sees the old file or the new
    one. The file gets the mode ``0o666`` less the process's umask, as ``open()`` gives a new file, also when
    it replaces one (a replacement is a new file). On any failure (an exception of the writer included) the
    temporary file is removed and the target is left as it was; the exception propagates with a note naming
    ``path``, and a full disk or quota is raised as :class:`DiskFullError` naming it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = None if callable(data) else data.encode("utf-8") if isinstance(data, str) else bytes(data)
    fd, tmp = _create(path.parent, path.name, suffix)
    try:
        if raw is None:
            os.close(fd)
            fd = -1
            data(tmp)
            _fsync_file(tmp)
        else:
            _write_all(fd, raw)
            os.fsync(fd)
            closing, fd = fd, -1
            os.close(closing)
        os.replace(tmp, path)
    except BaseException as exc:
        if fd >= 0:
            with contextlib.suppress(OSError):
                os.close(fd)
        with contextlib.suppress(FileNotFoundError):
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


def scratch_file(folder: Path | str, name: str) -> Path:
    """An empty new file ``.<name>.<8 hex digits>.tmp`` in ``folder``, unique to this call.

    Its mode comes from the umask, as for :func:`atomic_write`; the caller removes it
    (:func:`remove_temporaries` sweeps those a killed process left)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = _create(folder, name, "")
    os.close(fd)
    return tmp


def is_temporary(path: Path | str) -> bool:
    """Whether ``path`` is named as a temporary file of this module: never a result to count or publish."""
    return _TEMPORARY.fullmatch(Path(path).name) is not None


def remove_temporaries(folder: Path | str) -> list[Path]:
    """Remove the temporary files of this module under ``folder`` (and its folders); returns them.

    They are what killed processes left; call it only while no writer is at work in ``folder`` (as the
    holder of its lock, :mod:`sarl_lib.runs.lock`). Dot-folders (a cache, a virtual environment) are not
    searched."""
    found = []
    for top, dirs, names in os.walk(folder):
        dirs[:] = [d for d in dirs if not d.startswith(".")]
        found += [Path(top, n) for n in names if _TEMPORARY.fullmatch(n)]
    for path in sorted(found):
        path.unlink(missing_ok=True)
    return sorted(found)


def _create(folder: Path, name: str, suffix: str) -> tuple[int, Path]:
    """A new temporary file for ``name`` in ``folder``, open for writing: ``(fd, path)``.

    Created with ``O_EXCL`` and mode ``0o666``, so the kernel applies the umask, as for ``open()``: read
    atomically, unlike ``os.umask``, which sets the process-wide mask to read it."""
    flags = os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
    for _ in range(100):
        tmp = folder / f".{name}.{secrets.token_hex(4)}.tmp{suffix}"
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(errno.EEXIST, f"no free temporary name for {name} in {folder}")


def _write_all(fd: int, raw: bytes) -> None:
    """Write all of ``raw`` to ``fd`` (``os.write`` may write less than it is given)."""
    view = memoryview(raw)
    while view:
        view = view[os.write(fd, view) :]


def _fsync_file(name: Path) -> None:
    """fsync the file ``name`` (what a :data:`Writer` wrote through its own handle)."""
    fd = os.open(name, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _same(value: Any, default: Any) -> bool:
    """Whether a field's value is its default (same type and value; arrays are never a default)."""
    return type(value) is type(default) and not isinstance(value, np.ndarray) and value == default


def plain(value: Any, *, nan: Any = "keep") -> Any:
    """``value`` converted to JSON types, recursively.

    Dataclasses (their fields) and mappings become dicts, tuples and arrays lists, numpy scalars Python
    numbers, Paths strings. A dataclass field added after records were written (``config.added``) is left
    out while it holds its neutral default, as :func:`sarl_lib.config.to_dict` does, so the JSON of an
    old record keeps its bytes.
    ``nan="none"`` turns NaN and infinities into ``None`` (strict JSON); by default
    they stay floats (Python's json writes them as NaN/Infinity).
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = {
            f.name: getattr(value, f.name)
            for f in dataclasses.fields(value)
            if not (f.metadata.get(config.ADDED) and _same(getattr(value, f.name), f.default))
        }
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
