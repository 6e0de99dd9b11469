"""Expected policy divergence, shown for one batch (thesis 4-4-1, 5-3, Fig. 4-2).

* :func:`epd_breakdown` -- the quantities EPD is made of, for one batch and one model;
* :func:`epd_walkthrough` -- the batch of the learner's first active query and every pass of its query loop,
  read from the learner's own record of that update (:class:`sarl_lib.records.UpdateRecord`);
* :func:`epd_figure` -- the batch, the model's mean ± std per rollout, the PI^BB weights at the nominee's two
  sigma points, EPD against lambda_a;
* :func:`segment_epd_figure` -- EPD per rollout and segment for the multi GP (thesis 5-3, Alg. 3 line 11).
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np

from sarl_lib import epd, pibb, reward_models, seeding, tasks, threads
from sarl_lib.figures import style
from sarl_lib.figures.style import MODEL_COLOUR, TRUE_COLOUR


@dataclass(frozen=True)
class EPDBreakdown:
    """What EPD is made of, for one model and one batch of K rollouts (S = 1 single GP, 4 multi GP).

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
    """:class:`EPDBreakdown` of ``batch (K, 800, 2)`` under the fitted ``model`` with PI^BB scaling ``h``.

    ``epd`` is :func:`sarl_lib.epd.expected_policy_divergence` (candidates = the batch, as the learner).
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
    """One pass of the query loop (Alg. 2/3 lines 10-17) over the batch.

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
    """The batch of the learner's first active query and every pass of its query loop.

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
    """The learner's first active query, pass by pass (thesis Alg. 2 / Alg. 3 lines 8-17).

    Runs :class:`sarl_lib.learner.Learner` with ``expert`` (rating stream as :func:`~sarl_lib.learner.run_trial`)
    through D_0 and the update of its first query with ``iteration >= 1``, keeping the (immutable) model it
    held at each pass of that update's query loop. The batch, the reuse flags and the passes come from the
    learner's own record of the update (:class:`sarl_lib.records.UpdateRecord`); every pass gets an
    :class:`EPDBreakdown` under its model, checked against the EPD values the learner recorded (a mismatch
    raises RuntimeError), so the figure always shows what the learner did.

    Raises
    ------
    RuntimeError
        if the run makes no active query, or a breakdown disagrees with the learner's record.
    """
    from sarl_lib.learner import Learner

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
    """:class:`EPDWalkthrough` of update ``record`` from the learner's records and the model of each pass."""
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


def epd_figure(walk: EPDWalkthrough, *, round_index: int = 0, title: str | None = None):
    """Expected policy divergence for one batch (thesis Fig. 4-2, Section 4-4-1; 5-3 for the multi GP).

    (a) the batch in the x-y plane, the nominee of pass ``round_index`` highlighted, reused rollouts dashed;
    (b) model return per rollout, mean ± predictive std, beside the noiseless true return;
    (c) PI^BB weights of the batch: current P~, and P* after a hypothetical rating of the nominee at
        mu + sigma and at mu - sigma (hyperparameters fixed);
    (d) EPD of every rollout (for the multi GP, of its best segment) in every pass, against lambda_a.
    """
    br = walk.rounds[round_index].breakdown
    ticks = [f"{rid}{'*' if r else ''}" for rid, r in zip(walk.rollout_ids, walk.reused)]
    fig, axes = style.subplots(2, 2, height=8.0)
    _batch_panel(axes[0, 0], walk, br.nominee()[0])
    _model_panel(axes[0, 1], walk, br, ticks)
    _weights_panel(axes[1, 0], walk, br, ticks)
    _passes_panel(axes[1, 1], walk, round_index, ticks)
    if title:
        fig.suptitle(title)
    return fig


def _batch_panel(ax, walk: EPDWalkthrough, j: int) -> None:
    """(a) of :func:`epd_figure`: the batch in the x-y plane, nominee ``j`` highlighted, reused rollouts dashed."""
    K = len(walk.rollout_ids)
    for k in range(K):
        ax.plot(
            walk.batch[k, :, 0],
            walk.batch[k, :, 1],
            color=MODEL_COLOUR if k == j else style.NEUTRAL,
            lw=2.0 if k == j else 0.9,
            ls="--" if walk.reused[k] else "-",
            zorder=3 if k == j else 2,
            label=f"nominee: rollout {walk.rollout_ids[j]}" if k == j else None,
        )
    vx, vy = tasks.VIAPOINT
    ax.plot(
        [vx], [vy], color=style.VIAPOINT_COLOUR, marker="+", ms=14, mew=2, linestyle="none", label="viapoint"
    )
    ax.set_xlabel("tool position x [m]")
    ax.set_ylabel("tool position y [m]")
    ax.set_title(f"(a) batch of update {walk.update} ({K} rollouts; dashed: reused)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    style.legend_outside(ax)


def _model_panel(ax, walk: EPDWalkthrough, br: EPDBreakdown, ticks) -> None:
    """(b) of :func:`epd_figure`: model return ± std per rollout beside the noiseless true return."""
    x, j = np.arange(len(ticks)), br.nominee()[0]
    ax.errorbar(
        x, br.mean, yerr=br.std, fmt="o", color=MODEL_COLOUR, capsize=3, label="model return, mean ± std"
    )
    ax.plot(x, walk.true_returns, "x", color=TRUE_COLOUR, ms=8, mew=2, label="true return (noiseless)")
    ax.plot([j], [br.mean[j]], "o", ms=13, mfc="none", mec="k", label="nominee")
    ax.set_xticks(x, ticks)
    ax.set_xlabel("rollout id (* reused)")
    ax.set_ylabel("return")
    ax.set_title("(b) reward model over the batch")
    ax.grid(alpha=0.3)
    style.legend_outside(ax)


def _weights_panel(ax, walk: EPDWalkthrough, br: EPDBreakdown, ticks) -> None:
    """(c) of :func:`epd_figure`: current PI^BB weights and those after a sigma-point rating of the nominee."""
    x, (j, s), w = np.arange(len(ticks)), br.nominee(), 0.27
    ax.bar(x - w, br.current, width=w, color=style.NEUTRAL, label="P~ current model")
    ax.bar(
        x, br.sigma_weights[j, s, 0], width=w, color=style.SEGMENT_COLOURS[0], label="P* rating mu + sigma"
    )
    ax.bar(
        x + w,
        br.sigma_weights[j, s, 1],
        width=w,
        color=style.SEGMENT_COLOURS[1],
        label="P* rating mu - sigma",
    )
    ax.set_xticks(x, ticks)
    ax.set_xlabel("rollout id (* reused)")
    ax.set_ylabel("PI^BB weight")
    seg = "" if br.epd.shape[1] == 1 else f", segment {s + 1}"
    ax.set_title(f"(c) weights if rollout {walk.rollout_ids[j]}{seg} were rated at its sigma points")
    ax.grid(alpha=0.3, axis="y")
    style.legend_outside(ax)


def _passes_panel(ax, walk: EPDWalkthrough, round_index: int, ticks) -> None:
    """(d) of :func:`epd_figure`: EPD of every rollout (its best segment) in every pass, against lambda_a."""
    x = np.arange(len(ticks))
    best = [r.breakdown.epd.max(axis=1) for r in walk.rounds]
    ax.bar(
        x,
        np.maximum(best[round_index], 1e-300),
        color=MODEL_COLOUR,
        alpha=0.6,
        label=f"pass {round_index + 1}",
    )
    for i, values in enumerate(best):
        if i != round_index:
            ax.plot(x, values, "o-", ms=4, lw=0.8, label=f"pass {i + 1}")
    for i, r in enumerate(walk.rounds):
        if r.asked is not None:
            ax.plot(
                [r.asked],
                [best[i][r.asked]],
                marker="v",
                color="k",
                ms=8,
                linestyle="none",
                label="asked" if i == 0 else None,
            )
    ax.axhline(walk.tol, color="k", ls="--", lw=1.2, label=f"lambda_a = {walk.tol:g}")
    style.log_axis(ax, "y")
    positive = np.concatenate([b[b > 0] for b in best] + [np.array([walk.tol])])
    ax.set_ylim(bottom=positive.min() / 3.0, top=max(positive.max(), walk.tol) * 3.0)
    ax.set_xticks(x, ticks)
    ax.set_xlabel("rollout id (* reused)")
    ax.set_ylabel("EPD  E[KL(P* || P~)]")
    ax.set_title("(d) EPD per rollout and pass (asked: arg max above lambda_a)")
    ax.grid(alpha=0.3, axis="y")
    style.legend_outside(ax)


def segment_epd_figure(walk: EPDWalkthrough, *, round_index: int = 0, title: str | None = None):
    """EPD of every rollout segment of one pass (thesis 5-3, Alg. 3 line 11): a rollouts x segments map of
    log10 EPD, the cells above lambda_a outlined and the asked one marked. Needs a multi-GP walkthrough."""
    br = walk.rounds[round_index].breakdown
    if br.epd.shape[1] != tasks.N_SEGMENTS:
        raise ValueError(
            f"segment EPD needs a multi-GP walkthrough (EPD per segment); got shape {br.epd.shape}"
        )
    K = len(walk.rollout_ids)
    fig, ax = style.subplots(1, 1, height=3.6)
    values = np.log10(np.maximum(br.epd.T, 1e-300))
    floor = np.log10(br.epd[br.epd > 0].min()) if np.any(br.epd > 0) else -12.0
    image = ax.imshow(np.maximum(values, floor), aspect="auto", cmap="magma", origin="lower")
    fig.colorbar(image, ax=ax, label="log10 EPD")
    for j, s in zip(*np.nonzero(br.epd > walk.tol)):
        ax.add_patch(plt.Rectangle((j - 0.5, s - 0.5), 1, 1, fill=False, ec="cyan", lw=2.0))
    j, s = br.nominee()
    ax.plot(
        [j],
        [s],
        marker="*",
        color="white",
        mec="k",
        ms=16,
        linestyle="none",
        label=f"arg max: rollout {walk.rollout_ids[j]}, segment {s + 1} (EPD {br.epd[j, s]:.3g})",
    )
    ax.set_xticks(np.arange(K), [f"{rid}{'*' if r else ''}" for rid, r in zip(walk.rollout_ids, walk.reused)])
    ax.set_yticks(np.arange(tasks.N_SEGMENTS), [f"segment {s + 1}" for s in range(tasks.N_SEGMENTS)])
    ax.set_xlabel(f"rollout id (* reused); cyan: EPD > lambda_a = {walk.tol:g}")
    style.legend_outside(ax)
    if title:
        fig.suptitle(title)
    return fig
