"""Independent trials of a learner configuration: parallel, seeded per trial, cached on disk.

:func:`run_trials` runs N trials of a :class:`~sarl_lib.learner.LearnerConfig`. Trial i runs with the seed
``seeding.trial_seed(master_seed, i)``, whatever worker runs it, so the numbers do not depend on the number
or kind of workers. Trials run with joblib (``n_jobs`` processes, default all cores; one BLAS thread each,
set with threadpoolctl inside the worker) or, given a scheduler address, on a dask cluster through joblib's
``"dask"`` backend.

Every finished trial is pickled to ``<cache_dir>/<key>.pkl`` (written to a temporary file, then
``os.replace``: a crash never leaves half a file), as soon as it arrives. The key is a SHA-256 of
everything that decides the result: the config dict (seed included), the expert, the trial function, and a
hash of the sources the trial runs (the trial function's module and the ``sarl_lib`` modules it imports,
transitively; see :func:`library_hash`) plus ``environment.lock``. A second run therefore recomputes nothing, an
interrupted one resumes with the finished trials kept, and restyling a figure re-runs no simulation.

Summary helpers (:func:`summarize`) give mean and standard deviation over trials with N - 1 in the
denominator, as MATLAB's ``std`` (facts §7.2).
"""
from __future__ import annotations

import ast
import contextlib
import inspect
import copy
import dataclasses
import hashlib
import json
import os
import pickle
import sys
import tempfile
import time
import uuid
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from sarl_lib import paths, seeding

#: Format of a cache entry; bump when the entry layout changes.
CACHE_FORMAT = 1


def _process_start_time() -> float:
    """When this process started (Linux: /proc), else when this module was imported; 2 s earlier to be safe."""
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
    """Those of ``names`` (files relative to sarl_lib) modified after ``since``: this process may run an
    older version of them than the one the cache key hashes."""
    lib = Path(lib or paths.LIB)
    return [n for n in names if (lib / n).exists() and (lib / n).stat().st_mtime > since]


class TrialError(RuntimeError):
    """A trial raised; the message names the experiment, the trial and its seed."""


# -- cache key ---------------------------------------------------------------------------------------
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
        prefix = node.module[len(lib_name) + 1:]
    else:
        return []
    return [prefix] + [f"{prefix}.{a.name}" if prefix else a.name for a in node.names]


def source_closure(entry: Path, lib: Path | None = None) -> list[Path]:
    """``entry`` and every module of ``lib`` (sarl_lib, subpackages included) it imports, transitively, read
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
    """SHA-256 over the sources a trial runs: ``entry`` (the trial function's module) and its transitive
    sarl_lib imports (:func:`source_closure`), sarl_lib's data files (the URDF) and ``environment.lock``.

    Modules the trial never imports (plotting, provenance, params, this one: tables and summaries) are left
    out, so editing them keeps the cache valid; the trial seeds, which this module derives, are in the key.
    """
    lib = Path(lib or paths.LIB).resolve()
    lock = Path(lock or paths.LOCK)
    files = source_closure(entry, lib)
    files += sorted(p for p in lib.rglob("*") if p.is_file() and p.suffix not in (".py", ".pyc")
                    and "__pycache__" not in p.parts)
    digest = hashlib.sha256()
    for path in files:
        name = path.relative_to(lib).as_posix() if path.is_relative_to(lib) else path.name
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(b"environment.lock\0" + (lock.read_bytes() if lock.exists() else b""))
    return digest.hexdigest()


def config_dict(obj: Any) -> Any:
    """JSON-able description of a config or an expert (``to_dict()`` if it has one, else its dataclass
    fields); ``None`` stays ``None``. Anything else cannot key the cache and raises ``TypeError``."""
    if obj is None:
        return None
    if hasattr(obj, "to_dict"):
        return _plain(obj.to_dict())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"__class__": f"{type(obj).__module__}.{type(obj).__qualname__}", **_plain(dataclasses.asdict(obj))}
    raise TypeError(f"cannot key the trial cache on a {type(obj).__name__}: give it a to_dict() or make it a dataclass")


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return {"__array__": value.tolist(), "dtype": str(value.dtype)}
    if isinstance(value, np.generic):
        return value.item()
    return value


def function_name(fn: Callable) -> str:
    """``module.qualname`` of a trial function (part of the key)."""
    return f"{fn.__module__}.{fn.__qualname__}"


def key_inputs(cfg: Any, expert: Any, trial_fn: Callable, lib_hash: str) -> dict[str, Any]:
    """Everything that decides one trial's result, as a JSON-able dict."""
    return {"format": CACHE_FORMAT, "config": config_dict(cfg), "seed": int(cfg.seed),
            "expert": config_dict(expert), "trial_fn": function_name(trial_fn), "library": lib_hash}


def trial_key(inputs: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of :func:`key_inputs`."""
    text = json.dumps(inputs, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


# -- cache files ---------------------------------------------------------------------------------------
def cache_path(key: str, cache_dir: Path | None = None) -> Path:
    return Path(cache_dir or paths.cache_dir()) / f"{key}.pkl"


def load_cached(key: str, inputs: dict[str, Any], cache_dir: Path | None = None) -> Any | None:
    """The cached result for ``key``, or None if absent; an unreadable entry warns and counts as absent."""
    path = cache_path(key, cache_dir)
    if not path.exists():
        return None
    try:
        with path.open("rb") as fh:
            entry = pickle.load(fh)
    except Exception as exc:  # a truncated or stale entry (e.g. a class that no longer exists)
        warnings.warn(f"ignoring unreadable trial cache entry {path.name}: {exc!r}", RuntimeWarning, stacklevel=2)
        return None
    if not isinstance(entry, dict) or entry.get("inputs") != inputs:
        warnings.warn(f"ignoring trial cache entry {path.name}: its inputs do not match", RuntimeWarning, stacklevel=2)
        return None
    return entry["result"]


def store(key: str, inputs: dict[str, Any], result: Any, cache_dir: Path | None = None) -> Path:
    """Pickle ``result`` under ``key`` atomically (temporary file in the same folder, then os.replace)."""
    folder = paths.ensure(Path(cache_dir or paths.cache_dir()))
    final = cache_path(key, folder)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{key[:16]}.", suffix=f".{uuid.uuid4().hex[:8]}.tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            pickle.dump({"inputs": inputs, "result": result}, fh, protocol=pickle.HIGHEST_PROTOCOL)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return final


# -- running ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Trials:
    """The trials of one experiment, in trial order.

    Attributes
    ----------
    name : experiment name (progress bar, messages).
    config : the base config's dict (the seed field is the base config's, not a trial's).
    master_seed : seed from which every trial seed is derived.
    seeds : per-trial seeds, ``seeding.trial_seed(master_seed, i)``.
    results : one result per trial (a :class:`~sarl_lib.learner.TrialResult` for the real learner).
    keys : the cache key of each trial.
    n_computed, n_cached : trials computed in this call / read from the cache.
    wall_time : seconds this call took.
    """

    name: str
    config: dict[str, Any]
    master_seed: int
    seeds: tuple[int, ...]
    results: tuple[Any, ...]
    keys: tuple[str, ...]
    n_computed: int
    n_cached: int
    wall_time: float

    def __len__(self) -> int:
        return len(self.results)

    def final_trajs(self) -> np.ndarray:
        """``(n_trials, 800, 2)`` final noiseless trajectories."""
        return np.stack([r.final_traj for r in self.results])

    def curves(self, measure: str = "true_return") -> np.ndarray:
        """``(n_trials, n_updates + 1)``: ``measure`` of each validation rollout (history entries)."""
        return np.array([[h[measure] for h in r.history] for r in self.results], dtype=float)

    def summary(self) -> dict[str, float]:
        return summarize(self.results)


def _run_one(trial_fn: Callable, cfg: Any, expert: Any, index: Any, name: str,
             sources: Sequence[str]) -> tuple[Any, Any, list[str]]:
    """Worker body: one trial with one BLAS thread. The expert is copied, so a stateful one (a replay)
    starts fresh in every trial even when joblib runs the trials in this process. Also returns which of
    the trial's ``sources`` changed after this worker process started (see :func:`stale_sources`)."""
    from threadpoolctl import threadpool_limits

    try:
        with threadpool_limits(limits=1):
            result = trial_fn(cfg, copy.deepcopy(expert))
    except Exception as exc:
        number = index[-1] if isinstance(index, tuple) else index
        raise TrialError(f"{name}: trial {number} (seed {cfg.seed}) failed: {type(exc).__name__}: {exc}") from exc
    return index, result, stale_sources(sources)


def _default_trial_fn() -> Callable:
    from sarl_lib.learner import run_trial

    return run_trial


@dataclass(frozen=True)
class Spec:
    """One experiment for :func:`run_many`: ``n_trials`` trials of ``cfg`` answered by ``expert``.

    Attributes
    ----------
    cfg : a frozen config dataclass with a ``seed`` field (a LearnerConfig); trial i runs with
        ``dataclasses.replace(cfg, seed=seeding.trial_seed(master_seed, i))``.
    expert : the expert answering queries (None for the PI^BB baseline, reward="true"); copied per trial.
    n_trials, master_seed : how many trials, and the seed every trial seed is derived from.
    name : experiment name (progress bar, messages, provenance).
    """

    cfg: Any
    expert: Any
    n_trials: int
    master_seed: int
    name: str = "trials"

    def __post_init__(self) -> None:
        if isinstance(self.n_trials, bool) or not isinstance(self.n_trials, int) or self.n_trials < 1:
            raise ValueError(f"n_trials must be an integer >= 1; got {self.n_trials!r}")


def run_trials(cfg: Any, expert: Any = None, *, n_trials: int, master_seed: int, name: str = "trials",
               n_jobs: int = -1, scheduler: str | None = None, cache: bool = True,
               cache_dir: Path | None = None, trial_fn: Callable | None = None,
               progress: bool = True) -> Trials:
    """Run (or read from the cache) ``n_trials`` independent trials of ``cfg``.

    Parameters
    ----------
    cfg : a frozen config dataclass with a ``seed`` field (a LearnerConfig); trial i runs with
        ``dataclasses.replace(cfg, seed=seeding.trial_seed(master_seed, i))``.
    expert : the expert answering queries (None for the PI^BB baseline, reward="true"); copied per trial.
    n_jobs : worker processes (-1 = all cores); ignored with ``scheduler``.
    scheduler : address of a dask scheduler ("tcp://host:8786"); trials then run on its workers.
    cache, cache_dir : keep/read finished trials (default ``paths.cache_dir()``).
    trial_fn : ``trial_fn(cfg, expert) -> result``, module level (picklable); default
        :func:`sarl_lib.learner.run_trial`.
    """
    return run_many([Spec(cfg, expert, n_trials, master_seed, name)], n_jobs=n_jobs, scheduler=scheduler,
                    cache=cache, cache_dir=cache_dir, trial_fn=trial_fn, progress=progress)[0]


def run_many(specs: Sequence[Spec], *, n_jobs: int = -1, scheduler: str | None = None, cache: bool = True,
             cache_dir: Path | None = None, trial_fn: Callable | None = None,
             progress: bool = True) -> list[Trials]:
    """:func:`run_trials` for several experiments at once, in one pool of workers.

    The uncached trials of all ``specs`` are submitted together, so a worker that finishes one experiment's
    last trial starts on the next experiment instead of idling until the slowest trial of the first is done.
    Each trial's seed, cache key and result are exactly those :func:`run_trials` gives it. Returns one
    :class:`Trials` per spec, in order; ``wall_time`` of each is the time until its last trial arrived.
    """
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or not (n_jobs == -1 or n_jobs >= 1):
        raise ValueError(f"n_jobs must be -1 (all cores) or >= 1; got {n_jobs!r}")
    specs = list(specs)
    start = time.perf_counter()
    trial_fn = trial_fn or _default_trial_fn()
    entry = Path(inspect.getsourcefile(trial_fn))
    lib = library_hash(entry)
    sources = [p.relative_to(paths.LIB.resolve()).as_posix() for p in source_closure(entry)
               if p.is_relative_to(paths.LIB.resolve())]
    seeds = [tuple(seeding.trial_seed(s.master_seed, i) for i in range(s.n_trials)) for s in specs]
    cfgs = [[dataclasses.replace(s.cfg, seed=x) for x in xs] for s, xs in zip(specs, seeds)]
    inputs = [[key_inputs(c, s.expert, trial_fn, lib) for c in cs] for s, cs in zip(specs, cfgs)]
    keys = [tuple(trial_key(x) for x in xs) for xs in inputs]
    results: list[list[Any]] = [[load_cached(k, x, cache_dir) if cache else None for k, x in zip(ks, xs)]
                                for ks, xs in zip(keys, inputs)]
    loaded = time.perf_counter()
    todo = [(e, i) for e, rs in enumerate(results) for i, r in enumerate(rs) if r is None]
    n_cached = [s.n_trials - sum(1 for e, _ in todo if e == j) for j, s in enumerate(specs)]
    bars = [_progress(s.name, s.n_trials, n_cached[j], progress, position=j) for j, s in enumerate(specs)]
    finished = [loaded if n_cached[j] == s.n_trials else None for j, s in enumerate(specs)]
    remaining = [s.n_trials - n_cached[j] for j, s in enumerate(specs)]
    uncached: dict[tuple[int, int], list[str]] = {}
    jobs = [(cfgs[e][i], specs[e].expert, (e, i), specs[e].name) for e, i in todo]
    try:
        for (e, i), result, stale in _execute(jobs, trial_fn, n_jobs, scheduler, sources):
            if cache and not stale and library_hash(entry) == lib:
                store(keys[e][i], inputs[e][i], result, cache_dir)
            elif cache:  # the code that ran may not be the code the key hashes
                uncached[(e, i)] = stale or ["sources edited during the run"]
            results[e][i] = result
            bars[e].update(1)
            remaining[e] -= 1
            if remaining[e] == 0:
                finished[e] = time.perf_counter()
    finally:
        for bar in bars:
            bar.close()
        for j, spec in enumerate(specs):
            bad = sorted(i for e, i in uncached if e == j)
            if bad:
                changed = sorted(set().union(*(uncached[(j, i)] for i in bad)))
                warnings.warn(f"{spec.name}: trials {bad} not cached: the library changed after the process "
                              f"running them started ({', '.join(changed)}); restart the kernel to cache them",
                              RuntimeWarning, stacklevel=3)
    now = time.perf_counter()
    return [Trials(name=s.name, config=config_dict(s.cfg), master_seed=int(s.master_seed), seeds=seeds[j],
                   results=tuple(results[j]), keys=keys[j], n_computed=s.n_trials - n_cached[j],
                   n_cached=n_cached[j], wall_time=(finished[j] or now) - start)
            for j, s in enumerate(specs)]


def _progress(name: str, total: int, done: int, enabled: bool, position: int = 0):
    from tqdm import tqdm

    return tqdm(total=total, initial=done, desc=name, unit="trial", disable=not enabled, position=position,
                file=sys.stderr, mininterval=1.0, dynamic_ncols=False, ncols=80)


def _execute(jobs: Sequence[tuple], trial_fn, n_jobs, scheduler, sources):
    """Yield ``(tag, result, stale sources)`` as the ``jobs`` (``(cfg, expert, tag, name)``) finish; in this
    process when one worker suffices."""
    if not jobs:
        return
    if scheduler is None and (n_jobs == 1 or len(jobs) == 1):
        for cfg, expert, tag, name in jobs:
            yield _run_one(trial_fn, cfg, expert, tag, name, sources)
        return
    import joblib

    calls = (joblib.delayed(_run_one)(trial_fn, cfg, expert, tag, name, sources) for cfg, expert, tag, name in jobs)
    with _backend(scheduler):
        workers = None if scheduler else min(n_jobs if n_jobs > 0 else (os.cpu_count() or 1), len(jobs))
        parallel = joblib.Parallel(n_jobs=workers if workers else -1, return_as="generator_unordered")
        yield from parallel(calls)


@contextlib.contextmanager
def _backend(scheduler: str | None):
    import joblib

    if scheduler is None:
        with joblib.parallel_config(backend="loky"):
            yield
        return
    from dask.distributed import Client

    with Client(scheduler) as client, joblib.parallel_config(backend="dask", wait_for_workers_timeout=60):
        yield client


# -- summaries -----------------------------------------------------------------------------------------
def mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard deviation with N - 1 (MATLAB ``std``); the std of one value is NaN."""
    arr = np.asarray(values, dtype=float)
    return float(arr.mean()), float(arr.std(ddof=1)) if arr.size > 1 else float("nan")


def summarize(results: Sequence[Any]) -> dict[str, float]:
    """Mean ± std (N - 1) over trials of the measures of thesis Tables 6-2 to 6-7: viapoint distance [m],
    viaplane SSE [m^2], number of expert queries (initial ones included, as the thesis counts them)."""
    out: dict[str, float] = {"n_trials": len(results)}
    for measure in ("viapoint_distance", "viaplane_sse", "n_queries"):
        out[f"{measure}_mean"], out[f"{measure}_std"] = mean_std([getattr(r, measure) for r in results])
    return out


def path_length(traj: np.ndarray) -> float:
    """Length [m] of the polyline through the samples of ``traj (n, 2)``."""
    return float(np.linalg.norm(np.diff(np.asarray(traj, float), axis=0), axis=1).sum())


def shortest_via_length(start: Sequence[float], via: Sequence[float], goal: Sequence[float]) -> float:
    """Length [m] of the straight path start -> viapoint -> goal: the shortest path that meets the task."""
    s, v, g = (np.asarray(p, float) for p in (start, via, goal))
    return float(np.linalg.norm(v - s) + np.linalg.norm(g - v))


# -- configurations --------------------------------------------------------------------------------------
def baseline_config(task: str, *, n_updates: int, w_point: float = 1.0, w_plane: float = 1.0) -> Any:
    """The PI^BB baseline (reward="true", no queries) on the hand-coded return of ``task``.

    The other settings are the library defaults (Table 6-1 for PI^BB, facts §1, §3 for arm and DMP).
    """
    from sarl_lib.learner import LearnerConfig
    from sarl_lib.pibb import PIBBConfig
    from sarl_lib.tasks import TaskConfig

    return LearnerConfig(task=TaskConfig(task=task, w_point=w_point, w_plane=w_plane), reward="true",
                         pibb=PIBBConfig(n_updates=n_updates))


# -- per-trial measures (chapter 6) --------------------------------------------------------------------------
#: Measures of :func:`trial_measures` that :func:`measures_summary` averages.
MEASURES = ("viapoint_distance", "viaplane_sse", "viaplane_sse_summary", "n_queries", "n_initial_queries",
            "n_active_queries", "n_rollouts", "initial_viapoint_distance")


def trial_measures(result: Any) -> dict[str, Any]:
    """The chapter-6 measures of one :class:`~sarl_lib.learner.TrialResult` as plain JSON types.

    ``viaplane_sse`` sums samples 601..800 (the expert's), ``viaplane_sse_summary`` 600..800 (the original's
    summary, which the thesis's tables report, facts §7.2); ``n_queries`` includes the initial ones;
    ``active_by_segment`` counts the queries after D_0 per segment (multi GP; None for whole trajectories);
    ``initial_viapoint_distance`` is that of the first validation rollout (theta = 0).
    """
    active = [q for q in result.queries if q["iteration"] > 0]
    segmented = any(q["segment"] is not None for q in result.queries)
    first, last = result.history[0], result.history[-1]
    return {
        "seed": int(result.config["seed"]),
        "viapoint_distance": float(result.viapoint_distance),
        "viaplane_sse": float(result.viaplane_sse),
        "viaplane_sse_summary": viaplane_sse_summary(result.final_traj),
        "n_queries": int(result.n_queries),
        "n_initial_queries": int(result.n_initial_queries),
        "n_active_queries": len(active),
        "active_by_segment": [sum(q["segment"] == s for q in active) for s in range(4)] if segmented else None,
        "n_rollouts": int(result.n_rollouts),
        "initial_viapoint_distance": float(first["viapoint_distance"]),
        "final_true_return": float(last["true_return"]),
        "final_model_return": float(last["model_return"]) if "model_return" in last else None,
        "final_p300": [float(v) for v in result.final_traj[299]],
    }


def measures_summary(measures: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Mean and std (N - 1; NaN for one trial) over trials of each of :data:`MEASURES`, and ``n_trials``."""
    out: dict[str, float] = {"n_trials": len(measures)}
    for key in MEASURES:
        out[f"{key}_mean"], out[f"{key}_std"] = mean_std([m[key] for m in measures])
    return out


def noiseless_rating(expert: Any, traj: np.ndarray, segment: int | None = None) -> float:
    """The rating ``expert`` (a computer expert or the simulated rater) gives ``traj (800, 2)`` -- whole, or
    only ``segment`` -- without its rating noise: the "expert return" of a validation rollout (thesis
    6-3-2 compares the model's return with it)."""
    from types import SimpleNamespace

    quiet = dataclasses.replace(expert, cfg=dataclasses.replace(expert.cfg, sigma=0.0))
    return float(quiet.rate(SimpleNamespace(segment=segment, traj=traj), rng=np.random.default_rng(0)))


def recorded_sessions(protocol: str, cfg: Any, ratings_dir: Path | None = None) -> tuple[list[Path], list[str]]:
    """The finished rating sessions under ``ratings/`` of manual ``protocol`` whose learner config equals
    ``cfg`` apart from the seed, and a note for each session of that protocol that was left out (unfinished,
    other settings, unreadable, a duplicate): :func:`sarl_lib.rating.catalogue.finished_sessions`."""
    from sarl_lib.rating import catalogue

    found, notes = catalogue.finished_sessions(protocol, cfg, ratings_dir)
    return [e.path for e in found], notes


# -- tables ----------------------------------------------------------------------------------------------
def viaplane_sse_summary(traj: np.ndarray) -> float:
    """The original's *summary* viaplane error, sum over samples 600..800 (201 samples) of (x - 0.5)^2 [m^2]
    (facts §7.2, §9.5 item 13); the expert and :func:`sarl_lib.tasks.viaplane_sse` use 601..800."""
    from sarl_lib import tasks

    first, last = tasks.PLANE_SAMPLES
    x = np.asarray(traj, float)[..., first - 2: last, 0]
    return float(np.sum((x - tasks.PLANE_X) ** 2))


def table_6_1(pibb_cfg: Any, thesis: dict[str, Any]) -> "pd.DataFrame":
    """Thesis Table 6-1 as used: every field of ``pibb_cfg`` (a PIBBConfig) beside the thesis's value
    (``thesis_values.yaml`` table-6-1; "-" where the table has no row)."""
    import pandas as pd

    rows = thesis["rows"]
    out = []
    for field, value in dataclasses.asdict(pibb_cfg).items():
        row = rows.get(field, {})
        out.append({"parameter": field, "measure": row.get("measure", ""), "this run": value,
                    "thesis (Table 6-1)": row.get("value", "-"), "unit": row.get("unit", "-"),
                    "note": row.get("note", "")})
    missing = sorted(set(rows) - {r["parameter"] for r in out})
    if missing:
        raise ValueError(f"Table 6-1 rows {missing} name no field of {type(pibb_cfg).__name__}")
    return pd.DataFrame(out)


#: Rows of the results tables: (measure, unit, key in :func:`extended_summary`, key in the thesis's column of
#: ``thesis_values.yaml``). The thesis's viaplane SSE is the original summary's sum over samples 600..800
#: (facts §7.2), so it sits on that row, not on the expert's 601..800 one.
RESULT_ROWS = (
    ("Average distance viapoint", "m", "viapoint_distance_mean", "viapoint_distance_mean"),
    ("Standard deviation distance viapoint", "m", "viapoint_distance_std", "viapoint_distance_std"),
    ("Average SSE viaplane (samples 601-800, the expert's)", "m^2", "viaplane_sse_mean", None),
    ("Standard deviation SSE viaplane (samples 601-800)", "m^2", "viaplane_sse_std", None),
    ("Average SSE viaplane (samples 600-800, the original's summary)", "m^2", "viaplane_sse_summary_mean",
     "viaplane_sse_mean"),
    ("Standard deviation SSE viaplane (samples 600-800)", "m^2", "viaplane_sse_summary_std", "viaplane_sse_std"),
    ("Initial number expert queries", "-", "n_initial_queries", "n_initial_queries"),
    ("Average number expert queries", "-", "n_queries_mean", "n_queries_mean"),
    ("Standard deviation number expert queries", "-", "n_queries_std", "n_queries_std"),
    ("Rollouts per trial", "-", "n_rollouts", None),
    ("Trials", "-", "n_trials", None),
)


def extended_summary(trials: Trials) -> dict[str, float]:
    """:func:`summarize` plus the original's 600..800 viaplane SSE, the initial queries and the rollouts per
    trial (NaN where they differ between trials)."""
    out = trials.summary()
    out["viaplane_sse_summary_mean"], out["viaplane_sse_summary_std"] = mean_std(
        [viaplane_sse_summary(r.final_traj) for r in trials.results])
    for key in ("n_initial_queries", "n_rollouts"):
        values = {int(getattr(r, key)) for r in trials.results}
        out[key] = values.pop() if len(values) == 1 else float("nan")
    return out


def comparison_table(columns: Sequence[tuple[str, dict[str, float], str, dict[str, Any]]]) -> "pd.DataFrame":
    """A results table: for each ``(label, summary, thesis_label, thesis_column)`` a "this run" column and
    the thesis's column beside it (empty where the thesis gives no number); rows :data:`RESULT_ROWS`."""
    import pandas as pd

    data: dict[str, list] = {"measure": [r[0] for r in RESULT_ROWS], "unit": [r[1] for r in RESULT_ROWS]}
    for label, summary, thesis_label, thesis in columns:
        data[label] = [summary.get(ours, float("nan")) for _, _, ours, _ in RESULT_ROWS]
        data[thesis_label] = [thesis.get(theirs, float("nan")) if theirs else float("nan")
                              for _, _, _, theirs in RESULT_ROWS]
    return pd.DataFrame(data)


def format_number(value: Any, digits: int = 3) -> str:
    """``value`` for a Markdown table: floats with ``digits`` significant digits, NaN as an empty cell."""
    if isinstance(value, (bool, np.bool_)):
        return str(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        if not np.isfinite(value):
            return ""
        if value == int(value) and abs(value) < 1e6:
            return str(int(value))
        return f"{value:#.{digits}g}" if 1e-2 <= abs(value) < 1e4 else f"{value:.{digits - 1}e}"
    return str(value)


def markdown_table(df: "pd.DataFrame", digits: int = 3) -> str:
    """GitHub-flavoured Markdown of ``df`` (no extra dependency)."""
    header = "| " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    body = ["| " + " | ".join(format_number(v, digits).replace("|", "\\|") for v in row) + " |"
            for row in df.itertuples(index=False)]
    return "\n".join([header, rule, *body]) + "\n"


def save_table(df: "pd.DataFrame", name: str, *, folder: Path | None = None, caption: str = "",
               digits: int = 3, markdown: "pd.DataFrame | None" = None) -> list[Path]:
    """Write ``df`` as ``<folder>/<name>.csv`` (full precision) and ``<name>.md`` (``digits`` significant
    digits, ``caption`` above); folder defaults to ``report/tables``. Atomic: temporary file, then rename.

    ``markdown`` (same shape as ``df``, e.g. with marked cells as text) replaces ``df`` in the ``.md`` only."""
    folder = paths.ensure(Path(folder or paths.tables_dir()))
    texts = {"csv": df.to_csv(index=False),
             "md": (f"{caption}\n\n" if caption else "") + markdown_table(df if markdown is None else markdown, digits)}
    written = []
    for suffix, text in texts.items():
        final = folder / f"{name}.{suffix}"
        tmp = folder / f".{name}.{suffix}.{os.getpid()}.tmp"
        tmp.write_text(text)
        os.replace(tmp, final)
        written.append(final)
    return written


def band_excursion(traj: np.ndarray, low: float, high: float, *, upto: int, coordinate: int = 1) -> float:
    """Largest distance [m] by which ``traj[:upto, coordinate]`` leaves the interval [low, high] (0 if it
    stays inside). With the start and viapoint heights as the interval and ``upto`` the viapoint sample,
    it measures how far a path detours vertically on its way to the viapoint (Fig. 1-1)."""
    y = np.asarray(traj, float)[:upto, coordinate]
    lo, hi = min(low, high), max(low, high)
    return float(max(0.0, (lo - y).max(), (y - hi).max()))
