"""Why this query: the small panel beside the rating window's plots (issue 20; thesis 7-3).

For the pending query it shows the acquisition values of the pass that chose it
(:attr:`~sarl_lib.learner.Learner.current_passes`, the last one: an
:class:`~sarl_lib.records.AcquisitionPass`): the chosen candidate and the next three, best first, as
horizontal bars labelled with their type, rollout (A / B for a pair) and segment, and lambda_a (``tol``) as
a vertical line -- the learner asks while the best value is above it. The values
are EPD (thesis 4-4-1 / 5-3; the rating candidates' ``values``, the pairs' ``pair_values``), per unit cost
when ``LearnerConfig.query_cost`` is set (then they are already divided by it). The initial demonstrations
are asked without acquisition (Alg. 2 line 2): the panel says so.

For the multi GP the lower axes show the current per-segment reward model's mean +- std
(:meth:`~sarl_lib.reward_models.MultiGPModel.segment_predict`, predictive std with noise) along the shown
rollout's segments -- and B's for a pair -- from the first acquired query on: the thesis 7-3
recommendation ("presenting extra plots to express variance could help the human expert").

Cheap: one small figure per window, its artists made once and updated (``set_width``, ``set_data``); a
query that shows the same panel as the one before (the initial chain) reuses the PNG.
"""

from __future__ import annotations

import ipywidgets as widgets
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sarl_lib import queries, tasks
from sarl_lib.figures import style
from sarl_lib.rating import panels
from sarl_lib.rating.plots import figure_png

#: Candidates shown: the chosen one and the next three.
N_SHOWN = 4
#: Width (px) of the panel in the window.
WIDTH = 300
COLOUR_A, COLOUR_B = style.RATED_COLOUR, "#56B4E9"


def candidates(learner, n: int = N_SHOWN) -> list[dict]:
    """The pending query's pass's ``n`` best candidates, best first (empty for an initial query).

    Each ``{"kind", "rollout", "other", "segment", "value"}`` (rollout ids; ``other`` None for a
    rating; ``segment`` None = whole; ``value`` the EPD, per unit cost where costs are set); NaN skipped."""
    passes = learner.current_passes
    if not passes or passes[-1].query is None:
        return []
    p, batch = passes[-1], learner.current_batch
    single = learner.cfg.reward == "single"
    out = []
    for (j, s), value in np.ndenumerate(p.values):
        out.append(
            {
                "kind": "rating",
                "rollout": batch[j],
                "other": None,
                "segment": None if single else s,
                "value": float(value),
            }
        )
    if p.pair_values is not None:
        first, second = queries.batch_pairs(len(batch))
        for (j, s), value in np.ndenumerate(p.pair_values):
            out.append(
                {
                    "kind": "comparison",
                    "rollout": batch[first[j]],
                    "other": batch[second[j]],
                    "segment": None if single else s,
                    "value": float(value),
                }
            )
    out = [c for c in out if np.isfinite(c["value"])]
    return sorted(out, key=lambda c: -c["value"])[:n]


def label(c: dict) -> str:
    """A candidate in a few characters: ``rate r12 S2`` or ``A r3 vs B r7 S2``."""
    where = "" if c["segment"] is None else f" S{c['segment'] + 1}"
    if c["kind"] == "rating":
        return f"rate r{c['rollout']}{where}"
    return f"r{c['rollout']} vs r{c['other']}{where}"


class WhyPanel:
    """The panel's figure and its output widget (see the module docstring)."""

    def __init__(self, cfg) -> None:
        self.cfg, self.multi = cfg, cfg.reward == "multi"
        self.fig = Figure(figsize=(3.0, 3.4 if self.multi else 2.2), dpi=100)
        FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_axes([0.36, 0.6 if self.multi else 0.25, 0.6, 0.26 if self.multi else 0.56])
        self.bars = self.ax.barh(range(N_SHOWN), [0.0] * N_SHOWN, color=style.NEUTRAL)
        self.ax.invert_yaxis()
        self.tol = self.ax.axvline(cfg.tol, color=style.VIAPOINT_COLOUR, ls="--", lw=1.0)
        self.ax.set_xlabel("EPD per unit cost" if cfg.query_cost is not None else "EPD", fontsize=8)
        self.ax.tick_params(labelsize=7)
        self.note = self.fig.text(0.02, 0.97, "", fontsize=8, va="top")
        self.model_ax = None
        if self.multi:
            self.model_ax = self.fig.add_axes([0.2, 0.1, 0.76, 0.3])
            self.model_ax.set_title("reward model per segment (mean \u00b1 std)", fontsize=8)
            self.model_ax.set_xticks(range(tasks.N_SEGMENTS), [f"S{s + 1}" for s in range(tasks.N_SEGMENTS)])
            self.model_ax.tick_params(labelsize=7)
            x = np.arange(tasks.N_SEGMENTS)
            self.means = [
                self.model_ax.plot(x + dx, x * 0.0, "o", color=c, ms=4)[0]
                for dx, c in ((-0.1, COLOUR_A), (0.1, COLOUR_B))
            ]
            self.spreads = [
                self.model_ax.vlines(x + dx, 0, 0, color=c, lw=1.5)
                for dx, c in ((-0.1, COLOUR_A), (0.1, COLOUR_B))
            ]
        self.widget = widgets.Output(layout=widgets.Layout(width=f"{WIDTH + 10}px")).add_class("sarl-why")
        self._shown: tuple | None = None
        self.shown: dict = {}

    def show(self, learner, q) -> None:
        """Show why ``q`` (the pending query of ``learner``, or None) is asked."""
        cands = candidates(learner) if q is not None else []
        model = self._model_rows(learner, q) if cands else ()  # an initial query: no model yet
        key = (tuple((label(c), round(c["value"], 12)) for c in cands), model, q is None)
        self.shown = {"candidates": cands, "model": model}
        if key == self._shown:
            return
        self._shown = key
        self._draw(cands, model, q)
        panels.show_png(self.widget, figure_png(self.fig, scale=1.0), "why this query", WIDTH)

    def _model_rows(self, learner, q) -> tuple:
        if not self.multi or q is None or learner.model is None:
            return ()
        trajs = [q.traj] + ([q.other_traj] if q.kind == "comparison" else [])
        mean, std = learner.model.segment_predict(np.stack(trajs))
        return tuple(tuple(np.round(np.concatenate([m, s]), 9)) for m, s in zip(mean, std))

    def _draw(self, cands: list[dict], model: tuple, q) -> None:
        for i, bar in enumerate(self.bars):
            c = cands[i] if i < len(cands) else None
            bar.set_width(c["value"] if c else 0.0)
            bar.set_color(COLOUR_A if i == 0 else style.NEUTRAL)
        self.ax.set_yticks(range(N_SHOWN), [label(c) for c in cands] + [""] * (N_SHOWN - len(cands)))
        top = max([c["value"] for c in cands] + [self.cfg.tol]) * 1.15
        self.ax.set_xlim(0, top)
        if q is None:
            self.note.set_text("the session is finished")
        elif not cands:
            self.note.set_text("initial demonstration:\nasked without acquisition")
        else:
            self.note.set_text(f"why: EPD above \u03bb_a = {self.cfg.tol:g} (dashed)")
        if self.model_ax is not None:
            for i, (dot, spread) in enumerate(zip(self.means, self.spreads)):
                on = i < len(model)
                row = np.asarray(model[i]) if on else np.zeros(2 * tasks.N_SEGMENTS)
                m, s = row[: tasks.N_SEGMENTS], row[tasks.N_SEGMENTS :]
                dot.set_ydata(m)
                dot.set_visible(on)
                x = np.arange(tasks.N_SEGMENTS) + (-0.1 if i == 0 else 0.1)
                spread.set_segments([[[xi, mi - si], [xi, mi + si]] for xi, mi, si in zip(x, m, s)])
                spread.set_visible(on)
            if model:
                rows = np.asarray(model)
                lo = (rows[:, :4] - rows[:, 4:]).min()
                hi = (rows[:, :4] + rows[:, 4:]).max()
                pad = 0.1 * max(hi - lo, 1e-3)
                self.model_ax.set_ylim(lo - pad, hi + pad)
