"""Expected policy divergence (EPD) of a candidate rating.

Thesis 4-4-1 for whole trajectories, 5-3 per trajectory segment. For a candidate rollout (or one of its
segments) take the model's predictive mean mu and standard deviation sigma there, form the two sigma points mu
+ sigma and mu - sigma, add each as a hypothetical rating with the hyperparameters held fixed, recompute the
returns of the current batch and its PI^BB weights P*, and average the two divergences KL(P* || P~) from the
current weights P~ (thesis 4-4-1, last equation). In the per-segment version only that segment's GP is altered
(thesis 5-3).
"""

from __future__ import annotations

import numpy as np

from sarl_lib import pibb


def batch_weights(returns: np.ndarray, h: float) -> np.ndarray:
    """PI^BB weights along the last axis of ``returns (..., K)``.

    Thesis Alg. 1 lines 13-15, per batch.
    """
    flat = returns.reshape(-1, returns.shape[-1])
    return np.stack([pibb.weights(r, h) for r in flat]).reshape(returns.shape)


def expected_policy_divergence(model, candidates: np.ndarray, batch: np.ndarray, h: float) -> np.ndarray:
    """EPD of every candidate (and segment) for the PI^BB update of ``batch``.

    Parameters
    ----------
    model : SingleGPModel or MultiGPModel (fitted)
    candidates : ndarray (c, 800, 2)   rollouts that could be shown to the expert
    batch : ndarray (K, 800, 2)        the current batch whose PI^BB weights the rating would change
    h : float                          PI^BB relative return scaling (Table 6-1)

    Returns
    -------
    ndarray (c, S): S = 1 for the single-GP model (whole trajectories), 4 for the multi-GP model.
    """
    current = pibb.weights(model.returns(batch), h)  # P~ (K,)
    hyp = batch_weights(model.hypothetical_returns(candidates, batch), h)  # P* (c, S, 2, K)
    kl = np.sum(hyp * (np.log(np.maximum(hyp, 1e-300)) - np.log(current)), axis=-1)
    return kl.mean(axis=-1)
