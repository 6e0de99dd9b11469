"""The configuration of a learning run (:class:`LearnerConfig`) and the simulator's signature.

Everything that decides a run of :class:`sarl_lib.learner.Learner` (thesis Alg. 2 / 3 and the options
beyond the thesis, thesis 7-3 and chapter 9); :mod:`sarl_lib.learner` re-exports both names.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Literal

import numpy as np

from sarl_lib import config, dmp, pibb, reward_models, tasks
from sarl_lib.sim import ArmConfig

#: A simulator: DMP parameters ``thetas (n, 2, n_basis)`` and the config -> tool trajectories ``(n, 800, 2)``.
Simulator = Callable[[np.ndarray, "LearnerConfig"], np.ndarray]


@dataclass(frozen=True, kw_only=True)
class LearnerConfig:
    """Everything that decides a learning run.

    Attributes
    ----------
    task : the task and its objective weights (thesis 6-1-1).
    reward : "single" (Alg. 2 with the grouped-feature GP, thesis 5-1), "multi" (Alg. 3, one GP per
        segment, thesis 5-2) or "true" (PI^BB on the hand-coded return: the thesis's RL baseline).
    variance_features : add each segment's variance of x and y to the features (thesis 6-5).
    tol : EPD threshold lambda_a (Alg. 2/3 line 12).
    n_initial : initial demonstrations D_0, rated whole (single) or per segment (multi).
    gp_method, gp_restarts : hyperparameter search (see :func:`sarl_lib.gp_search.fit`).
    gp_max_iter : iterations per start of the search (None: :func:`sarl_lib.gp_search.fit`'s default).
    gp_max_evals : likelihood evaluations per start of the search (None: no cap; the original capped its
        searches at 100, facts §6.3).
    seed : the trial's seed; spawned into named streams (:mod:`sarl_lib.seeding`).
    acquisition : how the query loop picks a rollout (segment) of the batch: "epd" (thesis 4-4-1 / 5-3, while
        the largest value exceeds ``tol``), or, as baselines with a budget of ``queries_per_update`` queries
        per update (stochastically rounded from the ``acquisition`` stream), "random" (uniform over the
        unrated rollouts / segments) or "max_variance" (largest predictive std, uncertainty sampling).
    queries_per_update : the budget of "random" and "max_variance" (match it to EPD's mean count).
    random_segment_fraction : each pass of the query loop asks, with this probability (``acquisition``
        stream), a uniformly drawn unrated rollout segment of the batch instead (thesis 7-3, "random segment
        queries", like exploration noise); 0 leaves the loop as the thesis's.
    segment_weights : one weight per segment multiplying the acquisition values before the arg max and the
        threshold (thesis 7-3, "expert-weighted segments"; :func:`sarl_lib.experts.objective_weights`), or
        None.
    feedback : "ratings" (the thesis's queries), "comparisons" (only "which is better" queries, the
        initial demonstrations compared in a chain, :func:`sarl_lib.queries.chain_pairs`) or "mixed" (EPD
        chooses between the rating candidates and the pairs of the batch, :func:`sarl_lib.queries.choose`);
        the last two need acquisition "epd" and no random segment queries.
    query_cost : (cost of a rating, cost of a comparison) dividing the EPD of each candidate, so that tol
        applies to value per unit cost; None: EPD undivided.
    """

    task: tasks.TaskConfig = tasks.TaskConfig(task="viapoint")
    reward: Literal["single", "multi", "true"] = "single"
    variance_features: bool = False
    tol: float = 0.1
    n_initial: int = 8
    pibb: pibb.PIBBConfig = pibb.PIBBConfig()
    dmp: dmp.DMPConfig = dmp.DMPConfig()
    arm: ArmConfig = ArmConfig()
    gp_method: reward_models.GPMethod = "trust-region-cvxpy"
    gp_restarts: int = 0
    seed: int = 0
    # options added after sessions were recorded: their defaults are the thesis's loop (config.added)
    gp_max_iter: int | None = config.added(None)
    gp_max_evals: int | None = config.added(None)
    acquisition: Literal["epd", "random", "max_variance"] = config.added("epd")
    queries_per_update: float = config.added(1.0)
    random_segment_fraction: float = config.added(0.0)
    segment_weights: tuple[float, ...] | None = config.added(None)
    feedback: Literal["ratings", "comparisons", "mixed"] = config.added("ratings")
    query_cost: tuple[float, float] | None = config.added(None)

    def __post_init__(self) -> None:
        config.check_literals(self)
        config.check_real("LearnerConfig.tol", self.tol, 0.0)
        config.check_int("LearnerConfig.n_initial", self.n_initial, 2)  # a GP needs data
        config.check_int("LearnerConfig.gp_restarts", self.gp_restarts, 0)
        if self.gp_max_iter is not None:
            config.check_int("LearnerConfig.gp_max_iter", self.gp_max_iter, 1)
        if self.gp_max_evals is not None:
            config.check_int("LearnerConfig.gp_max_evals", self.gp_max_evals, 2)
        config.check_int("LearnerConfig.seed", self.seed, 0)
        config.check_real("LearnerConfig.queries_per_update", self.queries_per_update, 0.0)
        config.check_real("LearnerConfig.random_segment_fraction", self.random_segment_fraction, 0.0, 1.0)
        if self.segment_weights is not None:
            n = tasks.N_SEGMENTS if self.reward == "multi" else 1
            weights = tuple(
                config.check_real(f"LearnerConfig.segment_weights[{i}]", w, 0.0, low_open=True)
                for i, w in enumerate(self.segment_weights)
            )
            if len(weights) != n:
                raise ValueError(
                    f"LearnerConfig.segment_weights needs {n} weight(s) for reward={self.reward!r}; "
                    f"got {self.segment_weights!r}"
                )
            object.__setattr__(self, "segment_weights", weights)
        if self.query_cost is not None:
            cost = config.check_pair("LearnerConfig.query_cost", self.query_cost, 0.0, low_open=True)
            object.__setattr__(self, "query_cost", cost)
        if self.feedback != "ratings":
            for name, ok in (
                ("reward", self.reward != "true"),
                ("acquisition", self.acquisition == "epd"),
                ("random_segment_fraction", self.random_segment_fraction == 0.0),
            ):
                if not ok:
                    raise ValueError(
                        f"LearnerConfig.feedback={self.feedback!r} cannot be combined with "
                        f"{name}={getattr(self, name)!r}"
                    )

    def to_dict(self) -> dict[str, Any]:
        """The config as plain JSON types (:func:`sarl_lib.config.to_dict`)."""
        return config.to_dict(self)

    @staticmethod
    def from_dict(data: dict[str, Any]) -> "LearnerConfig":
        """The config of a stored dict, strictly (:func:`sarl_lib.config.from_dict`)."""
        return config.from_dict(LearnerConfig, data)
