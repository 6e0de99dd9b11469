"""The one place the library pins BLAS to one thread.

Small-matrix linear algebra is slower with two BLAS threads than with one on small machines, and the
hyperparameter search amplifies last-bit differences between thread counts, so every driver of the learner
(trial workers, the rating window, replays) runs inside :func:`one_blas_thread`. The Makefile also exports
``OMP_NUM_THREADS=1`` for processes it starts.

A learner enters the context twice per policy update, so its cost counts: one ``ThreadpoolController`` per
process inspects the loaded shared libraries once (``threadpool_limits`` would on every entry), and is
rebuilt whenever modules were imported since it was built (an import may load another BLAS). The timings
are in docs/performance.md.
"""

from __future__ import annotations

import contextlib
import sys
from typing import Iterator

from threadpoolctl import ThreadpoolController

_controller: tuple[int, object] | None = None  # (len(sys.modules) when built, ThreadpoolController)


def _current_controller():
    """The process's ``ThreadpoolController``, rebuilt after new imports.

    Rebuilt when modules were imported since it was built.
    """
    global _controller
    if _controller is None or _controller[0] != len(sys.modules):
        controller = ThreadpoolController()
        _controller = (len(sys.modules), controller)
    return _controller[1]


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Context in which the BLAS and OpenMP pools use one thread.

    numpy's and scipy's pools, through threadpoolctl; the caller's limits are restored on exit.
    """
    with _current_controller().limit(limits=1):
        yield
