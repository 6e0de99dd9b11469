"""The numbers of chapter 4's two "What this run shows".

For ``notebooks/ch4_active_reward_learning.ipynb``: the ML-II searches and the fitted GP (thesis 4-3-1,
4-3-3), and EPD over one batch (thesis 4-4-1, Fig. 4-2).

* :func:`bound_table` -- per data set and search the hyperparameters that end on the box;
* :func:`search_findings` -- the two searches compared, from the search table and :func:`bound_table`;
* :func:`fit_findings` -- the fitted single GP on held-out rollouts;
* :func:`epd_findings` -- the first pass of the query loop over the batch of the first active query.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd
import scipy.stats

from sarl_lib import gp, gp_search
from sarl_lib.report.model_inputs import input_spread
from sarl_lib.runs import search_comparison

TRUST_REGION, LBFGSB = "trust-region-cvxpy", "lbfgsb"


def bound_table(
    datasets: Mapping[str, tuple[np.ndarray, np.ndarray]],
    fits: Mapping[tuple, Any],
    methods: Sequence[str] = gp_search.METHODS,
):
    """The hyperparameters that end on the search box, per fit.

    DataFrame, one row per data set and method: ``dataset``, ``method``, ``on lower bound``, ``on upper
    bound`` (comma-separated :func:`sarl_lib.gp.hyperparameter_names` of the one-start fit
    ``fits[(dataset, method, 0)]`` on that side of the box of ``datasets[dataset] = (X (n, D), y (n,))``)."""
    return pd.DataFrame(
        [
            {
                "dataset": name,
                "method": method,
                **{
                    f"on {side} bound": ", ".join(v)
                    for side, v in search_comparison.bound_sides(
                        *datasets[name], fits[(name, method, 0)]
                    ).items()
                },
            }
            for name in datasets
            for method in methods
        ]
    )


@dataclass(frozen=True)
class SearchFindings:
    """The trust region (cvxpy) against L-BFGS-B, in nats of log marginal likelihood.

    One start: ``max_gap`` (largest |lml difference|, on data set ``max_gap_dataset``), ``n_higher`` /
    ``n_lower`` data sets where the trust region ends higher / lower (by more than 1e-6) of ``n_datasets``;
    with restarts: ``max_restart_gap``. ``n_capped`` of ``n_one_start`` data sets used the trust region's
    whole QP budget; ``capped_differences`` per such data set ``(dataset, hyperparameter, trust region value,
    L-BFGS-B value)`` of the log hyperparameter that differs most. ``lbfgsb_evals`` and
    ``trust_region_evals``: (min, max) likelihood evaluations per fit. Bounds: ``n_long`` of ``n_fits`` fits
    end with a length scale on its upper bound (up to ``max_long`` in one fit); ``noise_low`` the ``(dataset,
    method)`` fits whose noise ends on its lower bound."""

    max_gap: float
    max_gap_dataset: str
    n_higher: int
    n_lower: int
    n_datasets: int
    max_restart_gap: float
    n_capped: int
    n_one_start: int
    capped_differences: tuple[tuple[str, str, float, float], ...]
    lbfgsb_evals: tuple[int, int]
    trust_region_evals: tuple[int, int]
    n_long: int
    n_fits: int
    max_long: int
    noise_low: tuple[tuple[str, str], ...]


def _largest_difference(name: str, fits: Mapping[tuple, Any]) -> tuple[str, str, float, float]:
    a, b = (np.asarray(fits[(name, m, 0)].log_params, float) for m in (TRUST_REGION, LBFGSB))
    i = int(np.argmax(np.abs(a - b)))
    return name, gp.hyperparameter_names(len(a) - 2)[i], float(a[i]), float(b[i])


def search_findings(search, sides, fits: Mapping[tuple, Any]) -> SearchFindings:
    """The two ML-II searches compared, from their tables.

    :class:`SearchFindings` of ``search`` (DataFrame, one row per fit: ``dataset``, ``method``, ``starts``,
    ``lml``, ``n_evals``, ``hit_cap``, as :func:`sarl_lib.runs.search_comparison.compare_searches`), ``sides``
    (:func:`bound_table`) and ``fits`` (``(dataset, method, restarts) -> FitResult``)."""
    one = search[search["starts"] == 1]
    by_method = one.pivot(index="dataset", columns="method", values="lml")
    gap = by_method[TRUST_REGION] - by_method[LBFGSB]
    restart_best = search[search["starts"] > 1].pivot(index="dataset", columns="method", values="lml")
    capped = one[one["hit_cap"] == True]["dataset"].tolist()  # noqa: E712 (None for L-BFGS-B)
    ev = one.pivot(index="dataset", columns="method", values="n_evals")
    noise_low = sides[sides["on lower bound"].str.contains("noise")]
    long_ls = sides["on upper bound"].str.count("length_scale")
    return SearchFindings(
        max_gap=float(gap.abs().max()),
        max_gap_dataset=str(gap.abs().idxmax()),
        n_higher=int((gap > 1e-6).sum()),
        n_lower=int((gap < -1e-6).sum()),
        n_datasets=len(gap),
        max_restart_gap=float((restart_best[TRUST_REGION] - restart_best[LBFGSB]).abs().max()),
        n_capped=len(capped),
        n_one_start=len(one) // 2,
        capped_differences=tuple(_largest_difference(n, fits) for n in capped),
        lbfgsb_evals=(int(ev[LBFGSB].min()), int(ev[LBFGSB].max())),
        trust_region_evals=(int(ev[TRUST_REGION].min()), int(ev[TRUST_REGION].max())),
        n_long=int((long_ls > 0).sum()),
        n_fits=len(sides),
        max_long=int(long_ls.max()),
        noise_low=tuple((r.dataset, r.method) for r in noise_low.itertuples()),
    )


@dataclass(frozen=True)
class FitFindings:
    """The fitted GP on the held-out rollouts, per label.

    The fitted GP per label: ``rmse`` of its predictive mean against the noiseless returns of the
    held-out rollouts, spread over ``y_min`` ... ``y_max``; ``noise`` its σ_n; ``shortest`` the names of the
    two inputs with the shortest length scales relative to their spread (in input order). ``expert_noise_std``
    = σ/√12, the std of the expert's σ·U(0, 1) noise."""

    rmse: Mapping[str, float]
    y_min: float
    y_max: float
    noise: Mapping[str, float]
    shortest: Mapping[str, tuple[str, ...]]
    expert_noise_std: float


def fit_findings(
    posts: Mapping[str, gp.Posterior],
    X_test: np.ndarray,
    y_test: np.ndarray,
    input_names: Sequence[str],
    sigma_expert: float,
) -> FitFindings:
    """How well each fitted GP predicts the held-out returns.

    :class:`FitFindings` of the posteriors ``posts`` (label -> :func:`sarl_lib.gp.posterior` on the rated
    inputs ``X (n, D)``, ``D = len(input_names)``) on the held-out inputs ``X_test (m, D)`` with noiseless
    returns ``y_test (m,)``; ``sigma_expert`` the expert's noise scale σ."""
    y_test = np.asarray(y_test, float)
    rmse = {
        label: float(np.sqrt(np.mean((gp.predict(p, X_test)[0] - y_test) ** 2))) for label, p in posts.items()
    }
    noise = {label: float(np.exp(p.log_params[-1])) for label, p in posts.items()}
    d = len(input_names)
    rel = {label: np.log10(np.exp(p.log_params[:d]) / input_spread(p.X)) for label, p in posts.items()}
    shortest = {label: tuple(input_names[i] for i in sorted(np.argsort(r)[:2])) for label, r in rel.items()}
    return FitFindings(
        rmse, float(y_test.min()), float(y_test.max()), noise, shortest, sigma_expert / np.sqrt(12)
    )


@dataclass(frozen=True)
class EPDFindings:
    """The first pass of the query loop of the first active query.

    The first pass of the query loop over the batch of the learner's first active query (ids are the
    learner's rollout ids; ranks 1 = largest).

    ``update`` (0-based), ``n_batch`` rollouts, ``n_reused`` of them reused; ``n_above`` exceed ``tol``
    (λ_a). The nominee (arg max EPD) ``nominee`` with ``nominee_epd``, the ``std_rank`` of its predictive std
    and its current PI^BB weight ``weight`` (``weight_rank``), its weight at μ + σ and μ − σ
    (``weight_plus``, ``weight_minus``). ``rho``: Spearman's ρ between EPD and σ over the batch. The most
    uncertain other rollout ``runner_up`` with ``runner_up_std``, ``runner_up_weight``, ``runner_up_epd``, and
    ``runner_up_can_be_min`` (a rating at μ − σ would be the batch's lowest return). ``asked``: ids asked in
    this batch; ``last_max_epd`` and ``last_reason`` of the pass that ended the loop."""

    update: int
    n_batch: int
    n_reused: int
    n_above: int
    tol: float
    nominee: int
    nominee_epd: float
    std_rank: int
    weight: float
    weight_rank: int
    weight_plus: float
    weight_minus: float
    rho: float
    runner_up: int
    runner_up_std: float
    runner_up_weight: float
    runner_up_epd: float
    runner_up_can_be_min: bool
    asked: tuple[int, ...]
    last_max_epd: float
    last_reason: str


def epd_findings(walk) -> EPDFindings:
    """The numbers of Fig. 4-2 from a single-GP EPD walkthrough.

    :class:`EPDFindings` of ``walk`` (a :class:`sarl_lib.runs.walkthrough.EPDWalkthrough` of a single-GP
    learner: K rollouts, breakdown arrays ``mean, std, current (K,)``, ``epd (K, 1)``, ``sigma_weights
    (K, 1, 2, K)``)."""
    first = walk.rounds[0].breakdown
    j, _ = first.nominee()
    K = len(walk.rollout_ids)
    k2 = max((k for k in range(K) if k != j), key=lambda k: first.std[k])
    last = walk.rounds[-1]
    return EPDFindings(
        update=walk.update,
        n_batch=K,
        n_reused=int(sum(walk.reused)),
        n_above=int(np.sum(first.epd[:, 0] > walk.tol)),
        tol=walk.tol,
        nominee=walk.rollout_ids[j],
        nominee_epd=float(first.epd[j, 0]),
        std_rank=int(np.sum(first.std > first.std[j])) + 1,
        weight=float(first.current[j]),
        weight_rank=int(np.sum(first.current > first.current[j])) + 1,
        weight_plus=float(first.sigma_weights[j, 0, 0, j]),
        weight_minus=float(first.sigma_weights[j, 0, 1, j]),
        rho=float(scipy.stats.spearmanr(first.epd[:, 0], first.std).statistic),
        runner_up=walk.rollout_ids[k2],
        runner_up_std=float(first.std[k2]),
        runner_up_weight=float(first.current[k2]),
        runner_up_epd=float(first.epd[k2, 0]),
        runner_up_can_be_min=bool(first.mean[k2] - first.std[k2] < np.min(np.delete(first.mean, k2))),
        asked=tuple(walk.rollout_ids[r.asked] for r in walk.rounds if r.asked is not None),
        last_max_epd=float(last.breakdown.epd.max()),
        last_reason=last.reason,
    )
