"""sarl_lib.threads: one BLAS thread inside the context, the caller's limits restored after it, and the
per-process controller rebuilt once modules were imported since it was built.

``make test`` exports OMP_NUM_THREADS=1, under which one thread is what BLAS uses anyway; so the pools are
first raised to two threads here (threadpoolctl), and the context must bring them down to one.
"""

from __future__ import annotations

import sys

import numpy as np
import scipy.linalg  # noqa: F401  (its OpenBLAS is one of the pools the context must pin)
from threadpoolctl import threadpool_info, threadpool_limits

from sarl_lib import threads


def _blas_threads() -> dict[str, int]:
    """Threads per loaded BLAS library (by file)."""
    return {p["filepath"]: p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"}


def test_one_thread_inside_the_context_and_the_callers_limits_after_it():
    """Every BLAS that the caller runs with two threads (numpy's and scipy's at least; a library that
    other tests loaded and that does not take a second thread is left out) has one inside the context
    and two again after it."""
    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        raised = {path for path, n in before.items() if n == 2}
        assert len(raised) >= 2, before  # numpy's and scipy's OpenBLAS
        for _ in range(2):  # the second time with the cached controller
            with threads.one_blas_thread():
                inside = _blas_threads()
                assert all(inside[path] == 1 for path in raised), inside
                np.linalg.cholesky(np.eye(3))
            assert _blas_threads() == before


def test_the_controller_is_reused_until_a_module_is_imported():
    with threads.one_blas_thread():
        pass
    first = threads._current_controller()
    assert threads._current_controller() is first
    sys.modules["_sarl_test_dummy_module"] = type(sys)("_sarl_test_dummy_module")
    try:
        assert threads._current_controller() is not first
    finally:
        del sys.modules["_sarl_test_dummy_module"]
