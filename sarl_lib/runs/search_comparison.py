"""The bounded ML-II searches side by side, timed and tabled.

Thesis 4-3-3: the cvxpy trust region against L-BFGS-B on the same data, inside the same box, from the
same starts. :func:`compare_searches` runs the fits; :func:`bound_sides` and :func:`hyperparameter_rows`
turn a fit into the rows of the chapter-4 tables.
"""

from __future__ import annotations

import time
import warnings
from typing import Any, Mapping, Sequence

import numpy as np

from sarl_lib import gp, gp_search


def compare_searches(
    datasets: Mapping[str, tuple[np.ndarray, np.ndarray]],
    *,
    methods: Sequence[str] = gp_search.METHODS,
    restarts: Sequence[int] = (0,),
    max_iter: int = 200,
    seed: int = 0,
):
    """Fit every dataset with every search and restart count.

    For each ``(X (n, D), y (n,))`` of ``datasets``, method and entry of ``restarts``,
    :func:`sarl_lib.gp_search.fit` runs inside the same data-scaled box (:meth:`gp_search.Bounds.from_data`)
    from the same starts (the original's data-driven one, plus random ones drawn from
    ``numpy.random.default_rng(seed)`` afresh per fit, so both methods see the same points). Bound warnings
    are collected in the result, not raised.

    Returns
    -------
    rows : list of dict, one per fit: dataset, n, D, method, starts, lml, n_evals, n_qp_solves,
        at_bounds (count and names), hit_cap (one start: whether the trust region used all ``max_iter``
        QP solves, i.e. stopped on the cap rather than on its tolerances; None for L-BFGS-B and for several
        starts, whose solves are summed), seconds (wall time of this fit)
    fits : dict ``(dataset, method, restarts) -> FitResult``
    """
    rows, fits = [], {}
    for name, (X, y) in datasets.items():
        for method in methods:
            for n_restarts in restarts:
                fit, seconds = _timed_fit(X, y, method, int(n_restarts), max_iter, seed)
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


def _timed_fit(
    X: np.ndarray, y: np.ndarray, method: str, n_restarts: int, max_iter: int, seed: int
) -> tuple[gp_search.FitResult, float]:
    """One :func:`sarl_lib.gp_search.fit` (bound warnings silenced) and its wall time in seconds."""
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gp_search.HyperparameterBoundWarning)
        fit = gp_search.fit(
            X, y, rng=np.random.default_rng(seed), method=method, n_restarts=n_restarts, max_iter=max_iter
        )
    return fit, time.perf_counter() - start


def _hit_cap(fit: gp_search.FitResult, method: str, n_restarts: int, max_iter: int) -> bool | None:
    """Whether a one-start trust-region fit stopped on the iteration cap.

    None when it cannot be told.
    """
    if method != "trust-region-cvxpy" or n_restarts:
        return None
    return fit.stop == "cap"


def bound_sides(
    X: np.ndarray, y: np.ndarray, fit: gp_search.FitResult, tol: float = 1e-6
) -> dict[str, list[str]]:
    """Hyperparameters of ``fit`` on the lower and upper side of its box.

    Returns ``{"lower": [...], "upper": [...]}``. Names as :func:`sarl_lib.gp.hyperparameter_names`; the box
    is :meth:`gp_search.Bounds.from_data` of ``X``, ``y``.
    """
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
    """One row per hyperparameter: its box and each fit's value.

    All as natural values. The box is :meth:`gp_search.Bounds.from_data`; length scales are in the units of
    the inputs, sigma_f and sigma_n in rating units.
    """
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
