"""The learner's questions and their answers: ratings and comparisons (the ask/tell API's vocabulary).

A :class:`Query` asks the expert either for a rating (0-10 in the thesis; any finite number here) of a
rollout or one of its segments, or -- ``kind="comparison"`` -- which of two rollouts (or which one's segment
``segment``) is better: rollout A is ``rollout_id`` / ``traj``, rollout B ``other_id`` / ``other_traj``, and
the answer is "a", "b" or "tie" (about equal). :func:`check_rating` and :func:`check_answer` validate
answers before the learner changes any state; :func:`choose` is the query loop's decision for a learner
whose EPD compares rating and comparison candidates (``LearnerConfig.feedback`` "comparisons" / "mixed").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from sarl_lib.experts import check_answer
from sarl_lib.records import AcquisitionPass

__all__ = ["Query", "check_answer", "check_rating", "choose", "chain_pairs", "batch_pairs"]


@dataclass(frozen=True)
class Query:
    """A question for the expert: rate rollout ``rollout_id`` (whole, or only ``segment``), or compare it.

    Attributes
    ----------
    index : 0-based number of the query in the session.
    rollout_id : id of the rollout (every simulated exploration rollout gets the next id); A of a comparison.
    segment : 0-based segment to rate (compare), or None for the whole trajectory.
    iteration : 0 for the initial demonstrations, k + 1 for a query during policy update k.
    traj : ndarray (800, 2), tool positions (of A for a comparison).
    kind : "rating" or "comparison".
    other_id : id of rollout B of a comparison (None for a rating).
    other_traj : ndarray (800, 2) of B, or None.
    """

    index: int
    rollout_id: int
    segment: int | None
    iteration: int
    traj: np.ndarray = field(repr=False, compare=False)
    kind: Literal["rating", "comparison"] = "rating"
    other_id: int | None = None
    other_traj: np.ndarray | None = field(default=None, repr=False, compare=False)

    def describe(self) -> dict[str, Any]:
        """The query as the session file's dict: query, rollout, segment, iteration.

        A comparison adds "kind": "comparison" and "other" (B's id); a rating's dict is exactly the four
        keys, as session files have always held them.
        """
        out = {
            "query": self.index,
            "rollout": self.rollout_id,
            "segment": self.segment,
            "iteration": self.iteration,
        }
        if self.kind == "comparison":
            out |= {"kind": "comparison", "other": self.other_id}
        return out


def check_rating(rating: Any) -> float:
    """``rating`` as a float; ``ValueError`` unless it is a finite number."""
    if isinstance(rating, bool) or not isinstance(rating, (int, float, np.floating, np.integer)):
        raise ValueError(f"a rating must be a number; got {rating!r}")
    if not math.isfinite(float(rating)):
        raise ValueError(f"a rating must be finite; got {rating!r}")
    return float(rating)


def check_comparison(known, a: Any, b: Any, segment: Any, reward: str, answer: Any) -> str:
    """``answer`` of a comparison of rollouts ``a`` and ``b`` (ids in ``known``) in ``segment``, checked.

    ``ValueError`` naming the bad value for an unknown rollout, a = b, a segment the ``reward`` model
    ("single": None only; "multi": 0..3) does not have, or an answer other than "a", "b", "tie".
    """
    for name, rollout in (("a", a), ("b", b)):
        if rollout not in known:
            raise ValueError(
                f"unknown rollout {rollout!r} (comparison's {name}); {len(known)} were simulated"
            )
    if a == b:
        raise ValueError(f"a comparison needs two different rollouts; got a = b = {a!r}")
    if (segment is not None) if reward == "single" else segment not in range(4):
        raise ValueError(f"segment {segment!r} cannot be compared by the {reward} model")
    return check_answer(answer)


def chain_pairs(n: int) -> list[tuple[int, int]]:
    """The initial demonstrations' comparisons: ``n`` demos compared in a chain, (0, 1), (1, 2), ...

    n - 1 comparisons link all n demonstrations into one ranking (each demo but the ends is seen twice), the
    fewest queries that leave no demonstration unrelated to the others.
    """
    return [(i, i + 1) for i in range(n - 1)]


def batch_pairs(k: int) -> tuple[np.ndarray, np.ndarray]:
    """The comparison candidates of a batch of ``k`` rollouts: all pairs i < j (``numpy.triu_indices``)."""
    return np.triu_indices(k, 1)


def choose(
    values: np.ndarray,
    pair_values: np.ndarray | None,
    rated: np.ndarray,
    compared: np.ndarray,
    tol: float,
    next_query: int,
) -> AcquisitionPass:
    """One pass of the query loop over rating and comparison candidates (Alg. 2/3 lines 10-17, extended).

    ``values (K, S)`` are the rating candidates' values (NaN where ratings are not asked), ``pair_values
    (P, S)`` the comparison candidates' (None where comparisons are not asked), both per unit cost;
    ``rated (K, S)`` and ``compared (P, S)`` mark the candidates already answered. The arg max over both
    (a rating wins a tie of values) is asked unless it was answered already (the thesis's stop, line 12) or
    its value is not above ``tol`` (lambda_a per unit cost).
    """
    u = np.where(np.isnan(values), -np.inf, values)
    j, s = (int(i) for i in np.unravel_index(int(np.argmax(u)), u.shape))
    best, done, kind = u[j, s], rated[j, s], "rating"
    if pair_values is not None and pair_values.size:
        p, t = (int(i) for i in np.unravel_index(int(np.argmax(pair_values)), pair_values.shape))
        if pair_values[p, t] > best:
            j, s, best, done, kind = p, t, pair_values[p, t], compared[p, t], "comparison"
    if done:
        return AcquisitionPass(values, (j, s), "already rated", None, pair_values, kind)
    if not best > tol:
        return AcquisitionPass(values, (j, s), "below threshold", None, pair_values, kind)
    return AcquisitionPass(values, (j, s), "asked", next_query, pair_values, kind)
