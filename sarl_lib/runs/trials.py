"""Independent trials of a learner configuration: parallel, seeded per trial, cached on disk.

:func:`run_trials` runs N trials of a :class:`~sarl_lib.learner.LearnerConfig`. Trial i runs with the seed
``seeding.trial_seed(master_seed, i)``, whatever worker runs it, so the numbers do not depend on the number
or kind of workers. Trials run with joblib (``n_jobs`` processes, default all cores; one BLAS thread each)
or, given a scheduler address, on a dask cluster through joblib's ``"dask"`` backend
(:mod:`sarl_lib.runs.parallel`).

Every finished trial is stored in the trial cache as soon as it arrives (:mod:`sarl_lib.runs.cache`: the
key, and entries that run no code when read and are checked on every read), so a second run recomputes
nothing and an interrupted one resumes with the finished trials kept.

Progress: a tqdm bar per experiment on stderr, or, when ``$SARL_PROGRESS_FILE`` names a file (the notebook
executor, :mod:`sarl_lib.runs.execute`, sets it for its kernels), one JSON line per finished trial appended
to that file instead (``{"name", "done", "total"}``), so executed notebooks hold no progress bars.

Their measures: :mod:`sarl_lib.runs.measures`; their tables: :mod:`sarl_lib.report.tables`.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from sarl_lib import paths, seeding
from sarl_lib.learner import LearnerConfig, run_trial
from sarl_lib.pibb import PIBBConfig
from sarl_lib.runs import cache, parallel
from sarl_lib.runs.measures import summarize
from sarl_lib.tasks import TaskConfig

#: Environment variable naming the file progress events go to instead of a tqdm bar.
PROGRESS_ENV = "SARL_PROGRESS_FILE"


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
        return np.array([[getattr(h, measure) for h in r.history] for r in self.results], dtype=float)

    def summary(self) -> dict[str, float]:
        return summarize(self.results)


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


def run_trials(
    cfg: Any,
    expert: Any = None,
    *,
    n_trials: int,
    master_seed: int,
    name: str = "trials",
    n_jobs: int = -1,
    scheduler: str | None = None,
    cache: bool = True,
    cache_dir: Path | None = None,
    trial_fn: Callable | None = None,
    progress: bool = True,
) -> Trials:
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
    return run_many(
        [Spec(cfg, expert, n_trials, master_seed, name)],
        n_jobs=n_jobs,
        scheduler=scheduler,
        cache=cache,
        cache_dir=cache_dir,
        trial_fn=trial_fn,
        progress=progress,
    )[0]


def run_many(
    specs: Sequence[Spec],
    *,
    n_jobs: int = -1,
    scheduler: str | None = None,
    cache: bool = True,
    cache_dir: Path | None = None,
    trial_fn: Callable | None = None,
    progress: bool = True,
) -> list[Trials]:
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
    plan = _Plan.make(specs, trial_fn or run_trial, cache_dir if cache else None, use_cache=cache)
    loaded = time.perf_counter()
    n_cached = [s.n_trials - sum(1 for e, _ in plan.todo if e == j) for j, s in enumerate(specs)]
    finished = [loaded if n_cached[j] == s.n_trials else None for j, s in enumerate(specs)]
    remaining = [s.n_trials - n_cached[j] for j, s in enumerate(specs)]
    meter = _Progress(specs, n_cached, progress)
    uncached: dict[tuple[int, int], list[str]] = {}
    try:
        for (e, i), result, stale in parallel.execute(
            plan.jobs(), plan.trial_fn, n_jobs, scheduler, plan.sources
        ):
            if cache and (stale or not plan.keep(e, i, result, cache_dir)):
                uncached[(e, i)] = stale or ["sources edited during the run"]
            plan.results[e][i] = result
            meter.update(e)
            remaining[e] -= 1
            if remaining[e] == 0:
                finished[e] = time.perf_counter()
    finally:
        meter.close()
        _warn_uncached(specs, uncached)
    now = time.perf_counter()
    return [plan.outcome(j, n_cached[j], (finished[j] or now) - start) for j in range(len(specs))]


def run_named(
    specs: Sequence[Spec],
    *,
    trial_fns: Sequence[Callable | None] | None = None,
    n_jobs: int = -1,
    scheduler: str | None = None,
    **options: Any,
) -> dict[str, Trials]:
    """Every spec's trials by :attr:`Spec.name`, the chapters' variants: one :func:`run_many` (one pool of
    workers) per trial function of ``trial_fns`` (one per spec, None: :func:`~sarl_lib.learner.run_trial`;
    default all None), in the order the functions first appear; the dict in that order (grouped by
    function, then as given). Names must differ; ``options`` go to :func:`run_many` (``cache_dir``,
    ``progress``)."""
    fns = [None] * len(specs) if trial_fns is None else list(trial_fns)
    if len(fns) != len(specs):
        raise ValueError(f"one trial function per spec: {len(fns)} for {len(specs)} specs")
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise ValueError(
            f"spec names must differ; repeated: {sorted({n for n in names if names.count(n) > 1})}"
        )
    out: dict[str, Trials] = {}
    for fn in dict.fromkeys(fns):
        group = [s for s, f in zip(specs, fns) if f is fn]
        out.update(
            {t.name: t for t in run_many(group, n_jobs=n_jobs, scheduler=scheduler, trial_fn=fn, **options)}
        )
    return out


@dataclass
class _Plan:
    """Seeds, configs, cache keys and cached results of the trials of ``specs``; ``todo``: those to run."""

    specs: list[Spec]
    trial_fn: Callable
    entry: Path
    lib: str
    sources: list[str]
    seeds: list[tuple[int, ...]]
    cfgs: list[list[Any]]
    inputs: list[list[dict[str, Any]]]
    keys: list[tuple[str, ...]]
    results: list[list[Any]]

    @staticmethod
    def make(specs: list[Spec], trial_fn: Callable, cache_dir: Path | None, *, use_cache: bool) -> "_Plan":
        entry = Path(inspect.getsourcefile(trial_fn))
        lib = cache.library_hash(entry)
        root = paths.LIB.resolve()
        sources = [
            p.relative_to(root).as_posix() for p in cache.source_closure(entry) if p.is_relative_to(root)
        ]
        seeds = [tuple(seeding.trial_seed(s.master_seed, i) for i in range(s.n_trials)) for s in specs]
        cfgs = [[dataclasses.replace(s.cfg, seed=x) for x in xs] for s, xs in zip(specs, seeds)]
        inputs = [[cache.key_inputs(c, s.expert, trial_fn, lib) for c in cs] for s, cs in zip(specs, cfgs)]
        keys = [tuple(cache.trial_key(x) for x in xs) for xs in inputs]
        results = [
            [cache.load_cached(k, x, cache_dir) if use_cache else None for k, x in zip(ks, xs)]
            for ks, xs in zip(keys, inputs)
        ]
        return _Plan(specs, trial_fn, entry, lib, sources, seeds, cfgs, inputs, keys, results)

    @property
    def todo(self) -> list[tuple[int, int]]:
        return [(e, i) for e, rs in enumerate(self.results) for i, r in enumerate(rs) if r is None]

    def jobs(self) -> list[tuple]:
        return [(self.cfgs[e][i], self.specs[e].expert, (e, i), self.specs[e].name) for e, i in self.todo]

    def keep(self, e: int, i: int, result: Any, cache_dir: Path | None) -> bool:
        """Store one finished trial in the cache, if still valid.

        Store trial i of spec e, unless the library is no longer the one its key hashes (False)."""
        if cache.library_hash(self.entry) != self.lib:  # the code that ran may not be the code hashed
            return False
        cache.store(self.keys[e][i], self.inputs[e][i], result, cache_dir)
        return True

    def outcome(self, j: int, n_cached: int, wall_time: float) -> Trials:
        """The :class:`Trials` of spec j, ``n_cached`` of them read from the cache."""
        s = self.specs[j]
        return Trials(
            name=s.name,
            config=cache.config_dict(s.cfg),
            master_seed=int(s.master_seed),
            seeds=self.seeds[j],
            results=tuple(self.results[j]),
            keys=self.keys[j],
            n_computed=s.n_trials - n_cached,
            n_cached=n_cached,
            wall_time=wall_time,
        )


def _warn_uncached(specs: Sequence[Spec], uncached: dict[tuple[int, int], list[str]]) -> None:
    for j, spec in enumerate(specs):
        bad = sorted(i for e, i in uncached if e == j)
        if bad:
            changed = sorted(set().union(*(uncached[(j, i)] for i in bad)))
            warnings.warn(
                f"{spec.name}: trials {bad} not cached: the library changed after the process "
                f"running them started ({', '.join(changed)}); restart the kernel to cache them",
                RuntimeWarning,
                stacklevel=4,
            )


class _Progress:
    """One tqdm bar per spec, or JSON lines to ``$SARL_PROGRESS_FILE`` when it is set (module docstring)."""

    def __init__(self, specs: Sequence[Spec], done: Sequence[int], enabled: bool):
        self.names = [s.name for s in specs]
        self.totals = [s.n_trials for s in specs]
        self.done = list(done)
        self.file = os.environ.get(PROGRESS_ENV) if enabled else None
        self.bars = (
            []
            if self.file
            else [
                parallel.progress_bar(s.name, s.n_trials, d, enabled, position=j)
                for j, (s, d) in enumerate(zip(specs, done))
            ]
        )
        for e in range(len(self.names)):
            self._event(e)

    def _event(self, e: int) -> None:
        if self.file:
            line = json.dumps({"name": self.names[e], "done": self.done[e], "total": self.totals[e]})
            with open(self.file, "a", encoding="utf-8") as fh:
                fh.write(line + "\n")

    def update(self, e: int) -> None:
        self.done[e] += 1
        self._event(e)
        if self.bars:
            self.bars[e].update(1)

    def close(self) -> None:
        for bar in self.bars:
            bar.close()


# -- configurations --------------------------------------------------------------------------------------
def baseline_config(task: str, *, n_updates: int, w_point: float = 1.0, w_plane: float = 1.0) -> Any:
    """The PI^BB baseline (reward="true", no queries) on the hand-coded return of ``task``.

    The other settings are the library defaults (Table 6-1 for PI^BB, facts §1, §3 for arm and DMP).
    """
    return LearnerConfig(
        task=TaskConfig(task=task, w_point=w_point, w_plane=w_plane),
        reward="true",
        pibb=PIBBConfig(n_updates=n_updates),
    )
