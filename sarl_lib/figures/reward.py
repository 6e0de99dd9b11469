"""Figures of the reward model (thesis Chapters 3-5, Section 6-3-1), and the data they show.

Figure functions return a :class:`matplotlib.figure.Figure` (save it with :func:`sarl_lib.plotting.save`):

* :func:`segmentation_figure` -- equidistant time segments and their features (thesis Fig. 5-1, 5-1-2);
* :func:`return_vs_features_figure` -- the hand-coded return against each segment feature (thesis 3-2);
* :func:`gp_fit_figure` -- a fitted GP: predictive mean ± std against the ratings and the true returns of
  held-out rollouts, and the relevance of each input (length scale over the spread of that feature);
* :func:`epd_figure` -- expected policy divergence for one batch (thesis 4-4-1, Fig. 4-2): the batch, the
  model's mean ± std per rollout, the PI^BB weights at the nominee's two sigma points, EPD against lambda_a;
* :func:`segment_epd_figure` -- EPD per rollout and segment for the multi GP (thesis 5-3, Alg. 3 line 11);
* :func:`convergence_figure` -- the model's return of the validation rollout ± predictive std against the
  true return, per policy update (thesis Figs. 6-5 / 6-6; per segment for the multi GP);
* :func:`reward_surfaces_figure` -- each segment GP's mean over a grid of (mean x, mean y) with the rated
  rollouts and the viapoint (thesis Fig. 6-7, facts §7.3);
* :func:`trajectories_figure` -- final noiseless rollouts of single runs with the task references.

Data helpers: :func:`exploration_rollouts` and :func:`rate` (rollouts drawn and rated as a learner's
initial demonstrations), :func:`epd_breakdown` (the quantities EPD is made of, for one batch and one model),
:func:`epd_walkthrough` (the batch and the successive query decisions of the learner's first active query,
rebuilt from its public state and checked against it), :func:`model_layout` (GPs, input dimensions and
hyperparameters of a reward model layout, thesis 5-1 / 5-2), :func:`compare_searches` and
:func:`hyperparameter_rows` (the bounded ML-II search by cvxpy trust region against L-BFGS-B, thesis 4-3-3).

Time axis as :mod:`sarl_lib.plotting`: sample k is drawn at t_k = k dt.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from sarl_lib import epd, features, gp, gp_search, pibb, reward_models, seeding, tasks, threads
from sarl_lib.figures import trajectories as plotting

#: Colours of the original's convergence plots (facts §7.3): reward model blue, true return red.
MODEL_COLOUR = plotting.COLOURS["sarl"]
TRUE_COLOUR = plotting.COLOURS["rl"]
#: Rated rollouts in the reward surfaces: red circles (thesis Fig. 6-7).
RATED_COLOUR = "red"
SEGMENT_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple")


# -------------------------------------------------------------------------------------------------------
# Rollouts and ratings
# -------------------------------------------------------------------------------------------------------
def exploration_rollouts(cfg, n: int) -> np.ndarray:
    """The first ``n`` rollouts ``(n, 800, 2)`` a learner with ``cfg`` draws: theta_0 = 0 plus exploration
    noise of the first update's std, from the exploration stream of ``cfg.seed`` (Alg. 2 line 2). The first
    ``cfg.n_initial`` of them are that learner's initial demonstrations D_0 (the stream is filled in order)."""
    from sarl_lib.learner import simulate

    shape = (2, cfg.dmp.n_basis)
    rng = seeding.stream(cfg.seed, "exploration")
    thetas = pibb.sample(np.zeros(int(np.prod(shape))), int(n), pibb.exploration_std(cfg.pibb, 0), rng=rng)
    return simulate(thetas.reshape(int(n), *shape), cfg)


def rate(expert, trajs: np.ndarray, *, rng: np.random.Generator, segment: int | None = None) -> np.ndarray:
    """``expert``'s ratings ``(n,)`` of the whole trajectories (``segment`` None) or of one segment of each
    of ``trajs (n, 800, 2)``, asked in order as initial queries (iteration 0)."""
    from sarl_lib.learner import Query

    return np.array([float(expert.rate(Query(i, i, segment, 0, traj), rng=rng)) for i, traj in enumerate(trajs)])


# -------------------------------------------------------------------------------------------------------
# Segments and features (thesis 5-1, 3-2)
# -------------------------------------------------------------------------------------------------------
def segment_bounds(dt: float = tasks.DT) -> list[tuple[float, float]]:
    """``[(t_first, t_last)]`` of the segments of :data:`sarl_lib.tasks.SEGMENTS`, in seconds.

    A segment spans from the time before its first sample to its last sample, so the four segments of
    200 samples tile [0, 8] s with boundaries at 2, 4 and 6 s (facts §6.1).
    """
    return [((first - 1) * dt, last * dt) for first, last in tasks.SEGMENTS]


def segmentation_figure(trajs: np.ndarray, *, labels: Sequence[str] | None = None, variance: bool = False,
                        title: str | None = None):
    """Equidistant time segmentation and the segment features (thesis Fig. 5-1 and Section 5-1-2).

    Panels x-t, y-t and x-y. Segment boundaries are dashed vertical lines in the time panels, and each
    segment's mean x (mean y) is a horizontal bar over its time span; in the x-y panel the path is coloured
    by segment and each segment's (mean x, mean y) is a marker, i.e. the inputs of the segment GPs.
    With ``variance`` the bars get a ± one sample-std band (the optional variance features).

    Parameters
    ----------
    trajs : ndarray (800, 2) or (n, 800, 2)
    labels : one label per trajectory (legend), optional
    """
    trajs = np.asarray(trajs, float)
    trajs = trajs[None] if trajs.ndim == 2 else trajs
    feats = features.segment_features(trajs, variance=True)  # (n, 4, 4): mean x, mean y, var x, var y
    t = plotting.time_axis(trajs.shape[1])
    bounds = segment_bounds()
    fig, axes = plotting.three_panels()
    for ax in axes[:2]:
        for t0, _ in bounds[1:]:
            ax.axvline(t0, color="0.4", ls="--", lw=1.0)
        for s, (t0, t1) in enumerate(bounds):
            ax.axvspan(t0, t1, color=SEGMENT_COLOURS[s], alpha=0.06, lw=0)
            ax.text(0.5 * (t0 + t1), 1.0, f"segment {s + 1}", transform=ax.get_xaxis_transform(), ha="center",
                    va="bottom", fontsize=8)
    for i, traj in enumerate(trajs):
        name = labels[i] if labels is not None else None
        line = dict(color="0.25", lw=1.2, alpha=0.9)
        axes[0].plot(t, traj[:, 0], label=name, **line)
        axes[1].plot(t, traj[:, 1], **line)
        for s, (first, last) in enumerate(tasks.SEGMENTS):
            seg = slice(first - 1, last)
            axes[2].plot(traj[seg, 0], traj[seg, 1], color=SEGMENT_COLOURS[s], lw=1.5,
                         label=f"segment {s + 1}" if i == 0 else None)
            for d in (0, 1):
                mean, sd = feats[i, s, d], np.sqrt(feats[i, s, 2 + d])
                t0, t1 = bounds[s]
                axes[d].hlines(mean, t0, t1, color=SEGMENT_COLOURS[s], lw=2.5,
                               label=("segment mean" if (i, s, d) == (0, 0, 0) else None))
                if variance:
                    axes[d].fill_between([t0, t1], mean - sd, mean + sd, color=SEGMENT_COLOURS[s], alpha=0.2, lw=0)
            axes[2].plot(feats[i, s, 0], feats[i, s, 1], marker="o", ms=7, mec="k", color=SEGMENT_COLOURS[s],
                         linestyle="none", label="(mean x, mean y)" if (i, s) == (0, 0) else None)
    plotting.draw_task(axes, "viapoint")
    axes[2].set_aspect("equal", adjustable="datalim")
    plotting.merged_legend(axes)
    if title:
        fig.suptitle(title)
    return fig


def return_vs_features_figure(trajs: np.ndarray, returns: np.ndarray, *, variance: bool = False,
                              ylabel: str = "hand-coded return R_true", title: str | None = None):
    """The hand-coded return of each rollout against each segment feature (thesis 3-2, 5-1-2).

    One panel per feature kind (rows: mean x, mean y[, var x, var y]) and segment (columns), with the
    Pearson correlation in the panel title. The feature-based reward model has to learn this relation.

    Parameters
    ----------
    trajs : ndarray (n, 800, 2);  returns : ndarray (n,)
    """
    feats = features.segment_features(np.asarray(trajs, float), variance)  # (n, 4, F)
    returns = np.asarray(returns, float)
    kinds = ("mean x", "mean y", "var x", "var y")[: feats.shape[-1]]
    fig, axes = plt.subplots(len(kinds), tasks.N_SEGMENTS, figsize=(12.0, 2.6 * len(kinds)),
                             constrained_layout=True, sharey=True, squeeze=False)
    for f, kind in enumerate(kinds):
        for s in range(tasks.N_SEGMENTS):
            ax, x = axes[f, s], feats[:, s, f]
            ax.scatter(x, returns, s=14, color=SEGMENT_COLOURS[s], edgecolor="k", lw=0.3)
            r = np.corrcoef(x, returns)[0, 1] if np.std(x) > 0 and np.std(returns) > 0 else float("nan")
            ax.set_title(f"segment {s + 1}: r = {r:+.2f}", fontsize=9)
            ax.set_xlabel(f"{kind} of segment {s + 1} [m{'^2' if kind.startswith('var') else ''}]", fontsize=8)
            ax.grid(alpha=0.3)
        axes[f, 0].set_ylabel(ylabel, fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def correlations(trajs: np.ndarray, returns: np.ndarray, *, variance: bool = False) -> dict[str, float]:
    """Pearson correlation of ``returns (n,)`` with each feature, keyed by :func:`features.feature_names`."""
    X = features.single_gp_inputs(features.segment_features(np.asarray(trajs, float), variance))
    y = np.asarray(returns, float)
    return {name: float(np.corrcoef(X[:, d], y)[0, 1]) if np.std(X[:, d]) > 0 and np.std(y) > 0 else float("nan")
            for d, name in enumerate(features.feature_names(variance))}


def input_spread(X: np.ndarray) -> np.ndarray:
    """Std (N-1) of each column of ``X (n, D)``; a constant column gets the mean of the others (or 1)."""
    sd = np.std(np.asarray(X, float), axis=0, ddof=1) if len(X) > 1 else np.zeros(np.shape(X)[1])
    fallback = float(sd[sd > 0].mean()) if np.any(sd > 0) else 1.0
    return np.where(sd > 0, sd, fallback)


def linear_r2(trajs: np.ndarray, returns: np.ndarray, *, variance: bool = False) -> float:
    """Coefficient of determination of the best linear combination w^T phi + b of the single-GP inputs
    (thesis 3-2-2, least squares) for ``returns (n,)`` of ``trajs (n, 800, 2)``, on the same rollouts."""
    X = features.single_gp_inputs(features.segment_features(np.asarray(trajs, float), variance))
    y = np.asarray(returns, float)
    A = np.column_stack([X, np.ones(len(y))])
    w, *_ = np.linalg.lstsq(A, y, rcond=None)
    ss_res, ss_tot = float(np.sum((y - A @ w) ** 2)), float(np.sum((y - y.mean()) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")


# -------------------------------------------------------------------------------------------------------
# Model layouts (thesis 5-1, 5-2)
# -------------------------------------------------------------------------------------------------------
def model_layout(model: reward_models.RewardModel) -> dict[str, Any]:
    """GPs, input dimension and hyperparameters per GP of a reward model (thesis Figs. 5-2, 5-3; facts §6.2-6.3).

    Returns a dict with ``layout`` ("single" / "multi"), ``variance``, ``n_gps``, ``input_dim`` (per GP),
    ``n_hyperparameters`` (per GP: D length scales, sigma_f, sigma_n), ``inputs`` (the names of one GP's
    inputs) and ``rating`` (what the expert rates).
    """
    if isinstance(model, reward_models.SingleGPModel):
        dim = model.gp.X.shape[1]
        names = features.feature_names(model.variance)
        return {"layout": "single", "variance": model.variance, "n_gps": 1, "input_dim": dim,
                "n_hyperparameters": len(gp.hyperparameter_names(dim)), "inputs": ", ".join(names),
                "rating": "whole trajectory"}
    dim = model.gps[0].X.shape[1]
    kinds = ("mean_x", "mean_y", "var_x", "var_y")[:dim]
    return {"layout": "multi", "variance": model.variance, "n_gps": len(model.gps), "input_dim": dim,
            "n_hyperparameters": len(gp.hyperparameter_names(dim)),
            "inputs": ", ".join(f"{k}_s" for k in kinds) + " (segment s)", "rating": "one segment"}


# -------------------------------------------------------------------------------------------------------
# GP fit (thesis 4-3)
# -------------------------------------------------------------------------------------------------------
def gp_fit_figure(posteriors: Mapping[str, gp.Posterior], X_test: np.ndarray, y_test: np.ndarray, *,
                  input_names: Sequence[str] | None = None, title: str | None = None):
    """A GP fitted to rated rollouts, one posterior per hyperparameter search (thesis 4-3).

    Left: predictive mean ± std (noise included) against the expert's rating for the rated points, and
    against the noiseless true return for held-out rollouts (``X_test``, ``y_test``); the diagonal is a
    perfect model. Right: relevance of each input, log10(l_d / s_d) with s_d the spread (std, N-1) of
    input d over the rated points; the dotted lines are the bounds of the search box
    (:data:`sarl_lib.gp_search.LENGTH_SCALE_RANGE`). A short length scale means the return varies along that input;
    one at the upper bound means the GP ignores it (thesis 5-1-2: relevant segments get short ones).

    Parameters
    ----------
    posteriors : label -> Posterior (e.g. one per search method), all on the same rated data
    X_test : ndarray (m, D);  y_test : ndarray (m,)
    """
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12.5, 4.4), constrained_layout=True)
    colours = [MODEL_COLOUR, "tab:green", "tab:purple", "tab:brown"]
    lo_all, hi_all = [], []
    for i, (label, post) in enumerate(posteriors.items()):
        c = colours[i % len(colours)]
        for X, y, marker, what in ((post.X, post.y, "o", "rated"), (X_test, y_test, "s", "held out")):
            mean, std = gp.predict(post, X, noise=True)
            ax0.errorbar(y, mean, yerr=std, fmt=marker, ms=4, color=c, mfc=c if what == "rated" else "none",
                         elinewidth=0.8, capsize=0, alpha=0.85, label=f"{label}: {what}")
            lo_all += [y.min(), (mean - std).min()]
            hi_all += [y.max(), (mean + std).max()]
    lo, hi = min(lo_all), max(hi_all)
    ax0.plot([lo, hi], [lo, hi], color="0.4", ls=":", lw=1.0, label="model = truth")
    ax0.set_xlabel("rating (rated) / true return (held out)")
    ax0.set_ylabel("GP predictive mean ± std")
    ax0.grid(alpha=0.3)
    ax0.legend(fontsize=7)
    first = next(iter(posteriors.values()))
    dim = first.X.shape[1]
    names = list(input_names) if input_names is not None else [f"x{d + 1}" for d in range(dim)]
    spread = input_spread(first.X)
    width = 0.8 / max(len(posteriors), 1)
    pos = np.arange(dim)
    for i, (label, post) in enumerate(posteriors.items()):
        rel = np.log10(np.exp(post.log_params[:dim]) / spread)
        ax1.bar(pos + (i - 0.5 * (len(posteriors) - 1)) * width, rel, width=width, color=colours[i % len(colours)],
                label=label)
    for bound in np.log10(gp_search.LENGTH_SCALE_RANGE):
        ax1.axhline(bound, color="0.3", ls=":", lw=1.0)
    ax1.axhline(0.0, color="0.6", lw=0.8)
    ax1.set_xticks(pos, names, rotation=45, ha="right", fontsize=8)
    ax1.set_ylabel("log10(length scale / input spread)")
    ax1.set_title("relevance of each input (low = relevant; dotted: search bounds)", fontsize=9)
    ax1.grid(alpha=0.3, axis="y")
    ax1.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


# -------------------------------------------------------------------------------------------------------
# Expected policy divergence (thesis 4-4-1, 5-3, Fig. 4-2)
# -------------------------------------------------------------------------------------------------------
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


def _rebuild_batch(learner, cfg, update: int) -> tuple[list[int], list[bool], np.ndarray]:
    """Ids, reuse flags and trajectories of the learner's batch of ``update``, before any active query.

    Valid only while no active query has been made: the model is then the one fitted on D_0 throughout,
    so the batches follow from the exploration stream, the recorded thetas and PI^BB's reuse rule
    (Alg. 2 lines 5-6, 19-21): D_0 is drawn first, then batch j = n_j new samples around theta_j plus
    the ``n_reuse`` best of batch j - 1 under the model.
    """
    from sarl_lib.learner import simulate

    rng = seeding.stream(cfg.seed, "exploration")
    shape = (2, cfg.dmp.n_basis)
    pibb.sample(np.zeros(np.prod(shape)), cfg.n_initial, pibb.exploration_std(cfg.pibb, 0), rng=rng)
    next_id, reused = cfg.n_initial, []
    for j in range(update + 1):
        n_new = cfg.pibb.n_first if j == 0 else cfg.pibb.n_new
        theta = learner.history[j]["theta"].ravel()
        thetas = pibb.sample(theta, n_new, pibb.exploration_std(cfg.pibb, j), rng=rng)
        new = [(next_id + i, False, traj) for i, traj in enumerate(simulate(thetas.reshape(n_new, *shape), cfg))]
        next_id += n_new
        batch = new + [(rid, True, traj) for rid, _, traj in reused]
        if j < update:
            returns = learner.model.returns(np.stack([b[2] for b in batch]))
            reused = [batch[i] for i in pibb.select_reuse(returns, cfg.pibb.n_reuse)]
    return [b[0] for b in batch], [b[1] for b in batch], np.stack([b[2] for b in batch])


def epd_walkthrough(cfg, expert) -> EPDWalkthrough:
    """The learner's first active query, pass by pass (thesis Alg. 2 / Alg. 3 lines 8-17).

    Runs :class:`sarl_lib.learner.Learner` with ``expert`` (rating stream as :func:`~sarl_lib.learner.run_trial`)
    through D_0 up to its first query with ``iteration >= 1``, rebuilds the batch that query comes from
    (:func:`_rebuild_batch`), and then follows the learner through that update's query loop: every pass
    gets an :class:`EPDBreakdown` under the model the learner held at that moment. Each pass is checked
    against the learner (same rollout and segment asked, same EPD value); a mismatch raises RuntimeError,
    so the figure always shows what the learner did.

    Runs with one BLAS thread (as :mod:`sarl_lib.experiments` runs trials), so the passes are those of the
    cached learning run of the same config whatever the kernel's thread setting.

    Raises
    ------
    RuntimeError
        if the run makes no active query, or the rebuilt batch or a pass disagrees with the learner.
    """
    with threads.one_blas_thread():
        return _walkthrough(cfg, expert)


def _walkthrough(cfg, expert) -> EPDWalkthrough:
    """:func:`epd_walkthrough` without the thread limit."""
    from sarl_lib.learner import Learner

    learner = Learner(cfg)
    rng = seeding.stream(cfg.seed, "expert")
    query = learner.ask()
    while query is not None and query.iteration == 0:
        learner.tell(expert.rate(query, rng=rng))
        query = learner.ask()
    if query is None:
        raise RuntimeError("the run made no active query: every EPD stayed at or below lambda_a")
    update = query.iteration - 1
    ids, reused, batch = _rebuild_batch(learner, cfg, update)
    if query.rollout_id not in ids or not np.array_equal(batch[ids.index(query.rollout_id)], query.traj):
        raise RuntimeError(f"the rebuilt batch of update {update} does not hold the learner's query {query.describe()}")
    rounds = []
    while True:
        br = epd_breakdown(learner.model, batch, cfg.pibb.h)
        j, s = br.nominee()
        segment = None if cfg.reward == "single" else s
        asking = query is not None and query.iteration == update + 1
        if asking:
            if (ids[j], segment) != (query.rollout_id, query.segment):
                raise RuntimeError(f"pass {len(rounds)}: EPD picks rollout {ids[j]} segment {segment}, the learner "
                                   f"asked {query.describe()}")
            rating = float(expert.rate(query, rng=rng))
            learner.tell(rating)
            recorded = learner.rated[-1]["epd"]
            if not np.isclose(recorded, br.epd[j, s], rtol=1e-9, atol=1e-15):
                raise RuntimeError(f"pass {len(rounds)}: EPD {br.epd[j, s]} here, {recorded} in the learner")
            rounds.append(EPDRound(br, j, segment, "asked", rating))
            query = learner.ask()
            continue
        in_d = any(r["rollout"] == ids[j] and r["segment"] == segment for r in learner.rated)
        reason = "already rated" if in_d else "below threshold"
        if not in_d and br.epd[j, s] > cfg.tol:
            raise RuntimeError(f"pass {len(rounds)}: EPD {br.epd[j, s]:.4g} > lambda_a but the learner asked nothing")
        rounds.append(EPDRound(br, None, None, reason, None))
        break
    true = np.asarray(tasks.true_return(batch, cfg.task), float)
    return EPDWalkthrough(update, tuple(ids), tuple(reused), batch, true, tuple(rounds), cfg.tol, cfg.pibb.h)


def epd_figure(walk: EPDWalkthrough, *, round_index: int = 0, title: str | None = None):
    """Expected policy divergence for one batch (thesis Fig. 4-2, Section 4-4-1; 5-3 for the multi GP).

    (a) the batch in the x-y plane, the nominee of pass ``round_index`` highlighted, reused rollouts dashed;
    (b) model return per rollout, mean ± predictive std, beside the noiseless true return;
    (c) PI^BB weights of the batch: current P~, and P* after a hypothetical rating of the nominee at
        mu + sigma and at mu - sigma (hyperparameters fixed);
    (d) EPD of every rollout (for the multi GP, of its best segment) in every pass, against lambda_a.
    """
    rnd = walk.rounds[round_index]
    br = rnd.breakdown
    j, s = br.nominee()
    K = len(walk.rollout_ids)
    x = np.arange(K)
    ticks = [f"{rid}{'*' if r else ''}" for rid, r in zip(walk.rollout_ids, walk.reused)]
    fig, axes = plt.subplots(2, 2, figsize=(12.5, 8.0), constrained_layout=True)
    ax = axes[0, 0]
    for k in range(K):
        ax.plot(walk.batch[k, :, 0], walk.batch[k, :, 1], color=MODEL_COLOUR if k == j else "0.65",
                lw=2.0 if k == j else 0.9, ls="--" if walk.reused[k] else "-", zorder=3 if k == j else 2,
                label=f"nominee: rollout {walk.rollout_ids[j]}" if k == j else None)
    vx, vy = tasks.VIAPOINT
    ax.plot([vx], [vy], color="k", marker="+", ms=14, mew=2, linestyle="none", label="viapoint")
    ax.set_xlabel("tool position x [m]")
    ax.set_ylabel("tool position y [m]")
    ax.set_title(f"(a) batch of update {walk.update} ({K} rollouts; dashed: reused)", fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    ax.errorbar(x, br.mean, yerr=br.std, fmt="o", color=MODEL_COLOUR, capsize=3, label="model return, mean ± std")
    ax.plot(x, walk.true_returns, "x", color=TRUE_COLOUR, ms=8, mew=2, label="true return (noiseless)")
    ax.plot([j], [br.mean[j]], "o", ms=13, mfc="none", mec="k", label="nominee")
    ax.set_xticks(x, ticks, fontsize=8)
    ax.set_xlabel("rollout id (* reused)")
    ax.set_ylabel("return")
    ax.set_title("(b) reward model over the batch", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    w = 0.27
    ax.bar(x - w, br.current, width=w, color="0.6", label="P~ current model")
    ax.bar(x, br.sigma_weights[j, s, 0], width=w, color="tab:green", label="P* rating mu + sigma")
    ax.bar(x + w, br.sigma_weights[j, s, 1], width=w, color="tab:orange", label="P* rating mu - sigma")
    ax.set_xticks(x, ticks, fontsize=8)
    ax.set_xlabel("rollout id (* reused)")
    ax.set_ylabel("PI^BB weight")
    seg = "" if br.epd.shape[1] == 1 else f", segment {s + 1}"
    ax.set_title(f"(c) weights if rollout {walk.rollout_ids[j]}{seg} were rated at its sigma points", fontsize=9)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    best = [r.breakdown.epd.max(axis=1) for r in walk.rounds]
    ax.bar(x, np.maximum(best[round_index], 1e-300), color=MODEL_COLOUR, alpha=0.6, label=f"pass {round_index + 1}")
    for i, values in enumerate(best):
        if i != round_index:
            ax.plot(x, values, "o-", ms=4, lw=0.8, label=f"pass {i + 1}")
    for i, r in enumerate(walk.rounds):
        if r.asked is not None:
            ax.plot([r.asked], [best[i][r.asked]], marker="v", color="k", ms=8, linestyle="none",
                    label="asked" if i == 0 else None)
    ax.axhline(walk.tol, color="k", ls="--", lw=1.2, label=f"lambda_a = {walk.tol:g}")
    ax.set_yscale("log")
    positive = np.concatenate([b[b > 0] for b in best] + [np.array([walk.tol])])
    ax.set_ylim(bottom=positive.min() / 3.0, top=max(positive.max(), walk.tol) * 3.0)
    ax.set_xticks(x, ticks, fontsize=8)
    ax.set_xlabel("rollout id (* reused)")
    ax.set_ylabel("EPD  E[KL(P* || P~)]")
    ax.set_title("(d) EPD per rollout and pass (asked: arg max above lambda_a)", fontsize=9)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8, loc="lower right")
    if title:
        fig.suptitle(title)
    return fig


def segment_epd_figure(walk: EPDWalkthrough, *, round_index: int = 0, title: str | None = None):
    """EPD of every rollout segment of one pass (thesis 5-3, Alg. 3 line 11): a rollouts x segments map of
    log10 EPD, the cells above lambda_a outlined and the asked one marked. Needs a multi-GP walkthrough."""
    br = walk.rounds[round_index].breakdown
    if br.epd.shape[1] != tasks.N_SEGMENTS:
        raise ValueError(f"segment EPD needs a multi-GP walkthrough (EPD per segment); got shape {br.epd.shape}")
    K = len(walk.rollout_ids)
    fig, ax = plt.subplots(figsize=(8.0, 3.6), constrained_layout=True)
    values = np.log10(np.maximum(br.epd.T, 1e-300))
    floor = np.log10(br.epd[br.epd > 0].min()) if np.any(br.epd > 0) else -12.0
    image = ax.imshow(np.maximum(values, floor), aspect="auto", cmap="magma", origin="lower")
    fig.colorbar(image, ax=ax, label="log10 EPD")
    for j, s in zip(*np.nonzero(br.epd > walk.tol)):
        ax.add_patch(plt.Rectangle((j - 0.5, s - 0.5), 1, 1, fill=False, ec="cyan", lw=2.0))
    j, s = br.nominee()
    ax.plot([j], [s], marker="*", color="white", mec="k", ms=16, linestyle="none",
            label=f"arg max: rollout {walk.rollout_ids[j]}, segment {s + 1} (EPD {br.epd[j, s]:.3g})")
    ax.set_xticks(np.arange(K), [f"{rid}{'*' if r else ''}" for rid, r in zip(walk.rollout_ids, walk.reused)], fontsize=8)
    ax.set_yticks(np.arange(tasks.N_SEGMENTS), [f"segment {s + 1}" for s in range(tasks.N_SEGMENTS)])
    ax.set_xlabel(f"rollout id (* reused); cyan: EPD > lambda_a = {walk.tol:g}")
    ax.legend(fontsize=8, loc="upper right")
    if title:
        fig.suptitle(title)
    return fig


# -------------------------------------------------------------------------------------------------------
# Hyperparameter search: cvxpy trust region against L-BFGS-B (thesis 4-3-3)
# -------------------------------------------------------------------------------------------------------
def compare_searches(datasets: Mapping[str, tuple[np.ndarray, np.ndarray]], *, methods: Sequence[str] = gp_search.METHODS,
                     restarts: Sequence[int] = (0,), max_iter: int = 200, seed: int = 0):
    """Fit every dataset with every search method and number of restarts, from the same starts.

    For each ``(X (n, D), y (n,))`` of ``datasets``, method and entry of ``restarts``, :func:`sarl_lib.gp_search.fit`
    runs inside the same data-scaled box (:meth:`gp_search.Bounds.from_data`) from the same starts (the original's
    data-driven one, plus random ones drawn from ``numpy.random.default_rng(seed)`` afresh per fit, so
    both methods see the same points). Bound warnings are collected in the result, not raised.

    Returns
    -------
    rows : list of dict, one per fit: dataset, n, D, method, starts, lml, n_evals, n_qp_solves,
        at_bounds (count and names), hit_cap (one start: whether the trust region used all ``max_iter``
        QP solves, i.e. stopped on the cap rather than on its tolerances; None for L-BFGS-B and for several
        starts, whose solves are summed), seconds (wall time of this fit)
    fits : dict ``(dataset, method, restarts) -> FitResult``
    """
    import time
    import warnings

    rows, fits = [], {}
    for name, (X, y) in datasets.items():
        for method in methods:
            for n_restarts in restarts:
                start = time.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", gp_search.HyperparameterBoundWarning)
                    fit = gp_search.fit(X, y, rng=np.random.default_rng(seed), method=method, n_restarts=int(n_restarts),
                                 max_iter=max_iter)
                seconds = time.perf_counter() - start
                fits[(name, method, int(n_restarts))] = fit
                rows.append({"dataset": name, "n": len(y), "D": np.shape(X)[1], "method": method,
                             "starts": 1 + int(n_restarts), "lml": fit.lml, "n_evals": fit.n_evals,
                             "n_qp_solves": fit.n_qp_solves, "n_at_bounds": len(fit.at_bounds),
                             "at_bounds": ", ".join(fit.at_bounds),
                             "hit_cap": _hit_cap(fit, method, int(n_restarts), max_iter),
                             "seconds": seconds})
    return rows, fits


def _hit_cap(fit: gp_search.FitResult, method: str, n_restarts: int, max_iter: int) -> bool | None:
    """Whether a one-start trust-region fit stopped on the iteration cap (None when it cannot be told)."""
    if method != "trust-region-cvxpy" or n_restarts:
        return None
    return fit.stop == "cap"


def bound_sides(X: np.ndarray, y: np.ndarray, fit: gp_search.FitResult, tol: float = 1e-6) -> dict[str, list[str]]:
    """Names (:func:`sarl_lib.gp.hyperparameter_names`) of the hyperparameters of ``fit`` on the lower and
    on the upper side of the box :meth:`gp_search.Bounds.from_data` of ``X``, ``y``: ``{"lower": [...], "upper": [...]}``."""
    bounds = gp_search.Bounds.from_data(X, y)
    names = gp.hyperparameter_names(np.shape(X)[1])
    x = np.asarray(fit.log_params, float)
    return {"lower": [n for n, v, lo in zip(names, x, bounds.lower) if v - lo <= tol],
            "upper": [n for n, v, hi in zip(names, x, bounds.upper) if hi - v <= tol]}


def hyperparameter_rows(X: np.ndarray, y: np.ndarray, fits: Mapping[str, gp_search.FitResult],
                        input_names: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """One row per hyperparameter: name, the box of :meth:`gp_search.Bounds.from_data` and each fit's value, all
    as natural values (length scales in the units of the inputs, sigma_f and sigma_n in rating units)."""
    bounds = gp_search.Bounds.from_data(X, y)
    dim = np.shape(X)[1]
    names = list(gp.hyperparameter_names(dim))
    if input_names is not None:
        names = [f"length scale {n}" for n in input_names] + ["signal std sigma_f", "noise std sigma_n"]
    rows = []
    for i, name in enumerate(names):
        row = {"hyperparameter": name, "lower bound": float(np.exp(bounds.lower[i]))}
        for label, fit in fits.items():
            row[label] = float(np.exp(fit.log_params[i]))
            row[f"{label} on bound"] = bool(bounds.at_bounds(fit.log_params)[i])
        row["upper bound"] = float(np.exp(bounds.upper[i]))
        rows.append(row)
    return rows


# -------------------------------------------------------------------------------------------------------
# Convergence (thesis Figs. 6-5, 6-6; facts §7.3)
# -------------------------------------------------------------------------------------------------------
def _band(ax, x, mean, std, *, label_mean: str, label_std: str) -> None:
    ax.fill_between(x, mean - std, mean + std, color=MODEL_COLOUR, alpha=0.25, lw=0, label=label_std)
    ax.plot(x, mean, color=MODEL_COLOUR, lw=1.6, label=label_mean)


def convergence_figure(history: Sequence[Mapping[str, Any]], *, queries: Sequence[Mapping[str, Any]] | None = None,
                       segmented: bool = False, ylim: tuple[float, float] | None = None, title: str | None = None):
    """Return of the validation rollout under the reward model (± predictive std) and the true return,
    per policy update (thesis Figs. 6-5 / 6-6, the original's ``convergence_*`` figures, facts §7.3).

    ``history`` is :attr:`sarl_lib.learner.TrialResult.history` (one entry per update k, recorded before
    the update's sampling, plus the final one). With ``segmented`` (multi GP) there is one panel per
    segment (``model_segment_returns`` / ``model_segment_std`` against ``true_segment_returns``);
    otherwise one panel with ``model_return`` / ``model_std`` against ``true_return``. ``queries``
    (:attr:`TrialResult.queries`) marks each active query at the first entry whose model contains it
    (a query of ``iteration`` i is in the model from entry i on).
    """
    k = np.array([h["iteration"] for h in history], float)
    n_panels = tasks.N_SEGMENTS if segmented else 1
    fig, axes = plt.subplots(2 if segmented else 1, 2 if segmented else 1,
                             figsize=(12.0, 7.0) if segmented else (7.5, 4.2), constrained_layout=True,
                             squeeze=False, sharex=True)
    axes = axes.ravel()
    for p in range(n_panels):
        ax = axes[p]
        if segmented:
            mean = np.array([h["model_segment_returns"][p] for h in history], float)
            std = np.array([h["model_segment_std"][p] for h in history], float)
            true = np.array([h["true_segment_returns"][p] for h in history], float)
            ax.set_title(f"segment {p + 1}", fontsize=10)
        else:
            mean = np.array([h["model_return"] for h in history], float)
            std = np.array([h["model_std"] for h in history], float)
            true = np.array([h["true_return"] for h in history], float)
        _band(ax, k, mean, std, label_mean="reward model return", label_std="std reward model return")
        ax.plot(k, true, color=TRUE_COLOUR, lw=1.6, label="true return")
        active = [q for q in (queries or ()) if q["iteration"] > 0 and (not segmented or q["segment"] == p)]
        if active:
            its = np.array([q["iteration"] for q in active], float)
            ax.plot(its, np.full(len(its), 0.02), "|", color="k", ms=10, mew=1.2, transform=ax.get_xaxis_transform(),
                    label=f"active query ({len(active)})")
        if ylim is not None:
            ax.set_ylim(*ylim)
        ax.set_ylabel("return")
        ax.grid(alpha=0.3)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.legend(fontsize=7, loc="center right")
    for ax in axes[-2:] if segmented else axes:
        ax.set_xlabel("policy update (validation rollout)")
    if title:
        fig.suptitle(title)
    return fig


# -------------------------------------------------------------------------------------------------------
# Reward surfaces of the multi GP (thesis Fig. 6-7; facts §7.3)
# -------------------------------------------------------------------------------------------------------
def surface_grid(X: np.ndarray, steps: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Grid axes over the first two inputs of the rated points ``X (n, D)`` (facts §7.3):
    [min - range, max + range] with step range / ``steps`` per axis (3 * steps + 1 points)."""
    X = np.asarray(X, float)[:, :2]
    lo, hi = X.min(axis=0), X.max(axis=0)
    rng = hi - lo
    rng = np.where(rng > 0, rng, np.maximum(np.abs(lo), 1e-3) * 0.1)
    return tuple(np.linspace(lo[d] - rng[d], hi[d] + rng[d], 3 * steps + 1) for d in range(2))


def reward_surfaces_figure(model: reward_models.MultiGPModel, *, task: str = "viapoint",
                           queries: Sequence[Mapping[str, Any]] | None = None, steps: int = 100,
                           title: str | None = None):
    """Each segment GP's posterior mean over a grid of (mean x, mean y), with the rated rollouts
    (thesis Fig. 6-7; facts §7.3: grid [min - range, max + range] of the rated points, step range / 100,
    variance features set to 0, flat view with a colour bar).

    Rated rollouts are red circles: open for the initial demonstrations D_0, filled for the active queries
    (``queries`` = :attr:`TrialResult.queries`, in rating order, tells them apart; without it all are open).
    The viapoint '+' is drawn in the segment that holds its sample; for the viaplane task the plane
    x = 0.5 m is dashed in the segment of the plane samples.
    """
    if not isinstance(model, reward_models.MultiGPModel):
        raise ValueError(f"reward surfaces need a MultiGPModel (one 2-D input per segment); got {type(model).__name__}")
    fig, axes = plt.subplots(2, 2, figsize=(11.5, 9.0), constrained_layout=True)
    via_seg = tasks.segment_of(tasks.VIAPOINT_SAMPLE)
    plane_seg = tasks.segment_of(tasks.PLANE_SAMPLES[0])
    for s, (ax, g) in enumerate(zip(axes.ravel(), model.gps)):
        gx, gy = surface_grid(g.X, steps)
        XX, YY = np.meshgrid(gx, gy)
        grid = np.zeros((XX.size, g.X.shape[1]))
        grid[:, 0], grid[:, 1] = XX.ravel(), YY.ravel()
        mean = gp.predict(g.post, grid, noise=False)[0].reshape(XX.shape)
        step_x, step_y = gx[1] - gx[0], gy[1] - gy[0]
        image = ax.imshow(mean, origin="lower", aspect="auto", cmap="viridis", interpolation="nearest",
                          extent=(gx[0] - step_x / 2, gx[-1] + step_x / 2, gy[0] - step_y / 2, gy[-1] + step_y / 2))
        fig.colorbar(image, ax=ax, label="GP mean (segment return)")
        its = [q["iteration"] for q in (queries or ()) if q["segment"] == s]
        active = np.array(its, float) > 0 if len(its) == len(g.X) else np.zeros(len(g.X), bool)
        ax.plot(g.X[~active, 0], g.X[~active, 1], "o", mfc="none", mec=RATED_COLOUR, ms=6, mew=1.2,
                linestyle="none", label=f"initial demonstrations ({int((~active).sum())})")
        if active.any():
            ax.plot(g.X[active, 0], g.X[active, 1], "o", color=RATED_COLOUR, mec="k", ms=6, linestyle="none",
                    label=f"active queries ({int(active.sum())})")
        if s == via_seg:
            ax.plot(*tasks.VIAPOINT, marker="+", color="k", ms=16, mew=2.5, linestyle="none", label="viapoint")
        if task == "viapoint_viaplane" and s == plane_seg:
            ax.axvline(tasks.PLANE_X, color="k", ls="--", lw=1.2, label="viaplane x = 0.5")
        ax.set_title(f"segment {s + 1}", fontsize=10)
        ax.set_xlabel(f"mean x of segment {s + 1} [m]")
        ax.set_ylabel(f"mean y of segment {s + 1} [m]")
        ax.legend(fontsize=7, loc="upper right")
    if title:
        fig.suptitle(title)
    return fig


# -------------------------------------------------------------------------------------------------------
# Final rollouts of single runs
# -------------------------------------------------------------------------------------------------------
def trajectories_figure(trajs: Mapping[str, np.ndarray], task: str = "viapoint", *, title: str | None = None):
    """The final noiseless rollout of each run (``label -> (800, 2)``) in the x-t, y-t and x-y panels, with
    the task's references (one run each, so no band: compare thesis Figs. 6-3 / 6-4 for 20 runs)."""
    fig, axes = plotting.three_panels()
    colours = [MODEL_COLOUR, "tab:green", TRUE_COLOUR, "tab:purple"]
    for i, (label, traj) in enumerate(trajs.items()):
        plotting.draw_trajectories(axes, traj, label=label, color=colours[i % len(colours)], lw=1.6)
    plotting.draw_task(axes, task)
    axes[2].set_aspect("equal", adjustable="datalim")
    plotting.merged_legend(axes)
    if title:
        fig.suptitle(title)
    return fig


__all__: Sequence[str] = (
    "exploration_rollouts", "rate", "segment_bounds", "segmentation_figure", "return_vs_features_figure", "correlations", "linear_r2", "model_layout",
    "gp_fit_figure", "EPDBreakdown", "epd_breakdown", "EPDRound", "EPDWalkthrough", "epd_walkthrough", "epd_figure",
    "segment_epd_figure", "compare_searches", "bound_sides", "hyperparameter_rows",
    "convergence_figure", "surface_grid", "reward_surfaces_figure", "trajectories_figure",
)
