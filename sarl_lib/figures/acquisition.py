"""Expected policy divergence over one batch, pass by pass.

Thesis 4-4-1, 5-3, Fig. 4-2.

Both figures draw a :class:`sarl_lib.runs.walkthrough.EPDWalkthrough` (read through its attributes, so
this module needs nothing above the figures layer):

* :func:`epd_figure` -- the batch, the model's mean ± std per rollout, the PI^BB weights at the nominee's two
  sigma points, EPD against lambda_a;
* :func:`segment_epd_figure` -- EPD per rollout and segment for the multi GP (thesis 5-3, Alg. 3 line 11).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from sarl_lib import tasks
from sarl_lib.figures import style
from sarl_lib.figures.style import MODEL_COLOUR, TRUE_COLOUR


def epd_figure(walk, *, round_index: int = 0, title: str | None = None):
    """Expected policy divergence for one batch, in four panels.

    Thesis Fig. 4-2, Section 4-4-1; 5-3 for the multi GP.

    (a) the batch in the x-y plane, the nominee of pass ``round_index`` highlighted, reused rollouts dashed;
    (b) model return per rollout, mean ± predictive std, beside the noiseless true return;
    (c) PI^BB weights of the batch: current P~, and P* after a hypothetical rating of the nominee at
        mu + sigma and at mu - sigma (hyperparameters fixed);
    (d) EPD of every rollout (for the multi GP, of its best segment) in every pass, against lambda_a.
    """
    br = walk.rounds[round_index].breakdown
    ticks = [f"{rid}{'*' if r else ''}" for rid, r in zip(walk.rollout_ids, walk.reused)]
    # the model's method colour: a batch scored per segment (EPD of shape (K, 4)) is the multi GP's
    colour = style.METHOD_COLOURS["multi" if np.ndim(br.epd) == 2 and br.epd.shape[1] > 1 else "single"]
    fig, axes = style.subplots(2, 2, height=8.0)
    _batch_panel(axes[0, 0], walk, br.nominee()[0], colour)
    _model_panel(axes[0, 1], walk, br, ticks, colour)
    _weights_panel(axes[1, 0], walk, br, ticks)
    _passes_panel(axes[1, 1], walk, round_index, ticks, colour)
    if title:
        fig.suptitle(title)
    return fig


def _batch_panel(ax, walk, j: int, colour: str = MODEL_COLOUR) -> None:
    """Panel (a): the batch in x-y, nominee ``j`` highlighted.

    Reused rollouts are dashed.
    """
    K = len(walk.rollout_ids)
    for k in range(K):
        ax.plot(
            walk.batch[k, :, 0],
            walk.batch[k, :, 1],
            color=colour if k == j else style.NEUTRAL,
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


def _model_panel(ax, walk, br, ticks, colour: str = MODEL_COLOUR) -> None:
    """Panel (b): model return ± std beside the noiseless true return."""
    x, j = np.arange(len(ticks)), br.nominee()[0]
    ax.errorbar(x, br.mean, yerr=br.std, fmt="o", color=colour, capsize=3, label="model return, mean ± std")
    ax.plot(x, walk.true_returns, "x", color=TRUE_COLOUR, ms=8, mew=2, label="true return (noiseless)")
    ax.plot([j], [br.mean[j]], "o", ms=13, mfc="none", mec="k", label="nominee")
    ax.set_xticks(x, ticks)
    ax.set_xlabel("rollout id (* reused)")
    ax.set_ylabel("return")
    ax.set_title("(b) reward model over the batch")
    ax.grid(alpha=0.3)
    style.legend_outside(ax)


def _weights_panel(ax, walk, br, ticks) -> None:
    """Panel (c): PI^BB weights now and after a sigma-point rating.

    The current weights P~ and P* after rating the nominee at mu + sigma and mu - sigma.
    """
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
    ax.set_title(f"(c) weights if rollout {walk.rollout_ids[j]}{seg}\nwere rated at its sigma points")
    ax.grid(alpha=0.3, axis="y")
    style.legend_outside(ax)


def _passes_panel(ax, walk, round_index: int, ticks, colour: str = MODEL_COLOUR) -> None:
    """Panel (d): EPD of every rollout in every pass, against lambda_a.

    For the multi GP, the EPD of each rollout's best segment.
    """
    x = np.arange(len(ticks))
    best = [r.breakdown.epd.max(axis=1) for r in walk.rounds]
    ax.bar(
        x,
        np.maximum(best[round_index], 1e-300),
        color=colour,
        alpha=0.6,
        label=f"pass {round_index + 1}",
    )
    for i, values in enumerate(best):
        if i != round_index:
            ax.plot(x, values, "o-", ms=4, lw=0.8, color=style.NEUTRAL, label=f"pass {i + 1}")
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


def segment_epd_figure(walk, *, round_index: int = 0, title: str | None = None):
    """EPD of every rollout segment of one pass, as a map.

    Thesis 5-3, Alg. 3 line 11: a rollouts x segments map of log10 EPD, the cells above lambda_a outlined and
    the asked one marked. Needs a multi-GP walkthrough.
    """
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
