"""Chapter 8: the thesis's open questions (Section 7-3 and one flagged number of Table 6-2) as experiments.

Three questions, each a set of *variants* of a chapter-6 configuration run with the same seeds:

1. remedies for the segmented acquisition's focus on one segment (multi GP, viapoint + viaplane task with
   and without variance features): random segment queries at one or two fractions, the computer expert's
   segment weights, the computer expert's interrupts (volunteered ratings);
2. acquisition baselines on the viapoint task, single and multi GP: random queries and maximum predictive
   variance, each with EPD's mean number of queries per policy update (:func:`matched_schedule`);
3. Table 6-2's single GP with the hyperparameter search capped at 100 likelihood evaluations, as the
   original's gpml ``minimize`` (length -100, facts §6.3), against the search run to the optimum.

The thesis's method (EPD, search to the optimum) is the ``"thesis"`` variant of every question: the very
trials of chapter 6 (same config, expert, trial function and seeds: read from the trial cache).

Variants that need more than :func:`sarl_lib.learner.run_trial` -- interrupts and the capped search -- run
with :func:`run_plan`, whose expert is a :class:`Plan` (the computer expert plus what the trial does
differently), so that those settings are part of each trial's cache key.
"""
from __future__ import annotations

import contextlib
import dataclasses
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence

import numpy as np

from sarl_lib import acquisition, gp_search, seeding
from sarl_lib.learner import Learner, LearnerConfig, Query, TrialResult, run_trial
from sarl_lib.runs import trials as experiments

QUESTIONS = {
    "remedies": "Do random segment queries, expert segment weights or expert interrupts lower the multi GP's "
                "focus on one segment (thesis 7-3), and at what cost in queries and accuracy?",
    "baselines": "Does EPD earn its keep: is it more accurate than random queries and maximum predictive "
                 "variance at equal numbers of queries (viapoint task)?",
    "search": "Does stopping the hyperparameter search after 100 likelihood evaluations, as the original did, "
              "bring the single GP's query count of Table 6-2 (above the thesis's in chapter 6) to the thesis's 20.5 ± 3.8?",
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
        batch's worst segment (:func:`sarl_lib.acquisition.interrupt_choice`); 0 = never.
    gp_max_evals : cap on likelihood evaluations per hyperparameter search (:func:`capped_search`); 0 = none.
    """

    expert: Any
    interrupt_probability: float = 0.0
    gp_max_evals: int = 0

    def rate(self, query, *, rng: np.random.Generator) -> float:
        return self.expert.rate(query, rng=rng)


@dataclass(frozen=True)
class PlanResult(TrialResult):
    """A :class:`~sarl_lib.learner.TrialResult` with the counts of a :class:`Plan` trial: volunteered ratings,
    hyperparameter searches and those that the cap stopped."""

    n_volunteered: int = 0
    n_searches: int = 0
    n_searches_capped: int = 0


@contextlib.contextmanager
def capped_search(max_evals: int, counts: list | None = None) -> Iterator[None]:
    """Within the block, every :func:`sarl_lib.gp_search.fit` evaluates the likelihood at most ``max_evals`` times
    (0: unchanged). ``counts`` gets ``(n_evals, capped)`` of every search.

    The trust-region search evaluates once at its start and once per step, so ``max_iter = max_evals - 1``
    steps bound it to ``max_evals`` evaluations (one start, no restarts; other settings are refused). This
    caps the project's bounded search, in its own code path, until the library's search takes a cap of its
    own; it patches ``sarl_lib.gp_search.fit`` for the duration of the block in this process only.
    """
    if not max_evals:
        yield
        return
    if max_evals < 2:
        raise ValueError(f"gp_max_evals must be 0 (no cap) or >= 2; got {max_evals!r}")
    original = gp_search.fit

    def fit(X, y, *, rng, method="trust-region-cvxpy", n_restarts=0, **kwargs):
        if method != "trust-region-cvxpy" or n_restarts:
            raise ValueError(f"capped_search caps the trust-region search without restarts; got method={method!r}, "
                             f"n_restarts={n_restarts!r}")
        res = original(X, y, rng=rng, method=method, n_restarts=0, max_iter=max_evals - 1, **kwargs)
        if counts is not None:
            counts.append((res.n_evals, res.n_qp_solves >= max_evals - 1))
        return res

    gp_search.fit = fit
    try:
        yield
    finally:
        gp_search.fit = original


def run_plan(cfg: LearnerConfig, plan: Plan) -> PlanResult:
    """One trial of ``cfg`` answered by ``plan.expert``, with its interrupts and search cap.

    Interrupts: whenever the learner asks its first query of a policy update, the expert draws (stream
    ``interrupt``) whether to interrupt and, if so, volunteers its rating of the batch's worst unrated
    segment (:meth:`sarl_lib.learner.Learner.volunteer`) before answering; the volunteered rating's noise
    also comes from the ``interrupt`` stream, so the ratings of the asked queries are those of the plain
    run. The expert can only interrupt when the learner stops to ask, as a person in the rating window.
    """
    counts: list = []
    with capped_search(plan.gp_max_evals, counts):
        if not plan.interrupt_probability:
            res = run_trial(cfg, plan.expert)
        else:
            res = TrialResult.from_learner(_interrupted(cfg, plan))
    fields = {f.name: getattr(res, f.name) for f in dataclasses.fields(TrialResult)}
    return PlanResult(**fields, n_volunteered=sum(q.get("how") == "volunteer" for q in res.queries),
                      n_searches=len(counts), n_searches_capped=sum(c for _, c in counts))


def _interrupted(cfg: LearnerConfig, plan: Plan) -> Learner:
    learner = Learner(cfg)
    rng, irng = seeding.stream(cfg.seed, "expert"), seeding.stream(cfg.seed, "interrupt")
    segmented, seen = cfg.reward == "multi", 0
    while (query := learner.ask()) is not None:
        if query.iteration > seen:
            seen = query.iteration
            batch = learner.batch
            done = {(r["rollout"], r["segment"]) for r in learner.rated} | {(query.rollout_id, query.segment)}
            segs = range(4) if segmented else [None]
            rated = np.array([[(r.id, s) in done for s in segs] for r in batch], bool)
            pick = acquisition.interrupt_choice(np.stack([r.traj for r in batch]), cfg.task, segmented=segmented,
                                                probability=plan.interrupt_probability, rng=irng, rated=rated)
            if pick is not None:
                rollout = batch[pick[0]]
                offer = Query(-1, rollout.id, pick[1], query.iteration, rollout.traj)
                learner.volunteer(rollout.id, pick[1], plan.rate(offer, rng=irng))
        learner.tell(plan.rate(query, rng=rng))
    return learner


# -- variants ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Variant:
    """One arm of a question: a name, a label, the learner config and expert, and the trial function."""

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

    def spec(self, n_trials: int, master_seed: int) -> experiments.Spec:
        return experiments.Spec(self.cfg, self.expert, n_trials, master_seed, self.spec_name)


def remedy_variants(group: str, cfg: LearnerConfig, expert: Any, *, fractions: Sequence[float],
                    weight_floor: float, interrupt_probability: float) -> list[Variant]:
    """Question 1 for one multi-GP configuration: the thesis's EPD, EPD with random segment queries at each
    of ``fractions``, EPD weighted by the computer expert's segment weights, and EPD with interrupts."""
    out = [Variant("remedies", group, "thesis", "EPD (thesis)", cfg, expert)]
    for f in fractions:
        out.append(Variant("remedies", group, f"random{f:g}", f"EPD + {f:.0%} random segment queries",
                           dataclasses.replace(cfg, random_segment_fraction=float(f)), expert))
    w = acquisition.computer_segment_weights(cfg.task, weight_floor)
    out.append(Variant("remedies", group, "weights", f"EPD x expert weights {list(w)}",
                       dataclasses.replace(cfg, segment_weights=w), expert))
    out.append(Variant("remedies", group, "interrupts", f"EPD + expert interrupts (p = {interrupt_probability:g} per update)",
                       cfg, Plan(expert, interrupt_probability=float(interrupt_probability)), run_plan))
    return out


def baseline_variants(group: str, cfg: LearnerConfig, expert: Any, schedule: Sequence[int]) -> list[Variant]:
    """Question 2 for one configuration: the thesis's EPD, random queries and maximum predictive variance,
    the last two with ``schedule`` (queries per policy update, :func:`matched_schedule`)."""
    sched = tuple(int(n) for n in schedule)
    what = "rollout and segment" if cfg.reward == "multi" else "rollout"
    return [Variant("baselines", group, "thesis", "EPD (thesis)", cfg, expert),
            Variant("baselines", group, "random", f"random {what}, EPD's query count",
                    dataclasses.replace(cfg, acquisition="random", query_schedule=sched), expert),
            Variant("baselines", group, "max_variance", f"maximum predictive variance, EPD's query count",
                    dataclasses.replace(cfg, acquisition="max_variance", query_schedule=sched), expert)]


def search_variants(group: str, cfg: LearnerConfig, expert: Any, max_evals: int) -> list[Variant]:
    """Question 3: the thesis's method (search to the optimum) and the search capped at ``max_evals``."""
    return [Variant("search", group, "thesis", "search to the optimum (as chapter 6)", cfg, expert),
            Variant("search", group, f"cap{max_evals}", f"search stopped after {max_evals} likelihood evaluations",
                    cfg, Plan(expert, gp_max_evals=int(max_evals)), run_plan)]


def matched_schedule(results: Sequence[Any], n_updates: int) -> tuple[int, ...]:
    """Queries per policy update ``(n_updates,)`` matching EPD's trials ``results``: the mean number of
    active queries of each update over the trials, rounded by largest remainders so that the total is
    the rounded mean of the trials' active queries."""
    counts = np.zeros((len(results), n_updates))
    for i, r in enumerate(results):
        for q in r.queries:
            if q["iteration"] > 0:
                counts[i, q["iteration"] - 1] += 1
    mean = counts.mean(axis=0)
    total = int(round(float(counts.sum(axis=1).mean())))
    base = np.floor(mean).astype(int)
    order = np.argsort(-(mean - base), kind="stable")
    base[order[: total - int(base.sum())]] += 1
    return tuple(int(n) for n in base)


def run_variants(variants: Sequence[Variant], *, n_trials: int, master_seed: int, n_jobs: int = -1,
                 scheduler: str | None = None) -> dict[str, experiments.Trials]:
    """Every variant's trials (cached, parallel: one :func:`~sarl_lib.runs.trials.run_many` per trial
    function), by :attr:`Variant.spec_name`."""
    out: dict[str, experiments.Trials] = {}
    for fn in dict.fromkeys(v.trial_fn for v in variants):
        group = [v for v in variants if v.trial_fn is fn]
        done = experiments.run_many([v.spec(n_trials, master_seed) for v in group], n_jobs=n_jobs,
                                    scheduler=scheduler, trial_fn=fn)
        out.update({t.name: t for t in done})
    return out


# -- measures --------------------------------------------------------------------------------------------------
def trial_measures(result: Any) -> dict[str, Any]:
    """Chapter 6's measures of a trial (:func:`sarl_lib.runs.trials.trial_measures`) and chapter 8's: every
    expert rating (``n_ratings`` = queries + volunteered, initial ones included), how the active ones were
    chosen, each segment's share of them and the focus share (the most-queried segment's), the searches
    the cap stopped, and the validation curves."""
    m = experiments.trial_measures(result)
    active = [q for q in result.queries if q["iteration"] > 0]
    how = [q.get("how", "epd") for q in active]
    seg = m["active_by_segment"]
    total = sum(seg) if seg else 0
    m.update({
        "n_volunteered": how.count("volunteer"), "n_random": how.count("random"),
        "n_ratings": int(result.n_queries) + how.count("volunteer"),
        "segment_shares": [c / total for c in seg] if total else None,
        "focus_share": max(seg) / total if total else None,
        "n_searches": int(getattr(result, "n_searches", 0)),
        "n_searches_capped": int(getattr(result, "n_searches_capped", 0)),
        "curve_viapoint_distance": [float(h["viapoint_distance"]) for h in result.history],
        "curve_viaplane_sse": [float(h["viaplane_sse"]) for h in result.history],
        "curve_n_queries": [int(h["n_queries"]) for h in result.history],
    })
    return m
