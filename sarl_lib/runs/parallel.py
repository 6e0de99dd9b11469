"""Running trials in parallel: joblib processes locally, or a dask cluster through joblib's dask backend.

Each trial runs in a worker with one BLAS thread (:func:`sarl_lib.threads.one_blas_thread`); results are
yielded as they finish, in any order, tagged, so the caller stores each at once. Which worker runs a trial
never changes its numbers (the seed comes with the config).
"""

from __future__ import annotations

import contextlib
import copy
import os
import sys
from typing import Any, Callable, Sequence

import joblib
from tqdm import tqdm

from sarl_lib.runs import cache, runlog
from sarl_lib.threads import one_blas_thread


class TrialError(RuntimeError):
    """A trial raised; the message names the experiment, the trial and its seed."""


def run_one(
    trial_fn: Callable, cfg: Any, expert: Any, index: Any, name: str, sources: Sequence[str]
) -> tuple[Any, Any, list[str]]:
    """Worker body: one trial with one BLAS thread, its rollouts counted into the run's log.

    The expert is copied, so a stateful one (a replay) starts fresh in every trial even when joblib runs
    the trials in this process. Also returns which of the trial's ``sources`` changed after this worker
    process started (see :func:`cache.stale_sources`). The worker's pybullet rollouts go to the run's log
    (:func:`sarl_lib.runs.runlog.count_here`)."""
    runlog.count_here()
    try:
        with one_blas_thread():
            result = trial_fn(cfg, copy.deepcopy(expert))
    except Exception as exc:
        number = index[-1] if isinstance(index, tuple) else index
        raise TrialError(
            f"{name}: trial {number} (seed {cfg.seed}) failed: {type(exc).__name__}: {exc}"
        ) from exc
    return index, result, cache.stale_sources(sources)


def progress_bar(name: str, total: int, done: int, enabled: bool, position: int = 0):
    """A tqdm bar on stderr.

    A tqdm bar on stderr (``enabled=False``: a silent one); plain text when stderr is not a terminal."""
    tty = hasattr(sys.stderr, "isatty") and sys.stderr.isatty()
    return tqdm(
        total=total,
        initial=done,
        desc=name,
        unit="trial",
        disable=not enabled,
        position=position,
        file=sys.stderr,
        mininterval=1.0 if tty else 30.0,
        dynamic_ncols=False,
        ncols=80,
        ascii=not tty,
    )


def execute(
    jobs: Sequence[tuple], trial_fn: Callable, n_jobs: int, scheduler: str | None, sources: Sequence[str]
):
    """Run the jobs; yield each result as it finishes.

    Yield ``(tag, result, stale sources)`` as the ``jobs`` (``(cfg, expert, tag, name)``) finish; in this
    process when one worker suffices."""
    if not jobs:
        return
    if scheduler is None and (n_jobs == 1 or len(jobs) == 1):
        for cfg, expert, tag, name in jobs:
            yield run_one(trial_fn, cfg, expert, tag, name, sources)
        return
    calls = (
        joblib.delayed(run_one)(trial_fn, cfg, expert, tag, name, sources) for cfg, expert, tag, name in jobs
    )
    with backend(scheduler):
        workers = None if scheduler else min(n_jobs if n_jobs > 0 else (os.cpu_count() or 1), len(jobs))
        parallel = joblib.Parallel(n_jobs=workers if workers else -1, return_as="generator_unordered")
        yield from parallel(calls)


@contextlib.contextmanager
def backend(scheduler: str | None):
    """joblib's loky backend, or its dask backend connected to ``scheduler`` (an address)."""
    if scheduler is None:
        with joblib.parallel_config(backend="loky"):
            yield
        return
    # late: dask.distributed is optional and needed only with a scheduler address
    from dask.distributed import Client

    with (
        Client(scheduler, timeout=10) as client,
        joblib.parallel_config(backend="dask", wait_for_workers_timeout=60),
    ):
        yield client
