"""The numbers of chapter 5's "What this run shows".

For ``notebooks/ch5_segmented_arl.ipynb``: segmented EPD over one batch (thesis 5-3, Alg. 3 line 11) and
one run of each learner beside thesis Table 6-2 (6-3-1, Figs. 6-5 to 6-7)."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Any, Mapping

from sarl_lib.report.tables import in_thesis_stds


@dataclass(frozen=True)
class SegmentEPDFindings:
    """The first pass over the batch of the multi-GP learner's first active query (segments 1-based).

    ``segment_max_epd`` and ``segment_max_std``: per segment the largest EPD and predictive std σ_s over the
    batch; the nominee, ``segment`` of rollout ``rollout`` (learner's id) with ``epd``; ``tol`` (λ_a);
    ``n_asked`` segments asked in this batch; ``last_reason`` and ``last_max_epd`` of the pass that ended
    it."""

    segment_max_epd: tuple[float, ...]
    segment_max_std: tuple[float, ...]
    segment: int
    rollout: int
    epd: float
    tol: float
    n_asked: int
    last_reason: str
    last_max_epd: float


def segment_epd_findings(walk) -> SegmentEPDFindings:
    """The segmented EPD of a multi-GP learner's first active query.

    :class:`SegmentEPDFindings` of ``walk`` (a :class:`sarl_lib.runs.walkthrough.EPDWalkthrough` of a
    multi-GP learner: breakdown arrays ``epd (K, S)`` and ``seg_std (K, S)``, S = 4 segments)."""
    br = walk.rounds[0].breakdown
    j, s = br.nominee()
    return SegmentEPDFindings(
        segment_max_epd=tuple(float(v) for v in br.epd.max(axis=0)),
        segment_max_std=tuple(float(v) for v in br.seg_std.max(axis=0)),
        segment=s + 1,
        rollout=walk.rollout_ids[j],
        epd=float(br.epd[j, s]),
        tol=walk.tol,
        n_asked=sum(r.asked is not None for r in walk.rounds),
        last_reason=walk.rounds[-1].reason,
        last_max_epd=float(walk.rounds[-1].breakdown.epd.max()),
    )


@dataclass(frozen=True)
class LearnerRun:
    """One run of a learner beside its column of Table 6-2.

    ``viapoint_distance`` [m], ``z`` (its distance from the thesis's mean in thesis standard deviations),
    ``n_queries`` (all) and ``n_active`` (during learning, iteration > 0), ``gap`` (model minus true return of
    the last validation rollout); the thesis's ``thesis_distance_mean``, ``thesis_distance_std``,
    ``thesis_queries`` and ``thesis_active`` (its mean queries less the initial ones)."""

    viapoint_distance: float
    z: float
    n_queries: Any
    n_active: int
    gap: float
    thesis_distance_mean: float
    thesis_distance_std: float
    thesis_queries: Any
    thesis_active: float


@dataclass(frozen=True)
class OneRunFindings:
    """Both learners' single runs beside Table 6-2.

    ``single`` and ``multi`` (:class:`LearnerRun`); ``segment_counts``: the multi GP's active queries per
    segment, ``((segment (1-based), count), ...)`` in segment order; ``single_noise_mean`` = σ/2, the mean of
    the single-GP expert's σ·U(0, 1) noise."""

    single: LearnerRun
    multi: LearnerRun
    segment_counts: tuple[tuple[int, int], ...]
    single_noise_mean: float


def _active(run) -> list:
    return [q for q in run.queries if q.iteration > 0]


def _learner_run(run, column: Mapping[str, Any]) -> LearnerRun:
    mean, std = column["viapoint_distance_mean"], column["viapoint_distance_std"]
    return LearnerRun(
        run.viapoint_distance,
        in_thesis_stds(run.viapoint_distance, mean, std),
        run.n_queries,
        len(_active(run)),
        run.history[-1].model_return - run.history[-1].true_return,
        mean,
        std,
        column["n_queries_mean"],
        column["n_queries_mean"] - column["n_initial_queries"],
    )


def one_run_findings(
    runs: Mapping[str, Any], columns: Mapping[str, Any], sigma_single: float
) -> OneRunFindings:
    """One run of each learner beside the thesis's Table 6-2.

    :class:`OneRunFindings` of ``runs`` ("single", "multi": a :class:`sarl_lib.records.TrialResult` each, with
    ``viapoint_distance``, ``n_queries``, ``queries`` (records with ``iteration``, ``segment`` 0-based) and
    ``history`` (records with ``model_return``, ``true_return``)) beside ``columns`` (the "columns" of thesis
    Table 6-2: "single_gp", "multi_gp"); ``sigma_single`` the single-GP expert's noise scale σ."""
    counts = Counter(int(q.segment) + 1 for q in _active(runs["multi"]))
    return OneRunFindings(
        _learner_run(runs["single"], columns["single_gp"]),
        _learner_run(runs["multi"], columns["multi_gp"]),
        tuple(sorted(counts.items())),
        sigma_single / 2,
    )
