"""Replaying a session headless: the learner and its chapter-6 results.

The learner after the session's ratings.
"""

from __future__ import annotations

import contextlib
import math
import os
import warnings
from pathlib import Path
from typing import Any

from sarl_lib import paths
from sarl_lib.learner import Learner
from sarl_lib.rating.log import Session
from sarl_lib.rating.memo import Memo
from sarl_lib.rating.reader import read_session
from sarl_lib.rating.records import (
    CompareEvent,
    DoneEvent,
    IncompleteSessionError,
    RateEvent,
    ReplayMismatchError,
    ReplayResultWarning,
    VolunteerEvent,
    final_done,
)
from sarl_lib.records import TrialResult
from sarl_lib.threads import one_blas_thread


def _check_queries(
    asked: list[dict[str, Any]], effective: list[RateEvent | CompareEvent], where: str
) -> None:
    for event, q in zip(effective, asked):
        if not event.same_query(q):
            raise ReplayMismatchError(
                f"{where}: replay diverged at query {event.query}: the log answered {event.describe()}, but "
                f"the learner now asks {_asked(q)}. The session was recorded with a different configuration "
                "or code version"
            )


def _asked(q: dict[str, Any]) -> str:
    """A :meth:`Query.describe` dict in words (for the mismatch message)."""
    what = (
        f"a comparison of rollouts {q.get('rollout')} and {q.get('other')}"
        if "other" in q
        else (f"rollout {q.get('rollout')}")
    )
    return f"{what}, segment {q.get('segment')}, iteration {q.get('iteration')}"


def replay(session: Session, memo: Memo | None = None):
    """The learner of ``session`` after its ratings, queries checked.

    Its effective ratings and volunteered ones (:meth:`Learner.replay`). With ``memo``
    (:class:`~sarl_lib.rating.memo.Memo`) the rollouts and GP fits it holds are not recomputed (the result is
    the same bit for bit) and the new ones are added to it. Raises :class:`ReplayMismatchError` if a replayed
    query is not the recorded one (or the learner refuses the ratings). An unfinished session is fine: the
    returned learner has its next query pending.
    """
    return _replayed(session.learner_config(), session.effective, session.volunteered, session.path, memo)


def _replayed(
    cfg,
    effective: list[RateEvent | CompareEvent],
    volunteered: list[VolunteerEvent],
    path,
    memo: Memo | None | bool = None,
):
    """The learner after ``effective`` and ``volunteered``, queries checked.

    Memoised in ``memo`` (a new Memo for None, none for False); its queries are checked against the recorded
    ones.
    """
    where = paths.relative(path)
    memo = Memo() if memo is None else memo
    try:
        with one_blas_thread(), memo.active() if memo else contextlib.nullcontext():
            learner = Learner.replay(
                cfg,
                [e.value for e in effective],
                volunteered=[e.learner_event() for e in volunteered],
                simulate=memo.simulator() if memo else None,
            )
    except ValueError as exc:
        raise ReplayMismatchError(f"{where}: the recorded ratings do not fit this learner: {exc}") from None
    asked = [e for e in learner.events if e.get("event") == "ask"]
    _check_queries(asked, effective, where)
    return learner


def session_results(path: str | os.PathLike):
    """Replay the recorded session at ``path`` headless and return its :class:`~sarl_lib.learner.TrialResult`.

    The replay is :func:`replay`'s: the effective ratings and the volunteered ones, every query checked
    against the recorded one (thesis 6-1-2 human-expert runs, Tables 6-3, 6-5, 6-7). Refuses a damaged or
    foreign file, an unfinished session (:class:`IncompleteSessionError`), and a replay whose queries differ
    from the recorded ones (:class:`ReplayMismatchError`); warns (:class:`ReplayResultWarning`) if the
    results differ from those recorded in the done event.
    """
    path = Path(path)
    where = paths.relative(path)
    contents = read_session(path)
    effective = contents.effective
    learner = _replayed(contents.header.learner_config(), effective, contents.volunteered, path, memo=False)
    pending = learner.ask()
    if pending is not None:
        raise IncompleteSessionError(
            f"{where} is unfinished: it has {len(effective)} rating(s) in effect and the learner then asks "
            f"query {pending.index} (iteration {pending.iteration}); finish it in the rating notebook"
        )
    result = TrialResult.from_learner(learner)
    done = final_done(contents.events)
    if done is not None:
        _compare_done(done, result, where)
    return result


def answered_queries(result) -> int:
    """The number of queries of ``result`` the expert answered.

    Its ratings without the volunteered ones: what a done event counts.
    """
    return sum(q.source != "volunteered" for q in result.queries)


def _compare_done(done: DoneEvent, result, where: str) -> None:
    pairs = {
        "n_queries": (done.n_queries, answered_queries(result)),
        "viapoint_distance": (done.viapoint_distance, result.viapoint_distance),
        "viaplane_sse": (done.viaplane_sse, result.viaplane_sse),
    }
    off = {k: v for k, v in pairs.items() if not math.isclose(v[0], v[1], rel_tol=1e-6, abs_tol=1e-12)}
    if off:
        warnings.warn(
            f"{where}: the replay's results differ from the recorded ones: "
            + ", ".join(f"{k} recorded {a!r}, replayed {b!r}" for k, (a, b) in off.items()),
            ReplayResultWarning,
            stacklevel=3,
        )


def results_summary(result) -> dict[str, Any]:
    """The chapter-6 measures of one session as plain JSON types.

    Thesis Tables 6-3, 6-5, 6-7.
    """
    per_segment: dict[str, int] = {}
    for q in result.queries:
        key = "whole" if q.segment is None else f"segment {q.segment + 1}"
        per_segment[key] = per_segment.get(key, 0) + 1
    return {
        "viapoint_distance": float(result.viapoint_distance),
        "viaplane_sse": float(result.viaplane_sse),
        "n_initial_queries": int(result.n_initial_queries),
        "n_queries": int(result.n_queries),
        "n_queries_after_initial": int(result.n_queries - result.n_initial_queries),
        "n_volunteered": int(result.n_queries - answered_queries(result)),
        "n_rollouts": int(result.n_rollouts),
        "queries_per_segment": per_segment,
    }
