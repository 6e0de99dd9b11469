"""The trial cache: the key (everything that decides a trial's result) and the entries on disk.

The key of a trial is a SHA-256 of :func:`key_inputs`: the config dict (seed included), the expert, the
trial function's name, and a hash of the sources the trial runs (the trial function's module and the
``sarl_lib`` modules it imports, transitively; :func:`library_hash`) plus ``environment.lock``. A second run
therefore recomputes nothing, an interrupted one resumes with the finished trials kept, and restyling a
figure re-runs no simulation.

An entry is one file ``<cache_dir>/<key>.trial``, written with :func:`sarl_lib.files.atomic_write` (a crash
leaves the old entry or the new one, never a part)::

    SARL-TRIAL <format> <sha256 of the payload>\\n
    <payload: one line of JSON {"inputs", "result", "arrays": [npy byte lengths]}>\\n<the .npy blobs>

Reading runs no code from the file: the JSON is parsed, the checksum compared, the arrays read with
``allow_pickle=False`` and the result rebuilt by :mod:`sarl_lib.runs.codec`. A missing entry is absent; an
entry that is truncated, edited (checksum), of another format, for other inputs, or holds anything the codec
does not write is reported by name (a ``RuntimeWarning``) and counts as absent, so the trial is recomputed
and the entry replaced. Files of any other name (e.g. a pickle) are never opened.
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import json
import os
import time
import warnings
from pathlib import Path
from typing import Any, Callable, Sequence

from sarl_lib import config, files, paths
from sarl_lib.runs import codec

#: Format of a cache entry; bump when the entry layout changes (it is part of the key).
CACHE_FORMAT = 2
#: The first bytes of every entry.
MAGIC = b"SARL-TRIAL"
#: File name suffix of an entry.
SUFFIX = ".trial"


class CacheEntryError(ValueError):
    """A cache entry cannot be used; the message says why."""


def _process_start_time() -> float:
    """When this process started, 2 s early to be safe.

    When this process started (Linux: /proc), else when this module was imported; 2 s earlier to be
    safe."""
    fallback = time.time()
    try:
        with open("/proc/self/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        with open("/proc/stat") as fh:
            boot = next(int(line.split()[1]) for line in fh if line.startswith("btime"))
        return boot + int(fields[19]) / os.sysconf("SC_CLK_TCK") - 2.0
    except (OSError, ValueError, IndexError, StopIteration):
        return fallback - 2.0


#: Start of this process: a library file modified later may differ from the code this process imported.
PROCESS_STARTED = _process_start_time()


def stale_sources(names: Sequence[str], since: float = PROCESS_STARTED, lib: Path | None = None) -> list[str]:
    """The sources modified after this process started.

    Those of ``names`` (files relative to sarl_lib) modified after ``since``: this process may run an
    older version of them than the one the cache key hashes."""
    lib = Path(lib or paths.LIB)
    return [n for n in names if (lib / n).exists() and (lib / n).stat().st_mtime > since]


# -- the key -------------------------------------------------------------------------------------------
def _module_file(lib: Path, dotted: str) -> Path | None:
    """The source file of ``dotted`` (a module path inside ``lib``, e.g. ``"sim.arm"``), or None."""
    base = lib.joinpath(*dotted.split(".")) if dotted else lib
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imported_modules(node: ast.AST, package: list[str], lib_name: str) -> list[str]:
    """Module paths inside the library (dotted, relative to it) that one import statement names."""
    if isinstance(node, ast.Import):
        return [a.name.split(".", 1)[1] for a in node.names if a.name.startswith(f"{lib_name}.")]
    if not isinstance(node, ast.ImportFrom):
        return []
    if node.level:
        base = package[: len(package) - node.level + 1] if node.level <= len(package) else None
        if base is None:
            return []
        prefix = ".".join(base[1:] + ([node.module] if node.module else []))
    elif node.module == lib_name or (node.module or "").startswith(f"{lib_name}."):
        prefix = node.module[len(lib_name) + 1 :]
    else:
        return []
    return [prefix] + [f"{prefix}.{a.name}" if prefix else a.name for a in node.names]


def source_closure(entry: Path, lib: Path | None = None) -> list[Path]:
    """A module and the sarl_lib modules it imports, transitively.

    ``entry`` and every module of ``lib`` (sarl_lib, subpackages included) it imports, transitively, read
    from the sources' import statements (relative or absolute, at any depth, lazy ones included)."""
    lib = Path(lib or paths.LIB).resolve()
    seen: dict[Path, None] = {}
    todo = [Path(entry).resolve()]
    while todo:
        path = todo.pop()
        if path in seen or not path.exists():
            continue
        seen[path] = None
        rel = path.relative_to(lib).with_suffix("").parts if path.is_relative_to(lib) else ()
        package = [lib.name, *rel[:-1]]  # the package the file is in (an __init__ is in its own)
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            for dotted in _imported_modules(node, package, lib.name):
                found = _module_file(lib, dotted)
                if found is not None:
                    todo.append(found.resolve())
    return sorted(seen)


def library_hash(entry: Path, lib: Path | None = None, lock: Path | None = None) -> str:
    """SHA-256 over the sources and data a trial runs.

    SHA-256 over the sources a trial runs: ``entry`` (the trial function's module) and its transitive
    sarl_lib imports (:func:`source_closure`), sarl_lib's data files (the URDF) and ``environment.lock``.

    Modules the trial never imports (figures, the report, the runs package: provenance, params, measures)
    are left out, so editing them keeps the cache valid; the trial seeds are in the key.
    """
    lib = Path(lib or paths.LIB).resolve()
    lock = Path(lock or paths.LOCK)
    found = source_closure(entry, lib)
    found += sorted(
        p
        for p in lib.rglob("*")
        if p.is_file() and p.suffix not in (".py", ".pyc") and "__pycache__" not in p.parts
    )
    digest = hashlib.sha256()
    for path in found:
        name = path.relative_to(lib).as_posix() if path.is_relative_to(lib) else path.name
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(b"environment.lock\0" + (lock.read_bytes() if lock.exists() else b""))
    return digest.hexdigest()


def config_dict(obj: Any) -> Any:
    """JSON-able description of a config or an expert.

    JSON-able description of a config or an expert (``to_dict()`` if it has one, else its dataclass
    fields, nested ones included, by :func:`sarl_lib.config.to_dict`: an option added later is left out
    while it has its neutral default, so it keys no cache entry anew); ``None`` stays ``None``. Anything
    else cannot key the cache and raises ``TypeError``."""
    if obj is None:
        return None
    if hasattr(obj, "to_dict"):
        return files.plain(obj.to_dict())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {
            "__class__": f"{type(obj).__module__}.{type(obj).__qualname__}",
            **files.plain(config.to_dict(obj)),
        }
    raise TypeError(
        f"cannot key the trial cache on a {type(obj).__name__}: give it a to_dict() or make it a dataclass"
    )


def function_name(fn: Callable) -> str:
    """``module.qualname`` of a trial function (part of the key)."""
    return f"{fn.__module__}.{fn.__qualname__}"


def key_inputs(cfg: Any, expert: Any, trial_fn: Callable, lib_hash: str) -> dict[str, Any]:
    """Everything that decides one trial's result, as a JSON-able dict."""
    return {
        "format": CACHE_FORMAT,
        "config": config_dict(cfg),
        "seed": int(cfg.seed),
        "expert": config_dict(expert),
        "trial_fn": function_name(trial_fn),
        "library": lib_hash,
    }


def _canonical(inputs: dict[str, Any]) -> str:
    return json.dumps(inputs, sort_keys=True, separators=(",", ":"), allow_nan=True)


def trial_key(inputs: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of :func:`key_inputs`."""
    return hashlib.sha256(_canonical(inputs).encode()).hexdigest()


# -- the entries ---------------------------------------------------------------------------------------
def cache_path(key: str, cache_dir: Path | None = None) -> Path:
    return Path(cache_dir or paths.cache_dir()) / f"{key}{SUFFIX}"


def entry_bytes(inputs: dict[str, Any], result: Any) -> bytes:
    """The bytes of the entry holding ``result`` for ``inputs`` (see the module docstring)."""
    tree, arrays = codec.encode(result)
    blobs = [codec.array_bytes(a) for a in arrays]
    head = json.dumps(
        {"inputs": inputs, "result": tree, "arrays": [len(b) for b in blobs]},
        separators=(",", ":"),
        allow_nan=True,
    ).encode()  # key order kept: it is the result's
    payload = head + b"\n" + b"".join(blobs)
    return b"%s %d %s\n" % (MAGIC, CACHE_FORMAT, hashlib.sha256(payload).hexdigest().encode()) + payload


def parse_entry(raw: bytes, inputs: dict[str, Any] | None = None, modules: Sequence[str] = ()) -> Any:
    """The result stored in entry bytes ``raw``; :class:`CacheEntryError` saying why it cannot be used."""
    line, sep, payload = raw.partition(b"\n")
    parts = line.split(b" ")
    if not sep or len(parts) != 3 or parts[0] != MAGIC:
        raise CacheEntryError("not a trial cache entry (bad header)")
    if parts[1] != str(CACHE_FORMAT).encode():
        raise CacheEntryError(f"entry format {parts[1][:20]!r}, expected {CACHE_FORMAT}")
    if hashlib.sha256(payload).hexdigest().encode() != parts[2]:
        raise CacheEntryError("checksum mismatch (the file was truncated or edited)")
    head, sep, rest = payload.partition(b"\n")
    try:
        meta = json.loads(head)
        sizes = meta["arrays"]
        if not sep or sum(sizes) != len(rest):
            raise CacheEntryError("array sizes do not match the file")
        if inputs is not None and _canonical(meta["inputs"]) != _canonical(inputs):
            raise CacheEntryError("its inputs do not match the key")
        offsets = [sum(sizes[:i]) for i in range(len(sizes))]
        arrays = [codec.read_array(rest[o : o + n]) for o, n in zip(offsets, sizes)]
        return codec.decode(meta["result"], arrays, modules)
    except CacheEntryError:
        raise
    except (ValueError, KeyError, TypeError, AttributeError, ImportError) as exc:
        raise CacheEntryError(f"unreadable content ({type(exc).__name__}: {exc})") from None


def load_cached(key: str, inputs: dict[str, Any], cache_dir: Path | None = None) -> Any | None:
    """The cached result for ``key``, or None.

    The cached result for ``key``, or None if absent; an unusable entry is reported by name (a
    ``RuntimeWarning``) and counts as absent, so the trial is recomputed and the entry replaced."""
    path = cache_path(key, cache_dir)
    if not path.is_file():
        return None
    module = str(inputs.get("trial_fn", "")).rpartition(".")[0]
    try:
        return parse_entry(path.read_bytes(), inputs, modules=(module,) if module else ())
    except (CacheEntryError, OSError) as exc:
        warnings.warn(
            f"trial cache entry {path.name} is unusable: {exc}; recomputing that trial",
            RuntimeWarning,
            stacklevel=2,
        )
        return None


def store(key: str, inputs: dict[str, Any], result: Any, cache_dir: Path | None = None) -> Path:
    """Write the entry for ``key`` atomically and durably (:func:`sarl_lib.files.atomic_write`)."""
    return files.atomic_write(cache_path(key, cache_dir), entry_bytes(inputs, result))
