"""What the learner did, as frozen records read by figures and reports.

The learner (:mod:`sarl_lib.learner`) appends one record per event of the thesis's Algorithms 2 / 3 and
never changes a record afterwards:

* :class:`Rollout` -- an exploration rollout (Alg. 1 lines 5-8): its id, parameters and trajectory;
* :class:`RatedQuery` -- a rating the expert gave, with how the rated rollout (segment) was chosen;
* :class:`AcquisitionPass` -- one pass of the query loop over a batch (Alg. 2 / 3 lines 10-17): the
  acquisition value of every rollout (segment), the arg max and what the loop did with it;
* :class:`Validation` -- the noiseless rollout of the policy mean before an update and after the last one
  (thesis 6-1-1), scored by the reward model and by the hand-coded return;
* :class:`TrialResult` -- the outcome of a finished run with its records (what trials cache).
* :class:`UpdateRecord` -- one policy update (Alg. 2 / 3 lines 4-21): the batch (rollout ids, which were
  reused), its passes, its queries, the returns and PI^BB weights the update used, and the rollouts kept.

Shapes: a trajectory is ``(800, 2)``; ``theta`` is ``(2, n_basis)``; a batch of K rollouts has returns and
weights ``(K,)`` and acquisition values ``(K, S)`` with S = 1 (whole trajectories) or 4 (segments).

Records are read by attribute; a value that does not exist (a model score of the PI^BB baseline) is None.
The trial cache stores them field by field (:mod:`sarl_lib.runs.codec`), :func:`sarl_lib.files.plain` turns
them into JSON the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from sarl_lib.tasks import viaplane_sse, viapoint_distance

#: How a rated rollout (segment) was chosen: an initial demonstration (D_0), the arg max of the
#: acquisition function, a random draw from the batch, or a rating the expert volunteered.
Source = Literal["initial", "acquisition", "random", "volunteered"]
#: What a query asks: a rating (0-10, of a rollout or segment) or a comparison of two rollouts (segments).
QueryKind = Literal["rating", "comparison"]
#: What a pass of the query loop did with its arg max.
Decision = Literal["asked", "below threshold", "already rated", "random", "budget spent"]


@dataclass(frozen=True, eq=False)
class Rollout:
    """An exploration rollout: its id, parameters and trajectory.

    Ids are 0, 1, ... in simulation order.
    """

    id: int
    theta: np.ndarray  # (2, n_basis)
    traj: np.ndarray  # (800, 2)


@dataclass(frozen=True)
class RatedQuery:
    """A rating the learner received.

    Attributes
    ----------
    query : index of the :class:`~sarl_lib.learner.Query` it answers (0-based ask number); None for a
        volunteered rating.
    rollout : id of the rated rollout; segment : 0-based segment rated, or None for the whole trajectory.
    iteration : 0 for the initial demonstrations, k + 1 for a rating during policy update k.
    rating : the expert's value.
    value : the acquisition value (EPD, unless the learner was configured otherwise) of the rated rollout
        (segment) when it was chosen; None for D_0, a random query and a volunteered rating. With
        ``query_cost`` it is the value per unit cost the loop compared.
    source : how it was chosen (:data:`Source`).
    kind : "rating", or "comparison": then ``rollout`` is A, ``other`` is B, ``answer`` is "a" (A is
        better), "b" or "tie", and ``rating`` is NaN.
    """

    query: int | None
    rollout: int
    segment: int | None
    iteration: int
    rating: float
    value: float | None
    source: Source
    kind: QueryKind = "rating"
    other: int | None = None
    answer: str | None = None


def queries_by_kind(queries) -> dict[str, int]:
    """``{"rating": n, "comparison": m}``: how many of ``queries`` (:class:`RatedQuery`) are of each kind."""
    return {kind: sum(q.kind == kind for q in queries) for kind in ("rating", "comparison")}


@dataclass(frozen=True, eq=False)
class AcquisitionPass:
    """One pass of the query loop over the batch.

    Alg. 2 / 3 lines 10-17.

    Attributes
    ----------
    values : ndarray (K, S), the acquisition value (EPD, thesis 4-4-1 / 5-3) of every batch rollout (segment)
        under the model of this pass, after any segment weights.
    nominee : (j, s), batch index and segment index of the arg max (line 11), or of the random draw.
    decision : "asked", "below threshold" (line 12: not above lambda_a) or "already rated" (in D); "random"
        (a random segment query, ``random_segment_fraction``) or "budget spent" (the baselines' budget).
    query : index of the query asked (None when the pass asked nothing).
    pair_values : ndarray (P, S) or None: the acquisition values of the comparison candidates, the pairs
        (i, j), i < j, of the batch in ``numpy.triu_indices(K, 1)`` order (None without comparisons).
        With ``query_cost`` both arrays are values per unit cost.
    kind : "comparison" when the nominee is a pair: then ``nominee`` is (pair index, segment index).
    """

    values: np.ndarray
    nominee: tuple[int, int]
    decision: Decision
    query: int | None
    pair_values: np.ndarray | None = None
    kind: QueryKind = "rating"


@dataclass(frozen=True, eq=False)
class Validation:
    """The noiseless rollout of the policy mean theta_k, scored.

    Thesis 6-1-1: recorded before update k's sampling (and once after the last update), scored by the
    hand-coded return and the reward model.

    ``model_*`` are None for the PI^BB baseline (no model); ``model_segment_*`` (4,) only for the multi GP.
    ``n_queries`` and ``n_rollouts`` count what the learner had used when it was recorded.
    """

    iteration: int
    theta: np.ndarray
    traj: np.ndarray
    true_return: float
    true_segment_returns: np.ndarray
    viapoint_distance: float
    viaplane_sse: float
    n_queries: int
    n_rollouts: int
    model_return: float | None = None
    model_std: float | None = None
    model_segment_returns: np.ndarray | None = None
    model_segment_std: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class UpdateRecord:
    """One policy update k (Alg. 2 / 3 lines 4-21).

    Attributes
    ----------
    iteration : 0-based update k (its queries have ``iteration`` k + 1; its validation is ``history[k]``).
    exploration_std : std of the new samples (Alg. 1 line 20 annealing).
    batch : rollout ids of the batch, the new rollouts first, then the reused ones (PI^BB reuse, facts §4.1).
    reused : (K,) whether each rollout of ``batch`` was reused from the previous batch.
    passes : the passes of the query loop, the last one the pass that ended it (empty without a model).
    queries : positions in ``Learner.queries`` of the ratings received during this update (asked or
        volunteered).
    returns : ndarray (K,), the returns the update used (model returns, or the hand-coded ones for PI^BB).
    weights : ndarray (K,), their PI^BB weights (Alg. 1 lines 13-15); entropy, ess, step_norm: see
        :func:`sarl_lib.pibb.update`.
    kept : ids of the rollouts reused in the next batch, best first.
    """

    iteration: int
    exploration_std: float
    batch: tuple[int, ...]
    reused: tuple[bool, ...]
    passes: tuple[AcquisitionPass, ...]
    queries: tuple[int, ...]
    returns: np.ndarray
    weights: np.ndarray
    entropy: float
    ess: float
    step_norm: float
    kept: tuple[int, ...]


@dataclass(frozen=True)
class TrialResult:
    """Outcome of one learning run and its records.

    The measures of thesis Tables 6-2 ... 6-7.

    ``n_queries`` includes the initial demonstrations (8 single, 32 multi), as the thesis counts them;
    ``queries``, ``history`` and ``updates`` are the learner's records (:mod:`sarl_lib.records`).
    """

    config: dict[str, Any]
    final_traj: np.ndarray
    viapoint_distance: float
    viaplane_sse: float
    n_queries: int
    n_initial_queries: int
    n_rollouts: int
    queries: tuple[RatedQuery, ...]
    history: tuple[Validation, ...]
    updates: tuple[UpdateRecord, ...] = ()
    model: Any = None

    @property
    def queries_by_kind(self) -> dict[str, int]:
        """Queries of each kind, initial ones included (:func:`queries_by_kind`)."""
        return queries_by_kind(self.queries)

    @staticmethod
    def from_learner(learner) -> "TrialResult":
        """The result of a finished :class:`sarl_lib.learner.Learner`.

        Its records, not its rollouts.
        """
        if not learner.done:
            raise ValueError("the learner has not finished; answer its pending queries first")
        final = learner.history[-1].traj
        return TrialResult(
            config=learner.cfg.to_dict(),
            final_traj=final,
            viapoint_distance=float(viapoint_distance(final)),
            viaplane_sse=float(viaplane_sse(final)),
            n_queries=learner.n_queries,
            n_initial_queries=sum(q.source == "initial" for q in learner.queries),
            n_rollouts=learner.n_rollouts,
            queries=learner.queries,
            history=learner.history,
            updates=learner.updates,
            model=learner.model,
        )
