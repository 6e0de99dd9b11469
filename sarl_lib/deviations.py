"""Switches for the points where the thesis and the original code differ and no option exists yet.

Chapter 10 ablates every decision of the report's table "Where the thesis and the original code differ"
(``params/conclusions.yaml``) that can move a number. Most have a configuration field already (the
rating noise and its level: :class:`sarl_lib.experts.ExpertConfig`; lambda_a: ``LearnerConfig.tol``; the
singularity penalty: :class:`sarl_lib.tasks.TaskConfig`; the controller quirk and the 1 mm IK:
:class:`sarl_lib.sim.config.ArmConfig`; the hyperparameter search: ``LearnerConfig.gp_method``). The rest live
here, in two frozen dataclasses held by one ``config.added`` field each (``LearnerConfig.deviations``,
``ExpertConfig.deviations``): every default is the behaviour from before the switch existed, so a default
instance changes no stored config, cache key or number.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from sarl_lib import config


@dataclass(frozen=True)
class LoopDeviations:
    """The learner's side of the differences.

    Attributes
    ----------
    query_loop : "thesis" (Alg. 2/3 lines 11-17: the arg max over the whole batch; stop when it is rated
        already or not above lambda_a) or "next_candidate" (the original, facts §5.3: a queried rollout
        leaves the candidate list and the loop goes on with the arg max over the rest, stopping when that
        one is rated already, not above lambda_a, or no candidate is left; the divergence is still taken
        over the whole batch, facts §5.4).
    sigma_points : "predictive" (m +- s with s the predictive std including the likelihood noise: the
        original, facts §5.4, §9.4 item 10) or "latent" (s the std of the latent function, without the
        noise: the thesis's "posterior mean +- variance", 4-4-1, read as the posterior of f).
    in_demonstrations : when a (rollout, segment) of the batch counts as "already in D" for the query loop:
        "per_segment" (that segment is rated: the thesis, Alg. 3 line 12) or "any_segment" (any segment of
        the rollout is rated: the original, facts §5.6; the same for the single GP).
    """

    query_loop: Literal["thesis", "next_candidate"] = "thesis"
    sigma_points: Literal["predictive", "latent"] = "predictive"
    in_demonstrations: Literal["per_segment", "any_segment"] = "per_segment"

    def __post_init__(self) -> None:
        config.check_literals(self)


def candidate_values(devs: LoopDeviations, values: np.ndarray, queried: Sequence[int]) -> np.ndarray | None:
    """The acquisition values ``(K, S)`` the query loop takes its arg max over.

    ``values`` itself for the thesis's loop; for "next_candidate" a copy with the rows of the batch indices
    ``queried`` in this update at -inf (they left the candidate list), or None when no candidate is left.
    """
    if devs.query_loop == "thesis":
        return values
    if len(set(queried)) >= len(values):
        return None
    out = np.array(values, float)
    out[list(queried)] = -np.inf
    return out


def in_demonstrations(devs: LoopDeviations, rated: np.ndarray) -> np.ndarray:
    """ "Already in D" ``(K, S)`` of the batch from the per-segment ``rated (K, S)``: itself, or with
    "any_segment" every segment of a rollout marked once any one of them is rated (facts §5.6)."""
    if devs.in_demonstrations == "per_segment":
        return rated
    return np.repeat(np.asarray(rated, bool).any(axis=1, keepdims=True), np.shape(rated)[1], axis=1)


@dataclass(frozen=True)
class ExpertDeviations:
    """The computer expert's side of the differences.

    Attributes
    ----------
    objectiveless_segments : "exact" (a segment without an objective term is rated exactly 0, no noise:
        the original's segmented experts, facts §2.3, §9.2 item 6) or "noisy" (it gets the same rating
        noise as the others, as the thesis's R_E = R_true + noise, 6-1-1, reads).
    """

    objectiveless_segments: Literal["exact", "noisy"] = "exact"

    def __post_init__(self) -> None:
        config.check_literals(self)
