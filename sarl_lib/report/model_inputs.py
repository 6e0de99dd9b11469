"""What a reward model sees, and how its inputs relate to returns.

Numbers for the tables of chapters 3-5 (thesis 3-2, 5-1, 5-2), from trajectories, returns and models:

* :func:`model_layout` -- GPs, input dimensions and hyperparameters of a reward-model layout;
* :func:`correlations`, :func:`linear_r2` -- the hand-coded return against each segment feature (3-2);
* :func:`input_spread` -- the spread of each GP input, the scale a length scale's relevance is read on.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sarl_lib import features, gp, reward_models


def model_layout(model: reward_models.RewardModel) -> dict[str, Any]:
    """GPs, input dimension and hyperparameters of a reward model.

    Per GP; thesis Figs. 5-2, 5-3.

    Returns a dict with ``layout`` ("single" / "multi"), ``variance``, ``n_gps``, ``input_dim`` (per GP),
    ``n_hyperparameters`` (per GP: D length scales, sigma_f, sigma_n; facts §6.2-6.3), ``inputs`` (the
    names of one GP's inputs) and ``rating`` (what the expert rates).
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


def correlations(trajs: np.ndarray, returns: np.ndarray, *, variance: bool = False) -> dict[str, float]:
    """Pearson correlation of ``returns (n,)`` with each feature, keyed by :func:`features.feature_names`."""
    X = features.single_gp_inputs(features.segment_features(np.asarray(trajs, float), variance))
    y = np.asarray(returns, float)
    return {
        name: float(np.corrcoef(X[:, d], y)[0, 1]) if np.std(X[:, d]) > 0 and np.std(y) > 0 else float("nan")
        for d, name in enumerate(features.feature_names(variance))
    }


def input_spread(X: np.ndarray) -> np.ndarray:
    """Std (N-1) of each column of ``X (n, D)``.

    A constant column gets the mean of the others (or 1).
    """
    sd = np.std(np.asarray(X, float), axis=0, ddof=1) if len(X) > 1 else np.zeros(np.shape(X)[1])
    fallback = float(sd[sd > 0].mean()) if np.any(sd > 0) else 1.0
    return np.where(sd > 0, sd, fallback)


def linear_r2(trajs: np.ndarray, returns: np.ndarray, *, variance: bool = False) -> float:
    """R² of the best linear fit of the return on the features.

    The best linear combination w^T phi + b of the single-GP inputs (thesis 3-2-2).

    Least squares for ``returns (n,)`` of ``trajs (n, 800, 2)``, scored on the same rollouts.
    """
    X = features.single_gp_inputs(features.segment_features(np.asarray(trajs, float), variance))
    y = np.asarray(returns, float)
    A = np.column_stack([X, np.ones(len(y))])
    w, *_ = np.linalg.lstsq(A, y, rcond=None)
    ss_res, ss_tot = float(np.sum((y - A @ w) ** 2)), float(np.sum((y - y.mean()) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")
