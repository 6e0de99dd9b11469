"""A fitted GP: predictions against ratings, and the relevance of each input.

Thesis 4-3, 5-1-2: :func:`gp_fit_figure` draws one posterior per hyperparameter search on the same rated
data (the searches themselves run in :mod:`sarl_lib.runs.search_comparison`).
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from sarl_lib import gp, gp_search
from sarl_lib.figures import style
from sarl_lib.figures.style import MODEL_COLOUR


def gp_fit_figure(
    posteriors: Mapping[str, gp.Posterior],
    X_test: np.ndarray,
    y_test: np.ndarray,
    *,
    spread: np.ndarray,
    input_names: Sequence[str] | None = None,
    title: str | None = None,
):
    """A GP fitted to rated rollouts, one posterior per search.

    Thesis 4-3.

    Left: predictive mean ± std (noise included) against the expert's rating for the rated points, and
    against the noiseless true return for held-out rollouts (``X_test``, ``y_test``); the diagonal is a
    perfect model. Right: relevance of each input, log10(l_d / s_d) with s_d = ``spread[d]`` the spread of
    input d over the rated points (:func:`sarl_lib.report.model_inputs.input_spread`); the dotted lines are
    the bounds of the search box (:data:`sarl_lib.gp_search.LENGTH_SCALE_RANGE`). A short length scale
    means the return varies along that input; one at the upper bound means the GP ignores it (thesis 5-1-2:
    relevant segments get short ones).

    Parameters
    ----------
    posteriors : label -> Posterior (e.g. one per search method), all on the same rated data
    X_test : ndarray (m, D);  y_test : ndarray (m,);  spread : ndarray (D,)
    """
    fig, (ax0, ax1) = style.subplots(1, 2, height=4.4)
    colours = [MODEL_COLOUR, *style.SEGMENT_COLOURS[1:]]
    _prediction_panel(ax0, posteriors, X_test, y_test, colours)
    _relevance_panel(ax1, posteriors, np.asarray(spread, float), input_names, colours)
    if title:
        fig.suptitle(title)
    return fig


def _prediction_panel(ax, posteriors, X_test: np.ndarray, y_test: np.ndarray, colours) -> None:
    """Left panel: predictive mean ± std against ratings and true returns.

    The true returns are those of the held-out rollouts.
    """
    lo_all, hi_all = [], []
    for i, (label, post) in enumerate(posteriors.items()):
        c = colours[i % len(colours)]
        for X, y, marker, what in ((post.X, post.y, "o", "rated"), (X_test, y_test, "s", "held out")):
            mean, std = gp.predict(post, X, noise=True)
            ax.errorbar(
                y,
                mean,
                yerr=std,
                fmt=marker,
                ms=4,
                color=c,
                mfc=c if what == "rated" else "none",
                elinewidth=0.8,
                capsize=0,
                alpha=0.85,
                label=f"{label}: {what}",
            )
            lo_all += [y.min(), (mean - std).min()]
            hi_all += [y.max(), (mean + std).max()]
    lo, hi = min(lo_all), max(hi_all)
    ax.plot([lo, hi], [lo, hi], color="0.4", ls=":", lw=1.0, label="model = truth")
    ax.set_xlabel("rating (rated) / true return (held out)")
    ax.set_ylabel("GP predictive mean ± std")
    ax.grid(alpha=0.3)
    style.legend_outside(ax)


def _relevance_panel(ax, posteriors, spread: np.ndarray, input_names, colours) -> None:
    """Right panel: log10(length scale / input spread) per input."""
    dim = next(iter(posteriors.values())).X.shape[1]
    names = list(input_names) if input_names is not None else [f"x{d + 1}" for d in range(dim)]
    width = 0.8 / max(len(posteriors), 1)
    pos = np.arange(dim)
    for i, (label, post) in enumerate(posteriors.items()):
        rel = np.log10(np.exp(post.log_params[:dim]) / spread)
        ax.bar(
            pos + (i - 0.5 * (len(posteriors) - 1)) * width,
            rel,
            width=width,
            color=colours[i % len(colours)],
            label=label,
        )
    for bound in np.log10(gp_search.LENGTH_SCALE_RANGE):
        ax.axhline(bound, color="0.3", ls=":", lw=1.0)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xticks(pos, names, rotation=45, ha="right")
    ax.set_ylabel("log10(length scale / input spread)")
    ax.set_title("relevance of each input (low = relevant; dotted: search bounds)")
    ax.grid(alpha=0.3, axis="y")
    style.legend_outside(ax)
