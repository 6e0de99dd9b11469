"""The one place the library pins BLAS to one thread.

Small-matrix linear algebra is several times slower with two BLAS threads than with one on small machines,
and the hyperparameter search amplifies last-bit differences between thread counts, so every driver of the
learner (trial workers, the rating window, replays) runs inside :func:`one_blas_thread`. The Makefile also
exports ``OMP_NUM_THREADS=1`` for processes it starts.
"""
from __future__ import annotations

import contextlib
from typing import Iterator


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Context in which numpy/scipy's BLAS and OpenMP pools use one thread (threadpoolctl)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        yield
