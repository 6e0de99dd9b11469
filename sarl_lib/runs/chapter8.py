"""Chapter 8's trials: the thesis's open questions as experiments.

The open questions of Section 7-3 and one flagged number of Table 6-2. Three questions, each a set of
*variants* of a chapter-6 configuration run with the same seeds:

1. remedies for the segmented acquisition's focus on one segment (multi GP, viapoint + viaplane task with
   and without variance features): random segment queries at one or two fractions, the computer expert's
   segment weights, the computer expert's interrupts (volunteered ratings);
2. acquisition baselines on the viapoint task, single and multi GP: random queries and maximum predictive
   variance, each with EPD's mean number of queries per policy update (:func:`matched_rate`);
3. Table 6-2's single GP with the hyperparameter search capped at 100 likelihood evaluations, as the
   original's gpml ``minimize`` (length -100, facts §6.3): ``LearnerConfig.gp_max_evals = 100`` (likelihood
   evaluations per search start), against the search run to the optimum.

The thesis's method (EPD, search to the optimum) is the ``"thesis"`` variant of every question: the very
trials of chapter 6 (same config, expert, trial function and seeds: read from the trial cache).

Interrupts need more than :func:`sarl_lib.learner.run_trial`: they run with :func:`run_plan`, whose expert is
a :class:`Plan` (the computer expert plus its interrupt probability), part of each trial's cache key.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from sarl_lib import experts, seeding, tasks
from sarl_lib.learner import Learner, LearnerConfig, Query, TrialResult, run_trial
from sarl_lib.runs import measures, trials

QUESTIONS = {
    "remedies": "Do random segment queries, expert segment weights or expert interrupts lower the multi GP's "
    "focus on one segment (thesis 7-3), and at what cost in queries and accuracy?",
    "baselines": "Does EPD earn its keep: is it more accurate than random queries and maximum predictive "
    "variance at equal numbers of queries (viapoint task)?",
    "search": "Does stopping the hyperparameter search after 100 likelihood evaluations, as the original "
    "did, "
    "bring the single GP's query count of Table 6-2 (above the thesis's in chapter 6) to the thesis's 20.5 ± "
    "3.8?",
}
#: Table number (table-8-N) of each question.
TABLES = {"remedies": 1, "baselines": 2, "search": 3}


# -- trials with an interrupting expert or a capped search ---------------------------------------------------
@dataclass(frozen=True)
class Plan:
    """The expert of a chapter-8 trial and what the trial does besides answering queries.

    Attributes
    ----------
    expert : the expert answering the learner's queries (a ComputerExpert).
    interrupt_probability : per policy update, the chance that the expert volunteers a rating of the
        batch's worst segment (:func:`interrupt_choice`); 0 = never.
    """

    expert: Any
    interrupt_probability: float = 0.0

    def rate(self, query, *, rng: np.random.Generator) -> float:
        return self.expert.rate(query, rng=rng)


@dataclass(frozen=True)
class PlanResult(TrialResult):
    """A trial result with the counts of a :class:`Plan` trial.

    A :class:`~sarl_lib.learner.TrialResult` with the counts of a :class:`Plan` trial: volunteered ratings,
    hyperparameter searches and those that the cap stopped."""

    n_volunteered: int = 0
    n_searches: int = 0
    n_searches_capped: int = 0


def run_plan(cfg: LearnerConfig, plan: Plan) -> PlanResult:
    """One trial of ``cfg`` answered by ``plan.expert``, with its interrupts.

    Interrupts: whenever the learner asks its first query of a policy update, the expert draws (stream
    ``interrupt``) whether to interrupt and, if so, volunteers its rating of the batch's worst unrated
    segment (:meth:`sarl_lib.learner.Learner.volunteer`) before answering; the volunteered rating's noise
    also comes from the ``interrupt`` stream, so the ratings of the asked queries are those of the plain
    run. The expert can only interrupt when the learner stops to ask, as a person in the rating window.
    """
    learner = _interrupted(cfg, plan) if plan.interrupt_probability else _answered(cfg, plan.expert)
    res = TrialResult.from_learner(learner)
    fields = {f.name: getattr(res, f.name) for f in dataclasses.fields(TrialResult)}
    stops = learner.search_stops
    return PlanResult(
        **fields,
        n_volunteered=sum(q.source == "volunteered" for q in res.queries),
        n_searches=len(stops),
        n_searches_capped=stops.count("max_evals"),
    )


def _answered(cfg: LearnerConfig, expert: Any) -> Learner:
    """:func:`sarl_lib.learner.run_trial`'s loop (the same streams, so the same trial), keeping the
    learner."""
    learner = Learner(cfg)
    rng = seeding.stream(cfg.seed, "expert")
    while (query := learner.ask()) is not None:
        learner.tell(expert.rate(query, rng=rng))
    return learner


def interrupt_choice(
    trajs: np.ndarray,
    task: tasks.TaskConfig,
    *,
    probability: float,
    segmented: bool,
    rng: np.random.Generator,
    rated: np.ndarray | None = None,
) -> tuple[int, int | None] | None:
    """The computer expert's interrupt: which rollout segment, if any.

    The computer expert's interrupt: with ``probability`` (one draw from ``rng``), the rollout index of
    ``trajs (K, 800, 2)`` and the segment with the worst true segment return, skipping pairs marked in
    ``rated (K, S)``; segment None when ``segmented`` is False (the worst whole trajectory). None when it
    does not interrupt or every pair is rated."""
    if not rng.random() < probability:
        return None
    if segmented:
        worst = np.array([tasks.true_segment_returns(t, task) for t in trajs], float)
    else:
        worst = np.array([[tasks.true_return(t, task)] for t in trajs], float)
    if rated is not None:
        worst = np.where(np.asarray(rated, bool), np.inf, worst)
    if not np.isfinite(worst).any():
        return None
    j, s = np.unravel_index(int(np.argmin(worst)), worst.shape)
    return int(j), (int(s) if segmented else None)


def _interrupted(cfg: LearnerConfig, plan: Plan) -> Learner:
    learner = Learner(cfg)
    rng, irng = seeding.stream(cfg.seed, "expert"), seeding.stream(cfg.seed, "interrupt")
    segmented, seen = cfg.reward == "multi", 0
    while (query := learner.ask()) is not None:
        if query.iteration > seen:
            seen = query.iteration
            batch = [learner.rollouts[i] for i in learner.current_batch]
            done = {(q.rollout, q.segment) for q in learner.queries} | {(query.rollout_id, query.segment)}
            segs = range(4) if segmented else [None]
            rated = np.array([[(r.id, s) in done for s in segs] for r in batch], bool)
            pick = interrupt_choice(
                np.stack([r.traj for r in batch]),
                cfg.task,
                segmented=segmented,
                probability=plan.interrupt_probability,
                rng=irng,
                rated=rated,
            )
            if pick is not None:
                rollout = batch[pick[0]]
                offer = Query(-1, rollout.id, pick[1], query.iteration, rollout.traj)
                learner.volunteer(rollout.id, pick[1], plan.rate(offer, rng=irng))
        learner.tell(plan.rate(query, rng=rng))
    return learner


# -- variants ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Variant:
    """One arm of a chapter-8 question.

    One arm of a question: a name, a label, the learner config and expert, and the trial function."""

    question: str
    group: str  # the chapter-6 experiment and reward model it varies, e.g. "viaplane_computer multi"
    name: str
    label: str
    cfg: LearnerConfig
    expert: Any
    trial_fn: Callable = run_trial

    @property
    def spec_name(self) -> str:
        return f"ch8 {self.group} {self.name}"

    def spec(self, n_trials: int, master_seed: int) -> trials.Spec:
        return trials.Spec(self.cfg, self.expert, n_trials, master_seed, self.spec_name)


def remedy_variants(
    group: str,
    cfg: LearnerConfig,
    expert: Any,
    *,
    fractions: Sequence[float],
    weight_floor: float,
    interrupt_probability: float,
) -> list[Variant]:
    """Question 1's variants of one multi-GP configuration.

    Question 1 for one multi-GP configuration: the thesis's EPD, EPD with random segment queries at each
    of ``fractions``, EPD weighted by the computer expert's segment weights, and EPD with interrupts."""
    out = [Variant("remedies", group, "thesis", "EPD (thesis)", cfg, expert)]
    for f in fractions:
        out.append(
            Variant(
                "remedies",
                group,
                f"random{f:g}",
                f"EPD + {f:.0%} random segment queries",
                dataclasses.replace(cfg, random_segment_fraction=float(f)),
                expert,
            )
        )
    w = experts.objective_weights(cfg.task, weight_floor)
    out.append(
        Variant(
            "remedies",
            group,
            "weights",
            f"EPD x expert weights {list(w)}",
            dataclasses.replace(cfg, segment_weights=w),
            expert,
        )
    )
    out.append(
        Variant(
            "remedies",
            group,
            "interrupts",
            f"EPD + expert interrupts (p = {interrupt_probability:g} per update)",
            cfg,
            Plan(expert, interrupt_probability=float(interrupt_probability)),
            run_plan,
        )
    )
    return out


def baseline_variants(group: str, cfg: LearnerConfig, expert: Any, per_update: float) -> list[Variant]:
    """Question 2's variants: EPD, random queries, maximum variance.

    Question 2 for one configuration: the thesis's EPD, random queries and maximum predictive variance,
    the last two with ``per_update`` queries per policy update (:func:`matched_rate`)."""
    what = "rollout and segment" if cfg.reward == "multi" else "rollout"
    return [
        Variant("baselines", group, "thesis", "EPD (thesis)", cfg, expert),
        Variant(
            "baselines",
            group,
            "random",
            f"random {what}, EPD's query count",
            dataclasses.replace(cfg, acquisition="random", queries_per_update=float(per_update)),
            expert,
        ),
        Variant(
            "baselines",
            group,
            "max_variance",
            "maximum predictive variance, EPD's query count",
            dataclasses.replace(cfg, acquisition="max_variance", queries_per_update=float(per_update)),
            expert,
        ),
    ]


def search_variants(group: str, cfg: LearnerConfig, expert: Any, max_evals: int) -> list[Variant]:
    """Question 3's variants: the search to the optimum and the capped one.

    Question 3: the thesis's method (search to the optimum, chapter 6's trials) and the search stopped
    after ``max_evals`` likelihood evaluations per start (``LearnerConfig.gp_max_evals``: the original's
    budget of facts §6.3 on this project's bounded search), run by :func:`run_plan` so the searches the
    budget ended are counted."""
    capped = dataclasses.replace(cfg, gp_max_evals=int(max_evals))
    return [
        Variant("search", group, "thesis", "search to the optimum (as chapter 6)", cfg, expert),
        Variant(
            "search",
            group,
            f"cap{max_evals}",
            f"search stopped after {max_evals} likelihood evaluations",
            capped,
            Plan(expert),
            run_plan,
        ),
    ]


def matched_rate(results: Sequence[Any], n_updates: int) -> float:
    """Queries per policy update matching EPD's trials.

    Queries per policy update matching EPD's trials ``results``: their mean number of active queries over
    ``n_updates`` (the learner rounds it stochastically per update, ``LearnerConfig.queries_per_update``)."""
    return float(np.mean([sum(q.iteration > 0 for q in r.queries) for r in results])) / n_updates


def run_variants(
    variants: Sequence[Variant],
    *,
    n_trials: int,
    master_seed: int,
    n_jobs: int = -1,
    scheduler: str | None = None,
) -> dict[str, trials.Trials]:
    """Every variant's trials (cached, parallel: :func:`~sarl_lib.runs.trials.run_named`, one pool per trial
    function), by :attr:`Variant.spec_name`."""
    specs = [v.spec(n_trials, master_seed) for v in variants]
    fns = [v.trial_fn for v in variants]
    return trials.run_named(specs, trial_fns=fns, n_jobs=n_jobs, scheduler=scheduler)


# -- measures ------------------------------------------------------------------------------------------------
def trial_measures(result: Any) -> dict[str, Any]:
    """Chapter 6's and chapter 8's measures of one trial.

    Chapter 6's measures of a trial (:func:`sarl_lib.runs.measures.trial_measures`) and chapter 8's: every
    expert rating (``n_ratings``: every rating the learner used, asked and volunteered, initial ones included;
    the learner's ``n_queries`` already counts the volunteered ones), how the active ones were
    chosen, each segment's share of them and the focus share (the most-queried segment's), the searches
    the cap stopped, and the validation curves."""
    m = measures.trial_measures(result)
    active = [q for q in result.queries if q.iteration > 0]
    how = [q.source for q in active]
    seg = m["active_by_segment"]
    total = sum(seg) if seg else 0
    m.update(
        {
            "n_volunteered": how.count("volunteered"),
            "n_random": how.count("random"),
            "n_ratings": int(result.n_queries),
            "segment_shares": [c / total for c in seg] if total else None,
            "focus_share": max(seg) / total if total else None,
            "n_searches": int(getattr(result, "n_searches", 0)),
            "n_searches_capped": int(getattr(result, "n_searches_capped", 0)),
            "curve_viapoint_distance": [float(h.viapoint_distance) for h in result.history],
            "curve_viaplane_sse": [float(h.viaplane_sse) for h in result.history],
            "curve_n_queries": [int(h.n_queries) for h in result.history],
        }
    )
    return m
