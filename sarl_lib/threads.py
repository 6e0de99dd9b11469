"""The one place the library pins BLAS to one thread.

Small-matrix linear algebra is several times slower with two BLAS threads than with one on small machines,
and the hyperparameter search amplifies last-bit differences between thread counts, so every driver of the
learner (trial workers, the rating window, replays) runs inside :func:`one_blas_thread`. The Makefile also
exports ``OMP_NUM_THREADS=1`` for processes it starts.

A learner enters the context twice per policy update, so its cost counts: ``threadpoolctl.threadpool_limits``
inspects every loaded shared library on each entry (about 1.2 ms, some 0.1 s of a 5 s trial), while a
``ThreadpoolController`` inspects them once and then limits in about 20 us. The controller is kept per
process and rebuilt whenever modules were imported since it was built (an import may load another BLAS).
"""

from __future__ import annotations

import contextlib
import sys
from typing import Iterator

from threadpoolctl import ThreadpoolController

_controller: tuple[int, object] | None = None  # (len(sys.modules) when built, ThreadpoolController)


def _current_controller():
    """The process's ``ThreadpoolController``, rebuilt if modules were imported since it was built."""
    global _controller
    if _controller is None or _controller[0] != len(sys.modules):
        controller = ThreadpoolController()
        _controller = (len(sys.modules), controller)
    return _controller[1]


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Context in which numpy/scipy's BLAS and OpenMP pools use one thread (threadpoolctl)."""
    with _current_controller().limit(limits=1):
        yield
