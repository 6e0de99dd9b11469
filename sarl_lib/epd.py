"""Expected policy divergence (EPD) of a candidate rating.

Thesis 4-4-1 for whole trajectories, 5-3 per trajectory segment. For a candidate rollout (or one of its
segments) take the model's predictive mean mu and standard deviation sigma there, form the two sigma points mu
+ sigma and mu - sigma, add each as a hypothetical rating with the hyperparameters held fixed, recompute the
returns of the current batch and its PI^BB weights P*, and average the two divergences KL(P* || P~) from the
current weights P~ (thesis 4-4-1, last equation). In the per-segment version only that segment's GP is altered
(thesis 5-3).

For a comparison of two batch rollouts (of segment s, or whole) the answer is one of three -- a better, b
better, about equal -- and EPD is their expectation under the model's predicted answer probabilities,

    EPD(a, b) = sum_answer P(answer) KL(P*_answer || P~),

the thesis's average over two equally weighted sigma points (4-4-1, last equation; 5-3 per segment) with the
sigma points replaced by the three answers and their probabilities; each answer's P* comes from the returns
after the Laplace update of that answer (:func:`expected_comparison_divergence`).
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


def _weights_rows(returns: np.ndarray, h: float) -> np.ndarray:
    """:func:`sarl_lib.pibb.weights` along the last axis, vectorised (same formula, same guard)."""
    cost = -returns
    low = cost.min(axis=-1, keepdims=True)
    span = cost.max(axis=-1, keepdims=True) - low
    p = np.exp(-h * (cost - low) / (span + pibb.RANGE_EPS))
    return p / p.sum(axis=-1, keepdims=True)


def expected_comparison_divergence(model, batch: np.ndarray, h: float) -> np.ndarray:
    """EPD of every comparison of two rollouts of ``batch (K, 800, 2)`` (and segment): ``(P, S)``.

    Pairs i < j in ``numpy.triu_indices(K, 1)`` order, S = 1 (single GP) or 4 (multi GP: only segment s's GP
    is altered). sum over the answers of P(answer) KL(P*_answer || P~) (module docstring), the answers'
    returns from ``model.hypothetical_comparison_returns`` (one Laplace update per answer, vectorised over
    the pairs).
    """
    current = pibb.weights(model.returns(batch), h)
    hyp, probs = model.hypothetical_comparison_returns(batch)  # (P, S, 3, K), (P, S, 3)
    w = _weights_rows(hyp, h)
    kl = np.sum(w * (np.log(np.maximum(w, 1e-300)) - np.log(current)), axis=-1)
    return np.sum(probs * kl, axis=-1)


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
