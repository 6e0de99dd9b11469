"""Figures of the reward model (thesis Chapters 3-5, Section 6-3-1), and the data they show: one name for
the notebooks, the functions in the modules of their responsibility.

* :mod:`sarl_lib.figures.segments` -- rollouts and ratings as initial demonstrations, time segments and
  their features (thesis Fig. 5-1), the return against each feature (thesis 3-2);
* :mod:`sarl_lib.figures.gp_fit` -- reward-model layouts (thesis 5-1, 5-2), a fitted GP and the relevance of
  its inputs, the bounded ML-II searches side by side (thesis 4-3-3);
* :mod:`sarl_lib.figures.acquisition` -- expected policy divergence for one batch, pass by pass, from the
  learner's record of the update (thesis 4-4-1, 5-3, Fig. 4-2);
* :mod:`sarl_lib.figures.convergence` -- the model's return against a reference per policy update (thesis
  Figs. 6-5 / 6-6) and the segment GPs' reward surfaces (thesis Fig. 6-7);
* :func:`trajectories_figure` (:mod:`sarl_lib.figures.trajectories`) -- final rollouts of single runs.

Figure functions return a :class:`matplotlib.figure.Figure` (save it with
:func:`sarl_lib.figures.trajectories.save`).
"""

from __future__ import annotations

from typing import Sequence

from sarl_lib.figures.acquisition import (
    EPDBreakdown,
    EPDRound,
    EPDWalkthrough,
    epd_breakdown,
    epd_figure,
    epd_walkthrough,
    segment_epd_figure,
)
from sarl_lib.figures.convergence import (
    convergence_figure,
    expert_convergence_figure,
    reward_surfaces_figure,
    surface_grid,
)
from sarl_lib.figures.gp_fit import (
    bound_sides,
    compare_searches,
    gp_fit_figure,
    hyperparameter_rows,
    model_layout,
)
from sarl_lib.figures.segments import (
    correlations,
    exploration_rollouts,
    input_spread,
    linear_r2,
    rate,
    return_vs_features_figure,
    segment_bounds,
    segmentation_figure,
)
from sarl_lib.figures.trajectories import trajectories_figure

__all__: Sequence[str] = (
    "exploration_rollouts",
    "rate",
    "segment_bounds",
    "segmentation_figure",
    "return_vs_features_figure",
    "correlations",
    "input_spread",
    "linear_r2",
    "model_layout",
    "gp_fit_figure",
    "EPDBreakdown",
    "epd_breakdown",
    "EPDRound",
    "EPDWalkthrough",
    "epd_walkthrough",
    "epd_figure",
    "segment_epd_figure",
    "compare_searches",
    "bound_sides",
    "hyperparameter_rows",
    "convergence_figure",
    "expert_convergence_figure",
    "surface_grid",
    "reward_surfaces_figure",
    "trajectories_figure",
)
