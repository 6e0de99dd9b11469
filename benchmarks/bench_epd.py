"""EPD of one batch: 10 rollouts x 4 segments x 2 sigma points (thesis 5-3), multi-GP model.

``epd_batch_ms`` is the closed-form EPD the learner uses (target <= 5 ms); ``epd_batch_ms_explicit`` is
the same quantity computed by conditioning each segment GP on each sigma point for real
(:func:`sarl_lib.gp.condition`, rank-one) and re-predicting, in the same process; ``epd_batch_ratio`` is
their ratio.
"""

from __future__ import annotations

import time

import numpy as np

from sarl_lib import gp, pibb
from sarl_lib.epd import expected_policy_divergence
from sarl_lib.reward_models import MultiGPModel

H = 10.0


def _trajs(rng: np.random.Generator, n: int) -> np.ndarray:
    t = np.linspace(0.0, 1.0, 800)
    base = np.stack([0.5 * t, 0.5 - 0.2 * t], axis=1)
    bumps = np.stack([np.sin(np.pi * t * (j + 1)) for j in range(4)], axis=1)
    return base[None] + np.einsum("tj,njd->ntd", bumps, rng.normal(0.0, 0.05, size=(n, 4, 2)))


def _model(rng: np.random.Generator, n_ratings: int) -> MultiGPModel:
    model = MultiGPModel.empty(variance=False)
    for traj in _trajs(rng, n_ratings):
        rating = -float(np.sum((traj[299] - (0.3, 0.6)) ** 2)) + 0.004 * rng.standard_normal()
        for s in range(4):
            model = model.add(traj, rating if s == 1 else 0.0, s)
    return model.refit(None, rng=rng, method="lbfgsb")


def _explicit(model: MultiGPModel, batch: np.ndarray) -> np.ndarray:
    X = model.inputs(batch)
    seg = np.stack([gp.predict(g.post, X[:, s])[0] for s, g in enumerate(model.gps)])
    current = pibb.weights(seg.sum(axis=0), H)
    out = np.zeros((len(batch), 4))
    for j in range(len(batch)):
        for s, g in enumerate(model.gps):
            mu, sd = gp.predict(g.post, X[j : j + 1, s])
            kls = []
            for y in (mu[0] + sd[0], mu[0] - sd[0]):
                new_seg = gp.predict(gp.condition(g.post, X[j, s], y), X[:, s])[0]
                p = pibb.weights(seg.sum(axis=0) - seg[s] + new_seg, H)
                kls.append(float(np.sum(p * np.log(p / current))))
            out[j, s] = np.mean(kls)
    return out


def _median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def run() -> dict[str, float]:
    rng = np.random.default_rng(0)
    model = _model(rng, 40)
    batch = _trajs(rng, 10)
    fast = expected_policy_divergence(model, batch, batch, H)
    slow = _explicit(model, batch)
    if not np.allclose(fast, slow, rtol=1e-6, atol=1e-12):
        raise AssertionError("closed-form EPD differs from explicit conditioning")
    ms = _median_ms(lambda: expected_policy_divergence(model, batch, batch, H), 200)
    ms_explicit = _median_ms(lambda: _explicit(model, batch), 20)
    return {"epd_batch_ms": ms, "epd_batch_ms_explicit": ms_explicit, "epd_batch_ratio": ms / ms_explicit}
