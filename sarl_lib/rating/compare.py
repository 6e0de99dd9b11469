"""A rater's session beside a noise-free reference expert's ratings.

For every rating a session holds, what a noise-free reference expert (:mod:`sarl_lib.experts`) rates the same
rollout (segment), and per segment how the two agree.

The reference is the simulated rater (:class:`~sarl_lib.experts.SimulatedHumanExpert`, on the human 0-10
scale, so the differences are in the rater's own units) or the computer expert
(:class:`~sarl_lib.experts.ComputerExpert`, the hand-coded return: its scale is not a person's, so against it
only the correlations say something), both without noise. The session is replayed headless
(:func:`~sarl_lib.rating.replay.replay`) to get the rated rollouts; every rating in effect counts, the
initial demonstrations and the volunteered ones included; comparisons are not ratings and are left out.

The seconds a person took per query (:func:`query_seconds`, :func:`session_seconds`): per session and query
kind, the median and quartiles of the ``seconds`` its answers recorded (format version 4).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.stats import rankdata

from sarl_lib import tasks
from sarl_lib.experts import ExpertConfig, make_expert
from sarl_lib.learner import Query
from sarl_lib.rating.log import Session
from sarl_lib.rating.reader import read_session
from sarl_lib.rating.records import effective_ratings, final_done
from sarl_lib.rating.replay import replay

Reference = Literal["simulated_human", "computer"]
#: Labels of the references, for tables and figures.
REFERENCE_LABELS = {"simulated_human": "simulated rater", "computer": "computer expert"}


@dataclass(frozen=True)
class RaterComparison:
    """The ratings of one session beside the reference's.

    Attributes
    ----------
    session : the session's name.  reference : the reference expert (:data:`Reference`).
    segment : ``(n,)`` int, the rated segment per rating (-1 = the whole trajectory).
    rater, reference_ratings : ``(n,)`` float, the session's rating and the reference's of the same rollout.
    source : ``(n,)`` the :class:`~sarl_lib.records.RatedQuery` source ("initial", "acquisition", ...).
    """

    session: str
    reference: Reference
    segment: np.ndarray
    rater: np.ndarray
    reference_ratings: np.ndarray
    source: tuple[str, ...]

    def groups(self) -> dict[str, np.ndarray]:
        """Boolean masks ``(n,)`` per group label.

        "whole" or "segment k" (1-based) as rated, then "all".
        """
        out = {
            ("whole" if s < 0 else f"segment {s + 1}"): self.segment == s for s in sorted(set(self.segment))
        }
        out["all"] = np.ones(len(self.segment), bool)
        return out

    def per_segment(self) -> list[dict]:
        """Agreement statistics per group of :meth:`groups`.

        A dict per group: ``group``, ``n``, ``pearson`` and ``spearman`` correlation (NaN where either side is
        constant or n < 2) and ``mean_abs_difference`` (rater - reference, mean |.|).
        """
        rows = []
        for label, mask in self.groups().items():
            a, b = self.rater[mask], self.reference_ratings[mask]
            rows.append(
                {
                    "group": label,
                    "n": int(mask.sum()),
                    "pearson": correlation(a, b),
                    "spearman": correlation(_ranks(a), _ranks(b)),
                    "mean_abs_difference": float(np.mean(np.abs(a - b))) if len(a) else float("nan"),
                }
            )
        return rows


def correlation(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation of ``a (n,)`` and ``b (n,)``.

    NaN when n < 2 or either is constant.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return float("nan")
    return float(np.clip(np.corrcoef(a, b)[0, 1], -1.0, 1.0))


def _ranks(x: np.ndarray) -> np.ndarray:
    return rankdata(x) if len(x) else np.asarray(x, float)


def reference_expert(task: tasks.TaskConfig, reference: Reference):
    """The noise-free reference expert (sigma 0) of ``reference`` for ``task``."""
    if reference not in REFERENCE_LABELS:
        raise ValueError(f"unknown reference {reference!r}; use one of {', '.join(REFERENCE_LABELS)}")
    return make_expert(task, ExpertConfig(kind=reference, sigma=0.0))


def compare_learner(
    learner, reference: Reference = "simulated_human", *, session: str = ""
) -> RaterComparison:
    """A learner's ratings beside the reference's of the same rollouts.

    The ratings of ``learner`` (its :attr:`~sarl_lib.learner.Learner.queries` and rollouts) beside the
    noise-free ``reference``'s ratings of the same rollouts and segments.
    """
    expert = reference_expert(learner.cfg.task, reference)
    rng = np.random.default_rng(0)  # sigma 0: the draws do not change the ratings
    queries = [q for q in learner.queries if q.kind == "rating"]
    ref = [
        expert.rate(Query(i, q.rollout, q.segment, q.iteration, learner.rollouts[q.rollout].traj), rng=rng)
        for i, q in enumerate(queries)
    ]
    return RaterComparison(
        session,
        reference,
        np.array([-1 if q.segment is None else q.segment for q in queries], int),
        np.array([q.rating for q in queries], float),
        np.array(ref, float),
        tuple(q.source for q in queries),
    )


def compare_session(path: str | os.PathLike, reference: Reference = "simulated_human") -> RaterComparison:
    """:func:`compare_learner` for the session file at ``path``, replayed headless (read-only)."""
    session = Session.open(path, readonly=True)
    return compare_learner(replay(session), reference, session=session.name)


# -- seconds per query ---------------------------------------------------------------------------------------
#: The query kinds whose answers are timed, in table order (``RateEvent.kind``, ``CompareEvent.kind``).
QUERY_KINDS = ("rating", "comparison")


@dataclass(frozen=True)
class QuerySeconds:
    """The seconds a person took per answered query of one session, per query kind.

    Attributes
    ----------
    session : the session's name.  finished : True when its done event holds.
    seconds : query kind -> ``(n,)`` float seconds, from the query fully drawn to the answer, of the answers
        in effect that recorded them (format version >= 4; undone answers do not count, the retaken one does).
    """

    session: str
    finished: bool
    seconds: dict[str, np.ndarray]

    def rows(self) -> list[dict]:
        """One row per query kind with timed answers: ``session``, ``kind``, ``n``, ``median`` and the spread
        ``q25`` / ``q75`` (the quartiles, numpy's linear interpolation) in seconds."""
        return [
            {
                "session": self.session,
                "kind": kind,
                "n": len(values),
                "median": float(np.median(values)),
                "q25": float(np.percentile(values, 25)),
                "q75": float(np.percentile(values, 75)),
            }
            for kind, values in self.seconds.items()
            if len(values)
        ]


def query_seconds(contents) -> QuerySeconds:
    """The :class:`QuerySeconds` of a session's contents (a :class:`~sarl_lib.rating.log.Session` or
    :class:`~sarl_lib.rating.reader.Contents`: its header, events and answers in effect); no replay."""
    seconds = {kind: [] for kind in QUERY_KINDS}
    for e in effective_ratings(contents.events):
        if e.seconds is not None:
            seconds[e.kind].append(e.seconds)
    return QuerySeconds(
        contents.header.session,
        final_done(contents.events) is not None,
        {kind: np.asarray(values, float) for kind, values in seconds.items()},
    )


def session_seconds(path: str | os.PathLike) -> QuerySeconds:
    """:func:`query_seconds` of the session file at ``path`` (read and validated, never changed)."""
    return query_seconds(read_session(path))
