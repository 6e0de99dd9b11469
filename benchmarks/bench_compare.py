"""Latency of the rating window's pair view, headless, over a scripted comparisons session.

A session with ``feedback="comparisons"`` (every query a comparison, the initial demonstrations compared in a
chain) driven through the window's own callbacks -- the field's keys ``a`` / ``b`` / ``=`` -- answered by the
simulated rater (:meth:`~sarl_lib.experts.SimulatedHumanExpert.compare`).

* ``compare_next_ms_initial``: median time from the key to the next comparison on display (its PNG in the
  plot output) while the next query is another comparison of the initial chain (it does not depend on the
  answer); bound 200 ms;
* ``compare_next_ms_active``: the same median over the active queries (Laplace GP fit, EPD of the pairs, the
  policy update and the next batch);
* ``compare_undo_ms_end``: median time of Undo at the end of the session (a memoised replay of the whole
  log) over three undo / re-answer rounds; bound 1500 ms; ``compare_replay_ms_fresh``: a replay of the same
  answers without the memo, timed once in the same process, and ``compare_undo_ratio`` = their quotient.

Protocol ``viapoint_single`` with 49 updates (``SARL_BENCH_COMPARE_PROTOCOL`` / ``_UPDATES`` change it).
"""

from __future__ import annotations

import os
import statistics
import time
import warnings

from benchmarks.window import field_seconds, scripted_window
from sarl_lib import learner

#: The field's key of each answer (:data:`sarl_lib.rating.pair_view.KEYS`).
KEY = {"a": "a", "b": "b", "tie": "="}


def _press(w, key: str) -> float:
    """Press ``key`` in the window's empty field; the seconds until the next query is shown."""
    return field_seconds(w, "", key)


def run() -> dict:
    warnings.simplefilter("ignore")
    protocol = os.environ.get("SARL_BENCH_COMPARE_PROTOCOL", "viapoint_single")
    n_updates = int(os.environ.get("SARL_BENCH_COMPARE_UPDATES", "49"))
    w, rater, rng = scripted_window("bench-compare-", protocol, n_updates, feedback="comparisons")
    initial, active = [], []
    try:
        while (q := w.query) is not None:
            seconds = _press(w, KEY[rater.compare(q, rng=rng)])
            if q.iteration == 0 and w.query is not None and w.query.iteration == 0:
                initial.append(seconds)
            elif q.iteration > 0:
                active.append(seconds)
        undo = []
        for _ in range(3):
            last = w.session.effective[-1].answer
            start = time.perf_counter()
            w.undo()
            undo.append(time.perf_counter() - start)
            _press(w, KEY[last])
        answers = [e.value for e in w.session.effective][:-1]
        start = time.perf_counter()
        learner.Learner.replay(w.cfg, answers)
        fresh = time.perf_counter() - start
    finally:
        w.session.close()
    return {
        "compare_next_ms_initial": 1e3 * statistics.median(initial),
        "compare_next_ms_active": 1e3 * statistics.median(active) if active else float("nan"),
        "compare_undo_ms_end": 1e3 * statistics.median(undo),
        "compare_replay_ms_fresh": 1e3 * fresh,
        "compare_undo_ratio": statistics.median(undo) / fresh,
        "compare_bench_queries": len(w.session.effective),
    }
