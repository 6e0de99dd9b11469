"""PI^BB: black-box policy improvement by reward-weighted averaging.

Thesis Section 2-3, Algorithm 1. Pure functions over parameter vectors; the optimiser never sees trajectories.
One update of the thesis's Algorithm 1 is::

    eps = sample(theta, n, exploration_std(cfg, k), rng=rng) - theta    # lines 4-9
    returns = ...                                                        # lines 10-11 (caller)
    theta, diag = update(theta, samples, returns, cfg.h)                 # lines 12-18
    keep = select_reuse(returns, cfg.n_reuse)                            # rollout reuse (facts §4.1)

with the annealing of line 20 folded into :func:`exploration_std` (facts §4.1: ``std * max(0.1, 0.95**k)``).

Where the thesis and the original code differ, this module follows the code (facts §4), which produced the
thesis's numbers:

* the update averages the offsets ``theta_k - theta`` of every sample from the *current* mean (facts §4.3),
  so reused rollouts contribute their offset from the new mean, not their original exploration noise
  (thesis line 17 writes ``eps_k``; the two agree for fresh samples only);
* the normalisation ``(max - min)`` carries a ``+1e-20`` guard (facts §4.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sarl_lib import config

__all__ = [
    "PIBBConfig",
    "exploration_std",
    "weights",
    "update",
    "select_reuse",
    "sample",
    "kl_divergence",
    "entropy",
    "effective_sample_size",
]

#: Guard on the return range in the weight normalisation (facts §4.2).
RANGE_EPS = 1e-20


@dataclass(frozen=True, kw_only=True)
class PIBBConfig:
    """PI^BB design parameters (thesis Table 6-1; facts §4.1).

    Attributes
    ----------
    n_first : int
        Rollouts in the first batch (10).
    n_new : int
        New rollouts per later batch (5; Table 6-1 "samples per iteration").
    n_reuse : int
        Best rollouts of the previous batch reused in the next one (5).
    std : float
        Initial exploration standard deviation per parameter (100; Table 6-1 writes it as a "variance" of 100,
        the original code uses it as the standard deviation, facts §4.1).
    anneal : float
        Annealing factor lambda_eps (0.95), Algorithm 1 line 20.
    min_anneal : float
        Lower bound of the annealing multiplier (0.1).
    h : float
        Relative return scaling (10), Algorithm 1 line 13.
    n_updates : int
        Number of policy updates (49, facts §4.4).
    """

    n_first: int = 10
    n_new: int = 5
    n_reuse: int = 5
    std: float = 100.0
    anneal: float = 0.95
    min_anneal: float = 0.1
    h: float = 10.0
    n_updates: int = 49

    def __post_init__(self) -> None:
        config.check_int("PIBBConfig.n_first", self.n_first, 1)
        config.check_int("PIBBConfig.n_new", self.n_new, 1)
        config.check_int("PIBBConfig.n_reuse", self.n_reuse, 0, self.n_first)
        config.check_int("PIBBConfig.n_updates", self.n_updates, 0)
        config.check_real("PIBBConfig.std", self.std, 0.0, low_open=True)
        config.check_real("PIBBConfig.anneal", self.anneal, 0.0, 1.0, low_open=True)
        config.check_real("PIBBConfig.min_anneal", self.min_anneal, 0.0, 1.0)
        config.check_real("PIBBConfig.h", self.h, 0.0)

    def exploration_std(self, k: int) -> float:
        """The exploration std of update ``k``: :func:`exploration_std`."""
        return exploration_std(self, k)


def exploration_std(cfg: PIBBConfig, k: int) -> float:
    """Exploration standard deviation of 0-based update k.

    ``std * max(min_anneal, anneal**k)``: Algorithm 1 line 20 with the minimum annealing of Table 6-1; the
    clamp binds from k = 45 on for the defaults (0.95**45 ~ 0.0994), so the minimum std is 10 (facts §4.1).
    """
    config.check_int("k", k, 0)
    return cfg.std * max(cfg.min_anneal, cfg.anneal ** int(k))


def _check_returns(returns: np.ndarray) -> np.ndarray:
    returns = np.asarray(returns, dtype=float)
    if returns.ndim != 1 or returns.size == 0:
        raise ValueError(f"returns must be a non-empty 1-D array, got shape {returns.shape}")
    if not np.all(np.isfinite(returns)):
        raise ValueError(f"returns must be finite, got {returns[~np.isfinite(returns)].tolist()} among them")
    return returns


def weights(returns: np.ndarray, h: float = 10.0) -> np.ndarray:
    """Reward-weighted probabilities of the rollouts of a batch (Algorithm 1 lines 13-15).

    As implemented (facts §4.2): ``S_k = -R_k``,
    ``P_k ∝ exp(-h (S_k - min S) / (max S - min S + 1e-20))``, normalised to sum 1. This equals the thesis's
    line 13-15 (``P ∝ exp(h (R_k - min R) / (max R - min R))``) up to the guard.

    Parameters
    ----------
    returns : ndarray of shape (K,)
        Returns R(tau_k), higher is better. Must be finite.
    h : float
        Relative return scaling (Table 6-1: 10).

    Returns
    -------
    ndarray of shape (K,)
        Non-negative, sums to 1; invariant to adding a constant to, or positively scaling, the returns;
        uniform when all returns are equal; the largest return gets the largest weight exp(h) times the
        smallest one.
    """
    returns = _check_returns(returns)
    config.check_real("h", h, 0.0)
    cost = -returns
    span = cost.max() - cost.min()
    p = np.exp(-h * (cost - cost.min()) / (span + RANGE_EPS))
    return p / p.sum()


def entropy(p: np.ndarray) -> float:
    """Shannon entropy ``-sum p log p`` of a probability vector.

    In nats, with 0 log 0 = 0.
    """
    p = np.asarray(p, dtype=float)
    nz = p > 0
    return float(-np.sum(p[nz] * np.log(p[nz])))


def effective_sample_size(p: np.ndarray) -> float:
    """Effective sample size ``1 / sum p**2`` of a probability vector.

    K for uniform weights, 1 for one-hot ones.
    """
    p = np.asarray(p, dtype=float)
    return float(1.0 / np.sum(p * p))


def update(theta: np.ndarray, samples: np.ndarray, returns: np.ndarray, h: float) -> tuple[np.ndarray, dict]:
    """One PI^BB policy update (Algorithm 1 lines 13-18).

    The offsets are taken as in facts §4.3.

    ``delta = sum_k P_k (theta_k - theta)`` and ``theta_new = theta + delta`` with ``P`` from :func:`weights`.
    The offsets are taken from the current theta, so a reused rollout contributes its offset from the current
    mean; for fresh samples ``theta_k - theta`` is the exploration noise eps_k of line 17.

    Parameters
    ----------
    theta : ndarray of shape (P,)
        Current policy mean.
    samples : ndarray of shape (K, P)
        Parameter vectors the K rollouts were generated with (new and reused).
    returns : ndarray of shape (K,)
        Their returns.
    h : float
        Relative return scaling.

    Returns
    -------
    theta_new : ndarray of shape (P,)
    diagnostics : dict
        ``weights`` (K,), ``entropy`` (nats), ``ess`` (effective sample size ``1/sum P^2``), ``step_norm``
        (Euclidean norm of delta).
    """
    theta = np.asarray(theta, dtype=float)
    samples = np.asarray(samples, dtype=float)
    returns = _check_returns(returns)
    if theta.ndim != 1 or samples.shape != (returns.size, theta.size):
        raise ValueError(
            f"bad shapes: need theta (P,), samples (K, P), returns (K,); got theta {theta.shape}, "
            f"samples {samples.shape}, returns {returns.shape}"
        )
    if not (np.all(np.isfinite(theta)) and np.all(np.isfinite(samples))):
        raise ValueError("theta and samples must be finite")
    p = weights(returns, h)
    delta = p @ (samples - theta)
    diagnostics = {
        "weights": p,
        "entropy": entropy(p),
        "ess": effective_sample_size(p),
        "step_norm": float(np.linalg.norm(delta)),
    }
    return theta + delta, diagnostics


def select_reuse(returns: np.ndarray, n_reuse: int) -> np.ndarray:
    """Indices of the ``n_reuse`` highest returns, best first (facts §4.1).

    Ties are broken in index order.

    Parameters
    ----------
    returns : ndarray of shape (K,)
    n_reuse : int
        0 <= n_reuse <= K.

    Returns
    -------
    ndarray of int, shape (n_reuse,)
    """
    returns = _check_returns(returns)
    config.check_int("n_reuse", n_reuse, 0)
    if n_reuse > returns.size:
        raise ValueError(f"n_reuse must not exceed the batch size {returns.size}, got {n_reuse!r}")
    return np.argsort(-returns, kind="stable")[: int(n_reuse)]


def sample(theta: np.ndarray, n: int, std: float | np.ndarray, *, rng: np.random.Generator) -> np.ndarray:
    """Draw exploration samples ``theta + eps`` (Algorithm 1 lines 5-6).

    ``eps ~ N(0, std^2 I)``.

    Parameters
    ----------
    theta : ndarray of shape (P,)
        Policy mean.
    n : int
        Number of samples.
    std : float or ndarray of shape (P,)
        Exploration standard deviation (per parameter if an array), e.g. :func:`exploration_std`.
    rng : numpy.random.Generator
        Source of the noise (the ``exploration`` stream); ``n * P`` standard normals are drawn, row-major.

    Returns
    -------
    ndarray of shape (n, P)
    """
    theta = np.asarray(theta, dtype=float)
    if theta.ndim != 1:
        raise ValueError(f"theta must be 1-D (P,), got shape {theta.shape}")
    config.check_int("n", n, 0)
    std = np.asarray(std, dtype=float)
    if std.shape not in ((), theta.shape) or not np.all(np.isfinite(std)) or np.any(std < 0):
        raise ValueError(f"std must be a finite non-negative scalar or have shape {theta.shape}, got {std!r}")
    return theta + std * rng.standard_normal((int(n), theta.size))


def kl_divergence(p: np.ndarray, q: np.ndarray) -> float:
    """Kullback-Leibler divergence ``KL(p || q)`` of two weight vectors.

    ``sum_i p_i log(p_i / q_i)``: thesis Section 4-4-1, last equation (EPD over the PI^BB weights gamma* and
    gamma~). Terms with p_i = 0 are 0 (0 log 0 = 0); a p_i > 0 where q_i = 0 gives +inf.

    Parameters
    ----------
    p, q : ndarray of shape (K,)
        Probability vectors (non-negative, summing to 1 within 1e-9).

    Returns
    -------
    float
        >= 0, and 0 iff p == q.
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    for name, v in (("p", p), ("q", q)):
        if v.ndim != 1 or not np.all(np.isfinite(v)) or np.any(v < 0) or abs(v.sum() - 1.0) > 1e-9:
            raise ValueError(f"{name} must be a finite probability vector summing to 1, got {v!r}")
    if p.shape != q.shape:
        raise ValueError(f"p and q must have the same shape, got {p.shape} and {q.shape}")
    nz = p > 0
    if np.any(q[nz] == 0):
        return math.inf
    return float(np.sum(p[nz] * np.log(p[nz] / q[nz])))
