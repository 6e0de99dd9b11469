"""GP hyperparameter fits: the cvxpy trust-region search against scipy's L-BFGS-B and scikit-learn.

n = 60 ratings at D = 8 (segment means, feature-major [mx1..4, my1..4]) and D = 16 (plus the segment
variances [vx1..4, vy1..4]), synthetic but shaped like the learner's data: means ~U(0, 0.6), variances
~U(0, 0.02), ratings a smooth function of a few features (a viapoint term on segment 2's means; at D = 16
also a viaplane term on segment 4's x mean and variance) plus noise of std 0.004. Fixed seed.

All three fits use the same data, bounds (:meth:`sarl_lib.gp_search.Bounds.from_data`) and start (the
original's data-driven rule). Times are medians over interleaved repeats, after one warm-up fit that also
compiles the QP; one BLAS thread, as in the trial workers. Keys, per dimension (suffix ``_d8``/``_d16``)
and once unsuffixed for the worse of the two (max for times, ratio and solves, min for the gap):

* ``gp_fit_ms``         our fit ("trust-region-cvxpy")
* ``gp_qp_solves``      cvxpy QP solves in that fit (only the steps the box decides; the others are numpy)
* ``gp_fit_ms_lbfgsb``  scipy L-BFGS-B fit (``method="lbfgsb"``)
* ``gp_fit_ratio``      gp_fit_ms / gp_fit_ms_lbfgsb (target <= 1.5)
* ``gp_lml_gap``        our LML minus L-BFGS-B's (target >= -1e-6)
* ``gp_fit_ms_sklearn`` scikit-learn's GaussianProcessRegressor.fit with the same kernel, bounds, start

and once, over the fits of one recorded learner trial (single GP with variance features, D = 16, on the
viapoint + viaplane task of Section 6-5-1, computer expert, the quick profile's 20 updates): the trial
is run, the (X, y) of each of its GP fits are taken from its final model (the learner refits after the
initial demonstrations and after every query, so fit k saw the first n_initial + k ratings) and refitted:

* ``gp_fit_cap_hits``   fits that stop at the step cap (``FitResult.stop == "cap"``; target 0)
* ``gp_fit_trial_fits`` how many fits that trial made
"""

from __future__ import annotations

import time
import warnings

import numpy as np
from threadpoolctl import threadpool_limits

from sarl_lib import gp_search, pibb, seeding, tasks
from sarl_lib.experts import ExpertConfig, make_expert
from sarl_lib.learner import LearnerConfig, run_trial

N_RATINGS = 60
DIMS = (8, 16)
REPEATS = 9
SEED = 20170315
NOISE = 0.004


def data(dim: int, seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """Benchmark inputs ``X (60, dim)`` and ratings ``y (60,)``."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(0.0, 0.6, (N_RATINGS, 8))
    y = -((X[:, 1] - 0.3) ** 2 + (X[:, 5] - 0.6) ** 2)  # viapoint-like: segment 2's (mean x, mean y)
    if dim == 16:
        V = rng.uniform(0.0, 0.02, (N_RATINGS, 8))
        y = y - (V[:, 3] + (X[:, 3] - 0.5) ** 2)  # viaplane-like: segment 4's x spread about x = 0.5
        X = np.hstack([X, V])
    return X, y + NOISE * rng.standard_normal(N_RATINGS)


def _sklearn_fit(X: np.ndarray, y: np.ndarray):
    """scikit-learn GPR with sigma_f^2 * RBF(l) + White(sigma_n^2), our bounds and start, L-BFGS-B."""
    # late: scikit-learn, only the comparison line needs it, takes seconds to import
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    b, x0 = gp_search.Bounds.from_data(X, y), np.exp(gp_search.initial_log_params(X, y))
    lo, hi = np.exp(b.lower), np.exp(b.upper)
    kernel = ConstantKernel(x0[-2] ** 2, (lo[-2] ** 2, hi[-2] ** 2)) * RBF(
        x0[:-2], list(zip(lo[:-2], hi[:-2]))
    ) + WhiteKernel(x0[-1] ** 2, (lo[-1] ** 2, hi[-1] ** 2))
    return GaussianProcessRegressor(kernel, alpha=0.0, normalize_y=False, n_restarts_optimizer=0).fit(X, y)


def _timed(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return (time.perf_counter() - t0) * 1e3, out


def bench_dim(dim: int) -> dict[str, float]:
    """The six figures for one input dimension."""
    X, y = data(dim)
    fits = {
        "ours": lambda: gp_search.fit(X, y, rng=np.random.default_rng(0), method="trust-region-cvxpy"),
        "lbfgsb": lambda: gp_search.fit(X, y, rng=np.random.default_rng(0), method="lbfgsb"),
        "sklearn": lambda: _sklearn_fit(X, y),
    }
    times: dict[str, list[float]] = {k: [] for k in fits}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # bound warnings (irrelevant features) and sklearn's convergence ones
        results = {k: f() for k, f in fits.items()}  # warm-up; compiles the QP for this dimension
        for _ in range(REPEATS):
            for k, f in fits.items():
                times[k].append(_timed(f)[0])
    ms = {k: float(np.median(v)) for k, v in times.items()}
    return {
        "gp_fit_ms": ms["ours"],
        "gp_qp_solves": float(results["ours"].n_qp_solves),
        "gp_fit_ms_lbfgsb": ms["lbfgsb"],
        "gp_fit_ratio": ms["ours"] / ms["lbfgsb"],
        "gp_lml_gap": results["ours"].lml - results["lbfgsb"].lml,
        "gp_fit_ms_sklearn": ms["sklearn"],
    }


TRIAL_UPDATES = 20  # the quick profile's n_updates


def trial_fits() -> list[tuple[np.ndarray, np.ndarray]]:
    """The (X, y) of every GP fit of one var-single learner trial (see the module docstring)."""
    task = tasks.TaskConfig(task="viapoint_viaplane", w_point=1.0, w_plane=2.0)
    cfg = LearnerConfig(
        task=task,
        reward="single",
        variance_features=True,
        tol=0.01,
        n_initial=8,
        pibb=pibb.PIBBConfig(n_updates=TRIAL_UPDATES),
        seed=seeding.trial_seed(1, 0),
    )
    with threadpool_limits(limits=1):
        result = run_trial(cfg, make_expert(task, ExpertConfig(kind="computer", sigma=0.004)))
    X, y = result.model.gp.X, result.model.gp.y
    return [(X[:n], y[:n]) for n in range(cfg.n_initial, len(y) + 1)]


def bench_cap_hits() -> dict[str, float]:
    """Refit a recorded trial's fits; count those that stop at the step cap."""
    fits = trial_fits()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        stops = [gp_search.fit(X, y, rng=np.random.default_rng(0)).stop for X, y in fits]
    return {"gp_fit_cap_hits": float(stops.count("cap")), "gp_fit_trial_fits": float(len(fits))}


def run() -> dict[str, float]:
    """Per-dimension figures (``_d8``, ``_d16``), the worst case over the dimensions (unsuffixed) and the
    step-cap hits over a recorded trial's fits."""
    with threadpool_limits(limits=1):  # as the trial workers run (one BLAS thread each)
        per_dim = {dim: bench_dim(dim) for dim in DIMS}
    out: dict[str, float] = {}
    for key in per_dim[DIMS[0]]:
        for dim in DIMS:
            out[f"{key}_d{dim}"] = per_dim[dim][key]
        worst = min if key == "gp_lml_gap" else max
        out[key] = worst(per_dim[dim][key] for dim in DIMS)
    out.update(bench_cap_hits())
    return out
