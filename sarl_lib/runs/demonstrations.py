"""Rollouts drawn and rated as a learner's initial demonstrations D_0.

Chapters 3 and 4 show and fit the data a learner starts from without running the learner: the first
rollouts of its exploration stream, rated by an expert as initial queries (thesis Alg. 2 lines 2-3).
"""

from __future__ import annotations

import numpy as np

from sarl_lib import learner, pibb, seeding
from sarl_lib.learner import LearnerConfig, Query


def exploration_rollouts(cfg: LearnerConfig, n: int, *, simulate=None) -> np.ndarray:
    """The first ``n`` rollouts ``(n, 800, 2)`` a learner draws.

    Alg. 2 line 2, for a learner with ``cfg``. theta_0 = 0 plus exploration noise of the first update's std,
    from the exploration stream of ``cfg.seed``. The first ``cfg.n_initial`` of them are that learner's
    initial demonstrations D_0 (the stream is filled in order). ``simulate`` defaults to
    :func:`sarl_lib.learner.simulate` (the arm).
    """
    shape = (2, cfg.dmp.n_basis)
    rng = seeding.stream(cfg.seed, "exploration")
    thetas = pibb.sample(np.zeros(int(np.prod(shape))), int(n), pibb.exploration_std(cfg.pibb, 0), rng=rng)
    return (simulate or learner.simulate)(thetas.reshape(int(n), *shape), cfg)


def rate(expert, trajs: np.ndarray, *, rng: np.random.Generator, segment: int | None = None) -> np.ndarray:
    """An expert's ratings ``(n,)`` of ``trajs``, as initial queries.

    ``trajs (n, 800, 2)`` are asked in order. Whole trajectories for ``segment`` None, else that segment
    (0-based) of each; every query has iteration 0.
    """
    return np.array(
        [float(expert.rate(Query(i, i, segment, 0, traj), rng=rng)) for i, traj in enumerate(trajs)]
    )
