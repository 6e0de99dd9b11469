"""The numbers of chapter 2's "What this run shows".

For ``notebooks/ch2_policy_learning.ipynb``: PI^BB on the true return beside the PI^BB columns of thesis
Tables 6-2 and 6-4 (thesis Section 2, 6-3-1, 6-3-2)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from sarl_lib.report.tables import versus_thesis


@dataclass(frozen=True)
class Versus:
    """One measure: this run's mean ± std beside the thesis's.

    One measure, this run's mean ± std beside the thesis's; ``ratio`` = mean / thesis mean, ``z`` the
    difference in standard errors (:func:`sarl_lib.report.tables.versus_thesis`, 20 thesis runs)."""

    mean: float
    std: float
    thesis_mean: float
    thesis_std: float
    ratio: float
    z: float


@dataclass(frozen=True)
class BaselineFindings:
    """The PI^BB baseline's measures beside Tables 6-2 and 6-4.

    ``viapoint``: viapoint distance [m] on the viapoint task (Table 6-2); ``both_viapoint`` and
    ``both_sse`` (viaplane SSE over samples 600-800 [m²]) on the viapoint + viaplane task (Table 6-4);
    ``n_rollouts`` per run on the viapoint task."""

    viapoint: Versus
    both_viapoint: Versus
    both_sse: Versus
    n_rollouts: float


def _versus(ours: Mapping[str, Any], key: str, n: int, thesis: Mapping[str, Any], thesis_key: str) -> Versus:
    mean, std = ours[f"{key}_mean"], ours[f"{key}_std"]
    t_mean, t_std = thesis[f"{thesis_key}_mean"], thesis[f"{thesis_key}_std"]
    return Versus(mean, std, t_mean, t_std, *versus_thesis(mean, std, n, t_mean, t_std))


def baseline_findings(
    summaries: Mapping[str, Mapping[str, Any]], thesis: Mapping[str, Any], n_trials: int
) -> BaselineFindings:
    """The PI^BB baseline of both tasks against the thesis's columns.

    :class:`BaselineFindings` of ``summaries`` (per task, "viapoint" and "viapoint_viaplane", the
    :func:`sarl_lib.runs.measures.extended_summary` of ``n_trials`` PI^BB runs) against ``thesis``
    (:func:`sarl_lib.runs.params.thesis_values`: the "pibb" columns of "table-6-2" and "table-6-4")."""
    vp, vpp = summaries["viapoint"], summaries["viapoint_viaplane"]
    t62, t64 = thesis["table-6-2"]["columns"]["pibb"], thesis["table-6-4"]["columns"]["pibb"]
    return BaselineFindings(
        viapoint=_versus(vp, "viapoint_distance", n_trials, t62, "viapoint_distance"),
        both_viapoint=_versus(vpp, "viapoint_distance", n_trials, t64, "viapoint_distance"),
        both_sse=_versus(vpp, "viaplane_sse_summary", n_trials, t64, "viaplane_sse"),
        n_rollouts=vp["n_rollouts"],
    )
