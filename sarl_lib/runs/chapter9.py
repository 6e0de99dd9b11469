"""Chapter 9's trials: which feedback buys the most accuracy per query.

Issue 19, items 5 and 6. On the viapoint task (Table 6-2's setting, chapter 6's ``viapoint_computer``) and on
viapoint + viaplane (Table 6-4's, ``viaplane_computer``), single and multi GP, chapter 6's seeds, four
*variants* of chapter 6's learner (:data:`VARIANTS`):

* ``ratings``: ratings only, exactly chapter 6's trials (same config, expert, trial function and seeds: read
  from the trial cache, as chapter 8's thesis variants);
* ``comparisons``: comparison queries only, the initial demonstrations too
  (``LearnerConfig.feedback = "comparisons"``);
* ``mixed``: EPD chooses between the rating and the comparison candidates of each pass
  (``feedback = "mixed"``);
* ``mixed_cost``: mixed, EPD divided by the cost of the query's type (``query_cost``), the costs of
  :func:`query_costs` relative to a rating's, so that lambda_a keeps its meaning for a rating.

Every variant is answered by chapter 6's computer expert (its comparisons with the documented default probit
noise, :class:`sarl_lib.experts.ExpertConfig`) through :func:`sarl_lib.learner.run_trial`, which dispatches on
the query's kind.

Measures per trial (:func:`trial_measures`): chapter 6's, queries by kind, the effort under
:func:`query_costs`, and the queries until the noiseless validation rollout first comes within
``target`` (1 cm) of the viapoint (:func:`queries_to_target`; a trial that never does is *censored* at its
total queries).
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from sarl_lib import paths, records
from sarl_lib.learner import LearnerConfig
from sarl_lib.rating import catalogue, compare
from sarl_lib.runs import measures, trials

QUESTION = (
    "Which feedback buys the most accuracy per query: ratings (the thesis), comparisons, or both with EPD "
    "choosing the type?"
)
#: The variants of every (experiment, reward model), in table order: name -> label.
VARIANTS = {
    "ratings": "ratings only (chapter 6)",
    "comparisons": "comparisons only",
    "mixed": "mixed (EPD chooses the type)",
    "mixed_cost": "mixed, EPD per unit cost",
}
#: Query kinds (``Query.kind``), in the order of ``LearnerConfig.query_cost``.
KINDS = ("rating", "comparison")
#: The chapter-6 experiments of chapter 9 and the table (table-9-N) of each.
EXPERIMENTS = {"viapoint_computer": 1, "viaplane_computer": 2}
MODELS = ("single", "multi")


# -- the costs of a query ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Costs:
    """Cost of one query per kind, and where the numbers come from.

    Attributes
    ----------
    rating, comparison : cost of one rating (whole trajectory or segment) and of one comparison [s].
    source : where they come from, e.g. "assumption (params/ch9_feedback.yaml assumed_cost)".
    assumed : True while they are an assumption, not a measurement (tables label them so).
    """

    rating: float
    comparison: float
    source: str
    assumed: bool = True

    def __post_init__(self) -> None:
        for kind in KINDS:
            value = getattr(self, kind)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise ValueError(f"the cost of a {kind} must be a positive number of seconds; got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"the cost of a {kind} must be finite; got {value!r}")

    def of(self, kind: str) -> float:
        """The cost of one query of ``kind`` ("rating" or "comparison")."""
        if kind not in KINDS:
            raise ValueError(f"unknown query kind {kind!r}; expected one of {', '.join(map(repr, KINDS))}")
        return float(getattr(self, kind))

    def relative(self) -> tuple[float, float]:
        """``(1, comparison / rating)``: the ``LearnerConfig.query_cost`` of the cost-aware variant.

        Relative to a rating, so that EPD per unit cost of a rating equals EPD and lambda_a keeps its
        meaning."""
        return 1.0, self.comparison / self.rating

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def query_costs(parameters: Mapping[str, Any], ratings_dir: str | os.PathLike | None = None) -> Costs:
    """The per-kind costs chapter 9 uses, and where they come from.

    The one place the costs are decided: the effort of every trial and the cost-aware variant's
    ``query_cost`` use them. A kind's cost is the median of the seconds per query recorded by the finished
    sessions of ``ratings_dir`` (default :func:`sarl_lib.paths.ratings_dir`; their answers in effect that
    carry ``seconds``, format version 4, :func:`sarl_lib.rating.compare.query_seconds`), pooled over the
    sessions; a kind no finished session timed keeps the parameter ``assumed_cost`` ``[rating, comparison]``
    in seconds, an assumption. ``source`` says which each kind used; ``assumed`` is True while any kind is
    assumed. With no timed session (none ships) the result is exactly the parameter's, so chapter 9's tables
    do not change. ``parameters`` is the chapter's resolved parameters."""
    value = parameters.get("assumed_cost")
    if not isinstance(value, (list, tuple)) or len(value) != len(KINDS):
        raise ValueError(
            f"assumed_cost must be a list of {len(KINDS)} costs [rating, comparison] in seconds; "
            f"got {value!r}"
        )
    assumption = "assumption (parameter assumed_cost of params/ch9_feedback.yaml)"
    pooled, sessions = recorded_seconds(ratings_dir)
    if not any(len(pooled[kind]) for kind in KINDS):
        return Costs(*value, source=assumption)
    costs, sources = [], []
    for kind, assumed in zip(KINDS, value):
        if len(pooled[kind]):
            costs.append(float(np.median(pooled[kind])))
            sources.append(
                f"{kind}: measured, median of {len(pooled[kind])} timed answers in "
                f"{sessions[kind]} finished session(s)"
            )
        else:
            costs.append(assumed)
            sources.append(f"{kind}: {assumption}")
    return Costs(*costs, source="; ".join(sources), assumed=any(not len(pooled[k]) for k in KINDS))


def recorded_seconds(ratings_dir: str | os.PathLike | None = None) -> tuple[dict, dict]:
    """The timed answers of the finished sessions of ``ratings_dir``: ``(kind -> (n,) seconds pooled, kind ->
    number of sessions that timed that kind)``; refused, duplicate and unfinished entries do not count."""
    pooled = {kind: [] for kind in KINDS}
    sessions = dict.fromkeys(KINDS, 0)
    for entry in catalogue.scan(ratings_dir or paths.ratings_dir()):
        if entry.problem or not entry.finished:
            continue
        timed = compare.query_seconds(entry.contents).seconds
        for kind in KINDS:
            pooled[kind].extend(timed[kind].tolist())
            sessions[kind] += bool(len(timed[kind]))
    return {kind: np.asarray(v, float) for kind, v in pooled.items()}, sessions


# -- variants ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Variant:
    """One feedback variant of a chapter-6 configuration.

    ``experiment`` (a chapter-6 run), ``model`` ("single" / "multi"), ``name`` (a key of :data:`VARIANTS`),
    its label, learner config and expert."""

    experiment: str
    model: str
    name: str
    label: str
    cfg: LearnerConfig
    expert: Any

    @property
    def group(self) -> str:
        return f"{self.experiment} {self.model}"

    @property
    def spec_name(self) -> str:
        return f"ch9 {self.group} {self.name}"

    def spec(self, n_trials: int, master_seed: int) -> trials.Spec:
        return trials.Spec(self.cfg, self.expert, n_trials, master_seed, self.spec_name)


def feedback_config(cfg: LearnerConfig, name: str, costs: Costs) -> LearnerConfig:
    """Variant ``name``'s learner: ``cfg`` (chapter 6's) with the feedback the variant asks for.

    "ratings" returns ``cfg`` itself, so its trials are chapter 6's."""
    if name not in VARIANTS:
        raise ValueError(
            f"unknown chapter-9 variant {name!r}; expected one of {', '.join(map(repr, VARIANTS))}"
        )
    if name == "ratings":
        return cfg
    if name == "comparisons":
        return dataclasses.replace(cfg, feedback="comparisons")
    if name == "mixed":
        return dataclasses.replace(cfg, feedback="mixed")
    return dataclasses.replace(cfg, feedback="mixed", query_cost=costs.relative())


def feedback_variants(
    experiment: str,
    model: str,
    cfg: LearnerConfig,
    expert: Any,
    costs: Costs,
    names: Sequence[str] = tuple(VARIANTS),
) -> list[Variant]:
    """The variants ``names`` (default all of :data:`VARIANTS`) of one chapter-6 configuration."""
    return [Variant(experiment, model, n, VARIANTS[n], feedback_config(cfg, n, costs), expert) for n in names]


def run_variants(
    variants: Sequence[Variant],
    *,
    n_trials: int,
    master_seed: int,
    n_jobs: int = -1,
    scheduler: str | None = None,
) -> dict[str, trials.Trials]:
    """Every variant's trials in one pool of workers (cached per trial), by :attr:`Variant.spec_name`
    (:func:`~sarl_lib.runs.trials.run_named`)."""
    specs = [v.spec(n_trials, master_seed) for v in variants]
    return trials.run_named(specs, n_jobs=n_jobs, scheduler=scheduler)


# -- measures ------------------------------------------------------------------------------------------------
def queries_by_kind(result: Any) -> dict[str, int]:
    """How many queries of each kind (:data:`KINDS`) a trial asked, the initial ones included
    (:func:`sarl_lib.records.queries_by_kind` of its records)."""
    counts = records.queries_by_kind(result.queries)
    if sum(counts.values()) != len(result.queries):
        raise ValueError(f"queries of a kind other than {', '.join(KINDS)} in the trial's records")
    return {k: int(counts[k]) for k in KINDS}


def effort(counts: Mapping[str, int], costs: Costs) -> float:
    """The effort of a trial: sum over kinds of queries x cost per query [s]."""
    return float(sum(counts.get(k, 0) * costs.of(k) for k in KINDS))


def queries_to_target(
    distances: Sequence[float], n_queries: Sequence[int], total: int, target: float
) -> tuple[int, bool]:
    """Queries until the validation rollout first comes within ``target`` of the viapoint.

    ``distances[k]`` [m] and ``n_queries[k]`` are validation k's viapoint distance and the queries the
    learner had asked when it was simulated (``Validation.viapoint_distance``, ``.n_queries``; the
    initial demonstrations included). Returns ``(queries, True)`` for the first k with
    ``distances[k] <= target``; a trial that never gets there is *censored*: ``(total, False)``, its total
    queries (a lower bound of the queries it would have needed)."""
    if len(distances) != len(n_queries):
        raise ValueError(f"{len(distances)} distances but {len(n_queries)} query counts")
    for d, q in zip(distances, n_queries):
        if d <= target:
            return int(q), True
    return int(total), False


def value_at_budget(values: Sequence[float], n_queries: Sequence[int], budget: float) -> float:
    """A learning curve read at a query budget.

    The value of the last validation rollout whose learner had asked at most ``budget`` queries
    (``values[k]``, ``n_queries[k]`` per validation, ``n_queries`` non-decreasing): what the trial had
    reached while it had used no more than ``budget`` queries. Before its first validation has that few
    queries, the first validation's value (the policy before any learning, theta = 0)."""
    q = np.asarray(n_queries, float)
    if len(values) != len(q) or not len(q):
        raise ValueError(f"{len(values)} values but {len(q)} query counts (at least one of each needed)")
    if np.any(np.diff(q) < 0):
        raise ValueError("query counts must not decrease along a learning curve")
    k = int(np.searchsorted(q, budget, side="right")) - 1
    return float(values[max(k, 0)])


def curve_at_budgets(values: Sequence[float], n_queries: Sequence[int], budgets: Sequence[float]) -> list:
    """:func:`value_at_budget` at each of ``budgets``: a learning curve against queries."""
    return [value_at_budget(values, n_queries, b) for b in budgets]


def trial_measures(result: Any, *, costs: Costs, target: float) -> dict[str, Any]:
    """Chapter 6's measures of a trial and chapter 9's.

    Chapter 6's (:func:`sarl_lib.runs.measures.trial_measures`), the queries by kind (``n_rating``,
    ``n_comparison``; the initial ones included), the effort under ``costs`` [s], the queries to ``target``
    [m] (:func:`queries_to_target`: ``queries_to_target`` and ``reached_target``) and the validation
    curves (viapoint distance, viaplane SSE 601-800, queries asked) that the learning curves against
    queries are read from."""
    m = measures.trial_measures(result)
    counts = queries_by_kind(result)
    distances = [float(h.viapoint_distance) for h in result.history]
    asked = [int(h.n_queries) for h in result.history]
    q, reached = queries_to_target(distances, asked, int(result.n_queries), target)
    m.update({f"n_{k}": counts[k] for k in KINDS})
    m.update(
        {
            "effort": effort(counts, costs),
            "queries_to_target": q,
            "reached_target": reached,
            "curve_viapoint_distance": distances,
            "curve_viaplane_sse": [float(h.viaplane_sse) for h in result.history],
            "curve_n_queries": asked,
        }
    )
    return m
