"""Latency of the rating window, headless, over a scripted session.

A 49-update session driven through the window's own callbacks (the rating field's keystrokes and Enter), rated
by the simulated rater.

* ``rating_next_ms_initial``: median time from Enter to the next query on display (its PNG in the plot
  output) while the next query is another initial demonstration (it does not depend on the rating);
* ``rating_next_ms_active``: the same median over the active queries (the GP refit, the EPD passes and,
  when no rollout is above lambda_a, the policy update and the next batch's rollouts);
  ``rating_active_share_gp_fit`` / ``rating_active_share_epd`` / ``rating_active_share_simulate``: the
  shares of the active queries' total time spent in the GP fits, the EPD passes and the rollouts;
* ``rating_undo_ms_end``: median time of Undo at the end of the session (the last rating taken back: a
  replay of the whole log, memoised) over three undo / re-rate rounds; ``rating_replay_ms_fresh``: a replay
  of the same ratings without the memo, timed once in the same process, and
  ``rating_undo_ratio`` = their quotient (comparable across machines of different load).

Protocol ``viapoint_single`` with 49 updates (``SARL_BENCH_RATING_PROTOCOL`` / ``_UPDATES`` change it).
"""

from __future__ import annotations

import os
import statistics
import time
import warnings

from benchmarks.window import field_seconds, scripted_window
from sarl_lib import learner


class _Timed:
    """A callable that adds its wall time to ``self.seconds``."""

    def __init__(self, fn) -> None:
        self.fn, self.seconds = fn, 0.0

    def __call__(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - start


def _enter(w, text: str) -> float:
    """Type ``text`` and press Enter in the window's rating field.

    Returns the seconds until the next query is shown.
    """
    return field_seconds(w, text, text + "\n")  # Enter


def run() -> dict:
    warnings.simplefilter("ignore")
    protocol = os.environ.get("SARL_BENCH_RATING_PROTOCOL", "viapoint_single")
    n_updates = int(os.environ.get("SARL_BENCH_RATING_UPDATES", "49"))
    w, rater, rng = scripted_window("bench-rating-", protocol, n_updates)
    epd = _Timed(learner.expected_policy_divergence)
    learner.expected_policy_divergence = epd
    initial, active, shares = [], [], {"fit": 0.0, "epd": 0.0, "simulate": 0.0}
    try:
        while (q := w.query) is not None:
            before = (w.memo.seconds["fit"], epd.seconds, w.memo.seconds["simulate"])
            seconds = _enter(w, f"{rater.rate(q, rng=rng):.1f}")
            if q.iteration == 0 and w.query is not None and w.query.iteration == 0:
                initial.append(seconds)
            elif q.iteration > 0:
                active.append(seconds)
                for key, old, new in zip(
                    ("fit", "epd", "simulate"),
                    before,
                    (w.memo.seconds["fit"], epd.seconds, w.memo.seconds["simulate"]),
                ):
                    shares[key] += new - old
        undo = []
        for _ in range(3):
            last = w.session.effective[-1].rating
            start = time.perf_counter()
            w.undo()
            undo.append(time.perf_counter() - start)
            _enter(w, f"{last:.1f}")
        ratings = [e.rating for e in w.session.effective][:-1]
        start = time.perf_counter()
        learner.Learner.replay(w.cfg, ratings)
        fresh = time.perf_counter() - start
    finally:
        learner.expected_policy_divergence = epd.fn
        w.session.close()
    total = sum(active) or float("nan")
    return {
        "rating_next_ms_initial": 1e3 * statistics.median(initial),
        "rating_next_ms_active": 1e3 * statistics.median(active),
        "rating_active_share_gp_fit": shares["fit"] / total,
        "rating_active_share_epd": shares["epd"] / total,
        "rating_active_share_simulate": shares["simulate"] / total,
        "rating_undo_ms_end": 1e3 * statistics.median(undo),
        "rating_replay_ms_fresh": 1e3 * fresh,
        "rating_undo_ratio": statistics.median(undo) / fresh,
        "rating_bench_queries": len(w.session.effective),
    }
