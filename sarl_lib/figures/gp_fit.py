"""Reward-model layouts and GP fits (thesis 4-3, 5-1, 5-2): what a model is made of, how well a fitted GP
predicts, and the bounded ML-II search by cvxpy trust region against L-BFGS-B (thesis 4-3-3).

* :func:`model_layout` -- GPs, input dimensions and hyperparameters of a reward-model layout;
* :func:`gp_fit_figure` -- a fitted GP: predictive mean ± std against the ratings and the true returns of
  held-out rollouts, and the relevance of each input;
* :func:`compare_searches`, :func:`bound_sides`, :func:`hyperparameter_rows` -- the two searches side by side.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from sarl_lib import features, gp, gp_search, reward_models
from sarl_lib.figures import style
from sarl_lib.figures.segments import input_spread
from sarl_lib.figures.style import MODEL_COLOUR


def model_layout(model: reward_models.RewardModel) -> dict[str, Any]:
    """GPs, input dimension and hyperparameters per GP of a reward model (thesis Figs. 5-2, 5-3; facts §6.2-6.3).

    Returns a dict with ``layout`` ("single" / "multi"), ``variance``, ``n_gps``, ``input_dim`` (per GP),
    ``n_hyperparameters`` (per GP: D length scales, sigma_f, sigma_n), ``inputs`` (the names of one GP's
    inputs) and ``rating`` (what the expert rates).
    """
    if isinstance(model, reward_models.SingleGPModel):
        dim = model.gp.X.shape[1]
        names = features.feature_names(model.variance)
        return {
            "layout": "single",
            "variance": model.variance,
            "n_gps": 1,
            "input_dim": dim,
            "n_hyperparameters": len(gp.hyperparameter_names(dim)),
            "inputs": ", ".join(names),
            "rating": "whole trajectory",
        }
    dim = model.gps[0].X.shape[1]
    kinds = ("mean_x", "mean_y", "var_x", "var_y")[:dim]
    return {
        "layout": "multi",
        "variance": model.variance,
        "n_gps": len(model.gps),
        "input_dim": dim,
        "n_hyperparameters": len(gp.hyperparameter_names(dim)),
        "inputs": ", ".join(f"{k}_s" for k in kinds) + " (segment s)",
        "rating": "one segment",
    }


def gp_fit_figure(
    posteriors: Mapping[str, gp.Posterior],
    X_test: np.ndarray,
    y_test: np.ndarray,
    *,
    input_names: Sequence[str] | None = None,
    title: str | None = None,
):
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
    fig, (ax0, ax1) = style.subplots(1, 2, height=4.4)
    colours = [MODEL_COLOUR, *style.SEGMENT_COLOURS[1:]]
    lo_all, hi_all = [], []
    for i, (label, post) in enumerate(posteriors.items()):
        c = colours[i % len(colours)]
        for X, y, marker, what in ((post.X, post.y, "o", "rated"), (X_test, y_test, "s", "held out")):
            mean, std = gp.predict(post, X, noise=True)
            ax0.errorbar(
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
    ax0.plot([lo, hi], [lo, hi], color="0.4", ls=":", lw=1.0, label="model = truth")
    ax0.set_xlabel("rating (rated) / true return (held out)")
    ax0.set_ylabel("GP predictive mean ± std")
    ax0.grid(alpha=0.3)
    style.legend_outside(ax0)
    first = next(iter(posteriors.values()))
    dim = first.X.shape[1]
    names = list(input_names) if input_names is not None else [f"x{d + 1}" for d in range(dim)]
    spread = input_spread(first.X)
    width = 0.8 / max(len(posteriors), 1)
    pos = np.arange(dim)
    for i, (label, post) in enumerate(posteriors.items()):
        rel = np.log10(np.exp(post.log_params[:dim]) / spread)
        ax1.bar(
            pos + (i - 0.5 * (len(posteriors) - 1)) * width,
            rel,
            width=width,
            color=colours[i % len(colours)],
            label=label,
        )
    for bound in np.log10(gp_search.LENGTH_SCALE_RANGE):
        ax1.axhline(bound, color="0.3", ls=":", lw=1.0)
    ax1.axhline(0.0, color="0.6", lw=0.8)
    ax1.set_xticks(pos, names, rotation=45, ha="right")
    ax1.set_ylabel("log10(length scale / input spread)")
    ax1.set_title("relevance of each input (low = relevant; dotted: search bounds)")
    ax1.grid(alpha=0.3, axis="y")
    style.legend_outside(ax1)
    if title:
        fig.suptitle(title)
    return fig


def compare_searches(
    datasets: Mapping[str, tuple[np.ndarray, np.ndarray]],
    *,
    methods: Sequence[str] = gp_search.METHODS,
    restarts: Sequence[int] = (0,),
    max_iter: int = 200,
    seed: int = 0,
):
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
                    fit = gp_search.fit(
                        X,
                        y,
                        rng=np.random.default_rng(seed),
                        method=method,
                        n_restarts=int(n_restarts),
                        max_iter=max_iter,
                    )
                seconds = time.perf_counter() - start
                fits[(name, method, int(n_restarts))] = fit
                rows.append(
                    {
                        "dataset": name,
                        "n": len(y),
                        "D": np.shape(X)[1],
                        "method": method,
                        "starts": 1 + int(n_restarts),
                        "lml": fit.lml,
                        "n_evals": fit.n_evals,
                        "n_qp_solves": fit.n_qp_solves,
                        "n_at_bounds": len(fit.at_bounds),
                        "at_bounds": ", ".join(fit.at_bounds),
                        "hit_cap": _hit_cap(fit, method, int(n_restarts), max_iter),
                        "seconds": seconds,
                    }
                )
    return rows, fits


def _hit_cap(fit: gp_search.FitResult, method: str, n_restarts: int, max_iter: int) -> bool | None:
    """Whether a one-start trust-region fit stopped on the iteration cap (None when it cannot be told)."""
    if method != "trust-region-cvxpy" or n_restarts:
        return None
    return fit.stop == "cap"


def bound_sides(
    X: np.ndarray, y: np.ndarray, fit: gp_search.FitResult, tol: float = 1e-6
) -> dict[str, list[str]]:
    """Names (:func:`sarl_lib.gp.hyperparameter_names`) of the hyperparameters of ``fit`` on the lower and
    on the upper side of the box :meth:`gp_search.Bounds.from_data` of ``X``, ``y``: ``{"lower": [...], "upper": [...]}``."""
    bounds = gp_search.Bounds.from_data(X, y)
    names = gp.hyperparameter_names(np.shape(X)[1])
    x = np.asarray(fit.log_params, float)
    return {
        "lower": [n for n, v, lo in zip(names, x, bounds.lower) if v - lo <= tol],
        "upper": [n for n, v, hi in zip(names, x, bounds.upper) if hi - v <= tol],
    }


def hyperparameter_rows(
    X: np.ndarray,
    y: np.ndarray,
    fits: Mapping[str, gp_search.FitResult],
    input_names: Sequence[str] | None = None,
) -> list[dict[str, Any]]:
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
