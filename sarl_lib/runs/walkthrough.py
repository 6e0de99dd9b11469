"""The learner's first active query, pass by pass.

Thesis 4-4-1, 5-3, Fig. 4-2: :func:`epd_walkthrough` runs a learner up to the update of its first active
query and reads every pass of that update's query loop from the learner's own record
(:class:`sarl_lib.records.UpdateRecord`); :func:`epd_breakdown` gives the quantities EPD is made of for one
batch and one model. :mod:`sarl_lib.figures.acquisition` draws the result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sarl_lib import epd, pibb, reward_models, seeding, tasks, threads
from sarl_lib.learner import Learner


@dataclass(frozen=True)
class EPDBreakdown:
    """What EPD is made of, for one model and one batch.

    K rollouts; S = 1 for the single GP, 4 for the multi GP.

    Attributes
    ----------
    mean, std : ndarray (K,)      model return and its predictive std (noise included) per rollout
    seg_mean, seg_std : ndarray (K, S)   the same per segment GP (S = 1: equal to mean, std)
    current : ndarray (K,)        PI^BB weights P~ of the batch under the current model (Alg. 1 l. 13-15)
    sigma_weights : ndarray (K, S, 2, K)   weights P* after rating rollout j (segment s) at its sigma point
        mu + sigma (index 0) or mu - sigma (index 1), hyperparameters fixed
    epd : ndarray (K, S)          the average over the two sigma points of KL(P* || P~)
    """

    mean: np.ndarray
    std: np.ndarray
    seg_mean: np.ndarray
    seg_std: np.ndarray
    current: np.ndarray
    sigma_weights: np.ndarray
    epd: np.ndarray

    def nominee(self) -> tuple[int, int]:
        """(rollout index, segment index) of the largest EPD (Alg. 2/3 line 11)."""
        j, s = np.unravel_index(int(np.argmax(self.epd)), self.epd.shape)
        return int(j), int(s)


def epd_breakdown(model: reward_models.RewardModel, batch: np.ndarray, h: float) -> EPDBreakdown:
    """:class:`EPDBreakdown` of ``batch (K, 800, 2)`` under ``model``.

    ``model`` is fitted; ``h`` is the PI^BB scaling. ``epd`` is
    :func:`sarl_lib.epd.expected_policy_divergence` (candidates = the batch, as the learner).
    """
    batch = np.asarray(batch, float)
    mean, std = model.predict(batch)
    if isinstance(model, reward_models.MultiGPModel):
        seg_mean, seg_std = model.segment_predict(batch)
    else:
        seg_mean, seg_std = mean[:, None], std[:, None]
    current = pibb.weights(model.returns(batch), h)
    sigma_weights = epd.batch_weights(model.hypothetical_returns(batch, batch), h)
    u = epd.expected_policy_divergence(model, batch, batch, h)
    return EPDBreakdown(mean, std, seg_mean, seg_std, current, sigma_weights, u)


@dataclass(frozen=True)
class EPDRound:
    """One pass of the query loop over the batch.

    Alg. 2/3 lines 10-17.

    ``breakdown`` under the model of that pass; ``asked`` the batch index queried (None when the loop
    stopped), ``segment`` its segment (None: whole trajectory), ``reason`` "asked", "below threshold" or
    "already rated", ``rating`` the expert's answer (None when not asked).
    """

    breakdown: EPDBreakdown
    asked: int | None
    segment: int | None
    reason: str
    rating: float | None


@dataclass(frozen=True)
class EPDWalkthrough:
    """The batch of the first active query and its query loop's passes.

    Attributes
    ----------
    update : 0-based policy update k whose batch this is (its queries have ``iteration`` k + 1)
    rollout_ids : ids of the K batch rollouts (the learner's ids)
    reused : (K,) whether each rollout was reused from the previous batch (PI^BB reuse, facts §4.1)
    batch : ndarray (K, 800, 2)
    true_returns : ndarray (K,)   noiseless hand-coded returns (what the computer expert adds noise to)
    rounds : the passes, the last one the pass that ended the loop
    tol, h : lambda_a and the PI^BB scaling the learner ran with
    """

    update: int
    rollout_ids: tuple[int, ...]
    reused: tuple[bool, ...]
    batch: np.ndarray
    true_returns: np.ndarray
    rounds: tuple[EPDRound, ...]
    tol: float
    h: float


def epd_walkthrough(cfg, expert, *, simulate=None) -> EPDWalkthrough:
    """The learner's first active query, pass by pass.

    Runs :class:`sarl_lib.learner.Learner` with ``expert`` (rating stream as
    :func:`~sarl_lib.learner.run_trial`) through D_0 and the update of its first query with ``iteration >=
    1`` (thesis Alg. 2 / Alg. 3 lines 8-17), keeping the (immutable) model it held at each pass of that
    update's query loop. The batch, the reuse flags and the passes come from the learner's own record of the
    update (:class:`sarl_lib.records.UpdateRecord`); every pass gets an :class:`EPDBreakdown` under its
    model, checked against the EPD values the learner recorded (a mismatch raises RuntimeError), so the
    figure always shows what the learner did.

    Raises
    ------
    RuntimeError
        if the run makes no active query, or a breakdown disagrees with the learner's record.
    """
    learner = Learner(cfg, simulate=simulate)
    rng = seeding.stream(cfg.seed, "expert")
    query = learner.ask()
    while query is not None and query.iteration == 0:
        learner.tell(expert.rate(query, rng=rng))
        query = learner.ask()
    if query is None:
        raise RuntimeError("the run made no active query: every EPD stayed at or below lambda_a")
    update, models = query.iteration - 1, []
    while query is not None and query.iteration == update + 1:
        models.append(learner.model)
        learner.tell(expert.rate(query, rng=rng))
        query = learner.ask()
    models.append(learner.model)  # the model of the pass that ended the loop
    return _walkthrough(learner, learner.updates[update], models)


def _walkthrough(learner, record, models) -> EPDWalkthrough:
    """:class:`EPDWalkthrough` of update ``record``.

    From the learner's records and the model of each pass.
    """
    cfg = learner.cfg
    batch = np.stack([learner.rollouts[i].traj for i in record.batch])
    rounds = []
    for i, (done, model) in enumerate(zip(record.passes, models)):
        with threads.one_blas_thread():
            br = epd_breakdown(model, batch, cfg.pibb.h)
        if br.nominee() != done.nominee or not np.allclose(br.epd, done.values, rtol=1e-9, atol=1e-15):
            raise RuntimeError(
                f"pass {i}: the breakdown (arg max {br.nominee()}) disagrees with the learner's "
                f"record (arg max {done.nominee})"
            )
        asked = done.decision == "asked"
        j, s = done.nominee
        rating = next(q.rating for q in learner.queries if q.query == done.query) if asked else None
        rounds.append(
            EPDRound(
                br,
                j if asked else None,
                (None if cfg.reward == "single" else s) if asked else None,
                done.decision,
                rating,
            )
        )
    true = np.asarray(tasks.true_return(batch, cfg.task), float)
    return EPDWalkthrough(
        record.iteration, record.batch, record.reused, batch, true, tuple(rounds), cfg.tol, cfg.pibb.h
    )
