"""The ratings-and-comparisons GP: its evidence search, its EPD and a mixed trial (issue 19, chapter 9).

Data as :mod:`benchmarks.bench_gp`'s (D = 8 segment means ~U(0, 0.6), a viapoint-like utility of segment
2's means), but 60 *comparisons* of random pairs of 120 points instead of ratings, answered by the probit
with the computer expert's default comparison noise (sqrt(2) x 0.004). Fixed seed, one BLAS thread,
medians over interleaved repeats after a warm-up (which compiles the QP).

* ``pref_fit_ms``        the bounded Laplace-evidence search (:func:`sarl_lib.pref_search.fit`, trust region)
* ``pref_fit_ms_lbfgsb`` the same search by L-BFGS-B (same evidence, box and start)
* ``pref_fit_ratio``     their ratio (target <= 2)
* ``pref_lml_gap``       the trust region's log evidence minus L-BFGS-B's (target >= -1e-6)
* ``pref_epd_ms``        the comparison EPD of all 45 pairs of a 10-rollout batch, single GP fitted to 8
  ratings and 10 comparisons (:func:`sarl_lib.epd.expected_comparison_divergence`)
* ``pref_trial_ratio``   CPU time of a mixed viapoint trial (single GP, feedback "mixed") over a ratings
  trial's, same seed and settings (8 initial demonstrations, tol 0.1, 20 updates; target <= 1.5), each
  the lowest of two runs after a warm-up trial
"""

from __future__ import annotations

import dataclasses
import time
import warnings

import numpy as np
from threadpoolctl import threadpool_limits

from sarl_lib import pibb, pref_gp, pref_search, seeding, tasks
from sarl_lib.epd import expected_comparison_divergence
from sarl_lib.experts import ExpertConfig, make_expert
from sarl_lib.learner import LearnerConfig, run_trial
from sarl_lib.reward_models import SingleGPModel

SEED = 20170315
N_COMPARISONS = 60
REPEATS = 5
SIGMA_C = np.sqrt(2.0) * 0.004
TRIAL_UPDATES = 20


def _utility(X: np.ndarray) -> np.ndarray:
    return -((X[:, 1] - 0.3) ** 2 + (X[:, 5] - 0.6) ** 2)


def data(seed: int = SEED) -> pref_gp.PrefData:
    """60 comparisons of 8-D points (module docstring)."""
    rng = np.random.default_rng(seed)
    Xa, Xb = rng.uniform(0.0, 0.6, (2, N_COMPARISONS, 8))
    d = _utility(Xa) - _utility(Xb) + SIGMA_C * rng.standard_normal(N_COMPARISONS)
    return pref_gp.pref_data(np.empty((0, 8)), np.empty(0), Xa, Xb, np.where(d > 0, 1, -1))


def _ms(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) * 1e3


def bench_fit() -> dict[str, float]:
    d = data()
    fits = {
        m: (lambda m=m: pref_search.fit(d, rng=np.random.default_rng(0), method=m))
        for m in ("trust-region-cvxpy", "lbfgsb")
    }
    results = {m: f() for m, f in fits.items()}
    times: dict[str, list[float]] = {m: [] for m in fits}
    for _ in range(REPEATS):
        for m, f in fits.items():
            times[m].append(_ms(f))
    ms = {m: float(np.median(v)) for m, v in times.items()}
    return {
        "pref_fit_ms": ms["trust-region-cvxpy"],
        "pref_fit_ms_lbfgsb": ms["lbfgsb"],
        "pref_fit_ratio": ms["trust-region-cvxpy"] / ms["lbfgsb"],
        "pref_lml_gap": results["trust-region-cvxpy"].lml - results["lbfgsb"].lml,
    }


def _trajs(rng: np.random.Generator, n: int) -> np.ndarray:
    t = np.linspace(0.0, 1.0, 800)
    base = np.stack([0.5 * t, 0.5 - 0.2 * t], axis=1)
    bumps = np.stack([np.sin(np.pi * t * (j + 1)) for j in range(4)], axis=1)
    return base[None] + np.einsum("tj,njd->ntd", bumps, rng.normal(0.0, 0.05, size=(n, 4, 2)))


def bench_epd() -> dict[str, float]:
    rng = np.random.default_rng(SEED)
    task = tasks.TaskConfig(task="viapoint")
    model, trajs = SingleGPModel.empty(False), _trajs(rng, 28)
    true = np.array([tasks.true_return(t, task) for t in trajs])
    for k in range(8):
        model = model.add(trajs[k], float(true[k] + 0.004 * rng.standard_normal()))
    for k in range(8, 28, 2):
        model = model.add_comparison(trajs[k], trajs[k + 1], "a" if true[k] > true[k + 1] else "b")
    model = model.refit(None, rng=rng, method="trust-region-cvxpy")
    batch = _trajs(rng, 10)
    expected_comparison_divergence(model, batch, 10.0)
    return {
        "pref_epd_ms": float(
            np.median([_ms(lambda: expected_comparison_divergence(model, batch, 10.0)) for _ in range(9)])
        )
    }


def bench_trial(repeats: int = 2) -> dict[str, float]:
    """Each trial's CPU time the lowest of ``repeats`` runs, the two kinds alternating, after one warm-up
    trial (the arm's pybullet client and the first imports are not a trial's cost)."""
    task = tasks.TaskConfig(task="viapoint")
    expert = make_expert(task, ExpertConfig())
    cfgs = {
        feedback: LearnerConfig(
            task=task,
            reward="single",
            tol=0.1,
            n_initial=8,
            pibb=pibb.PIBBConfig(n_updates=TRIAL_UPDATES),
            seed=seeding.trial_seed(1, 0),
            feedback=feedback,
        )
        for feedback in ("ratings", "mixed")
    }
    run_trial(dataclasses.replace(cfgs["ratings"], pibb=pibb.PIBBConfig(n_updates=1)), expert)
    cpu = {feedback: float("inf") for feedback in cfgs}
    for _ in range(repeats):
        for feedback, cfg in cfgs.items():
            t0 = time.process_time()
            run_trial(cfg, expert)
            cpu[feedback] = min(cpu[feedback], time.process_time() - t0)
    return {"pref_trial_ratio": cpu["mixed"] / cpu["ratings"]}


def run() -> dict[str, float]:
    with threadpool_limits(1), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # bound warnings: irrelevant features end on their upper bound
        return {**bench_fit(), **bench_epd(), **bench_trial()}
