"""The numbers of chapter 1's "What this run shows".

For ``notebooks/ch1_introduction.ipynb``: Fig. 1-1, PI^BB on the bare viapoint return, and the detours it
finds (thesis Section 1, Fig. 1-1); and the initial rollout against the original implementation's (Figs.
1-2, 1-3)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from sarl_lib import tasks
from sarl_lib.runs import measures

#: Columns of the notebook's detour table (``report/tables/ch1-detour``) that :func:`detour_findings` reads.
VIAPOINT_DISTANCE = "viapoint distance [m]"
RATIO = "path / straight path via viapoint"
EXCURSION = "height excursion before t = 3 s [m]"
GOAL_DISTANCE = "distance to goal at t = 8 s [m]"
#: An excursion above this [m] counts as leaving the band between the start and viapoint heights.
EXCURSION_LIMIT = 0.01


@dataclass(frozen=True)
class DetourFindings:
    """What the runs of Fig. 1-1 show, in metres unless a ratio.

    ``median_viapoint_distance``; ``median_ratio`` and ``max_ratio`` of path length over ``shortest`` (the
    straight path start -> viapoint -> goal); ``n_excursion`` runs of ``n_runs`` leave the height band by more
    than :data:`EXCURSION_LIMIT` before the viapoint sample, by up to ``max_excursion``;
    ``mean_goal_distance`` at t = 8 s; ``initial_ratio`` and ``initial_viapoint_distance`` of the initial
    policy theta = 0."""

    n_runs: int
    median_viapoint_distance: float
    median_ratio: float
    max_ratio: float
    shortest: float
    n_excursion: int
    max_excursion: float
    mean_goal_distance: float
    initial_ratio: float
    initial_viapoint_distance: float


def detour_findings(detour, initial: np.ndarray, shortest: float) -> DetourFindings:
    """The numbers of Fig. 1-1's detours, from the detour table.

    :class:`DetourFindings` of the detour table ``detour`` (a DataFrame, one row per run, with the columns
    :data:`VIAPOINT_DISTANCE`, :data:`RATIO`, :data:`EXCURSION`, :data:`GOAL_DISTANCE`), the initial rollout
    ``initial (800, 2)`` and the length ``shortest`` [m] of the straight path start -> viapoint -> goal."""
    ratio, excursion = detour[RATIO], detour[EXCURSION]
    return DetourFindings(
        n_runs=len(detour),
        median_viapoint_distance=float(detour[VIAPOINT_DISTANCE].median()),
        median_ratio=float(ratio.median()),
        max_ratio=float(ratio.max()),
        shortest=float(shortest),
        n_excursion=int((excursion > EXCURSION_LIMIT).sum()),
        max_excursion=float(excursion.max()),
        mean_goal_distance=float(detour[GOAL_DISTANCE].mean()),
        initial_ratio=measures.path_length(initial) / shortest,
        initial_viapoint_distance=float(tasks.viapoint_distance(initial)),
    )


@dataclass(frozen=True)
class InitialPolicyFindings:
    """The initial rollout beside the original implementation's (facts §10.1).

    The initial rollout (theta = 0) against the original implementation's (facts §10.1), as relative
    differences |this / original - 1|: ``viapoint`` (squared viapoint distance), ``viaplane`` (viaplane SSE,
    samples 601-800) and ``viaplane_fixed`` (against the original with its gravity bug fixed, whose viaplane
    SSE [m²] is ``original_viaplane_fixed``)."""

    viapoint: float
    viaplane: float
    viaplane_fixed: float
    original_viaplane_fixed: float


def initial_policy_findings(
    viapoint_sq_distance: float, viaplane_sse: float, original: Mapping[str, float]
) -> InitialPolicyFindings:
    """The initial rollout's two terms against the original's.

    :class:`InitialPolicyFindings` of this project's initial squared viapoint distance [m²] and viaplane
    SSE [m²] against ``original`` (``params.thesis_values("original-figures")``:
    ``initial_viapoint_sq_distance``, ``initial_viaplane_sse`` and the same with ``_gravity_fixed``)."""
    fixed = original["initial_viaplane_sse_gravity_fixed"]
    return InitialPolicyFindings(
        abs(viapoint_sq_distance / original["initial_viapoint_sq_distance"] - 1),
        abs(viaplane_sse / original["initial_viaplane_sse"] - 1),
        abs(viaplane_sse / fixed - 1),
        fixed,
    )
