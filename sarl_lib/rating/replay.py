"""Replaying a session headless: the learner after its ratings, and the session's chapter-6 results."""
from __future__ import annotations

import math
import os
import warnings
from pathlib import Path
from typing import Any

from sarl_lib import paths
from sarl_lib.rating.log import Session
from sarl_lib.rating.memo import Memo
from sarl_lib.rating.reader import read_session
from sarl_lib.rating.records import (DoneEvent, IncompleteSessionError, RateEvent, ReplayMismatchError,
                                     ReplayResultWarning, final_done)
from sarl_lib.threads import one_blas_thread


def _check_queries(asked: list[dict[str, Any]], effective: list[RateEvent], where: str) -> None:
    for event, q in zip(effective, asked):
        if not event.same_query(q):
            raise ReplayMismatchError(
                f"{where}: replay diverged at query {event.query}: the log rated {event.describe()}, but the "
                f"learner now asks rollout {q.get('rollout')}, segment {q.get('segment')}, iteration "
                f"{q.get('iteration')}. The session was recorded with a different configuration or code version")


def replay(session: Session, memo: Memo | None = None):
    """The learner of ``session`` after its effective ratings (:meth:`Learner.replay`), queries checked.

    With ``memo`` (:class:`~sarl_lib.rating.memo.Memo`) the rollouts and GP fits it holds are not recomputed
    (the result is the same bit for bit) and the new ones are added to it. Raises
    :class:`ReplayMismatchError` if a replayed query is not the recorded one (or the learner refuses the
    ratings). An unfinished session is fine: the returned learner has its next query pending.
    """
    from sarl_lib.learner import Learner

    where = paths.relative(session.path)
    effective = session.effective
    memo = memo if memo is not None else Memo()
    try:
        with one_blas_thread(), memo.active():
            learner = Learner.replay(session.learner_config(), [e.rating for e in effective],
                                     simulate=memo.simulator())
    except ValueError as exc:
        raise ReplayMismatchError(f"{where}: the recorded ratings do not fit this learner: {exc}") from None
    asked = [e for e in learner.events if e.get("event") == "ask"]
    _check_queries(asked, effective, where)
    return learner


def session_results(path: str | os.PathLike):
    """Replay the recorded session at ``path`` headless and return its :class:`~sarl_lib.learner.TrialResult`.

    The replay drives :func:`~sarl_lib.learner.run_trial` with a :class:`~sarl_lib.experts.ReplayExpert`
    of the effective ratings (thesis 6-1-2 human-expert runs, Tables 6-3, 6-5, 6-7). Refuses a damaged or
    foreign file, an unfinished session (:class:`IncompleteSessionError`), and a replay whose queries differ
    from the recorded ones (:class:`ReplayMismatchError`); warns (:class:`ReplayResultWarning`) if the
    results differ from those recorded in the done event.
    """
    from sarl_lib.experts import ReplayExpert
    from sarl_lib.learner import run_trial

    path = Path(path)
    where = paths.relative(path)
    contents = read_session(path)
    effective = contents.effective
    done = final_done(contents.events)
    expert = _CheckingReplayExpert(effective, where)
    try:
        with one_blas_thread():
            result = run_trial(contents.header.learner_config(), expert)
    except _OutOfRatings as exc:
        raise IncompleteSessionError(
            f"{where} is unfinished: it has {len(effective)} rating(s) in effect and the learner then asks "
            f"query {exc.query_index} (iteration {exc.iteration}); finish it in the rating notebook") from None
    if expert.position != len(effective):
        raise ReplayMismatchError(f"{where}: the learner finished after {expert.position} queries but the log has "
                                  f"{len(effective)} ratings in effect")
    if done is not None:
        _compare_done(done, result, where)
    return result


class _OutOfRatings(Exception):
    def __init__(self, query) -> None:
        super().__init__(query.index)
        self.query_index, self.iteration = query.index, query.iteration


class _CheckingReplayExpert:
    """A :class:`~sarl_lib.experts.ReplayExpert` that also checks each query is the recorded one."""

    def __init__(self, effective: list[RateEvent], where: str) -> None:
        from sarl_lib.experts import ReplayExpert

        self.inner = ReplayExpert([e.rating for e in effective])
        self.effective, self.where = effective, where

    @property
    def position(self) -> int:
        return self.inner.position

    def rate(self, query, *, rng=None) -> float:
        if self.inner.position >= len(self.effective):
            raise _OutOfRatings(query)
        _check_queries([query.describe()], [self.effective[self.inner.position]], self.where)
        return self.inner.rate(query, rng=rng)


def _compare_done(done: DoneEvent, result, where: str) -> None:
    pairs = {"n_queries": (done.n_queries, result.n_queries),
             "viapoint_distance": (done.viapoint_distance, result.viapoint_distance),
             "viaplane_sse": (done.viaplane_sse, result.viaplane_sse)}
    off = {k: v for k, v in pairs.items() if not math.isclose(v[0], v[1], rel_tol=1e-6, abs_tol=1e-12)}
    if off:
        warnings.warn(f"{where}: the replay's results differ from the recorded ones: " + ", ".join(
            f"{k} recorded {a!r}, replayed {b!r}" for k, (a, b) in off.items()), ReplayResultWarning, stacklevel=3)


def results_summary(result) -> dict[str, Any]:
    """The chapter-6 measures of one session as plain JSON types (thesis Tables 6-3, 6-5, 6-7)."""
    per_segment: dict[str, int] = {}
    for q in result.queries:
        key = "whole" if q["segment"] is None else f"segment {q['segment'] + 1}"
        per_segment[key] = per_segment.get(key, 0) + 1
    return {
        "viapoint_distance": float(result.viapoint_distance),
        "viaplane_sse": float(result.viaplane_sse),
        "n_initial_queries": int(result.n_initial_queries),
        "n_queries": int(result.n_queries),
        "n_queries_after_initial": int(result.n_queries - result.n_initial_queries),
        "n_rollouts": int(result.n_rollouts),
        "queries_per_segment": per_segment,
    }


