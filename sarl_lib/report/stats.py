"""The report's statistics: Welch's test and the Kaplan-Meier estimate of censored counts.

Welch's test is two-sided, unequal variances (scipy's ``ttest_ind`` and ``ttest_ind_from_stats``,
``equal_var=False``), so a table's Welch t and p and a conclusion's t come from the same arithmetic. The
Kaplan-Meier estimate (chapter 9) is of a count that some trials never reach (right-censored at their total).
"""

from __future__ import annotations

import warnings
from typing import Sequence

import numpy as np
import scipy.stats


def welch(a: Sequence[float | None], b: Sequence[float | None]) -> tuple[float, float]:
    """Welch's t statistic and two-sided p-value of mean(a) - mean(b).

    None entries (a NaN stored as null) are left out; NaN, NaN when either side has fewer than two values
    or both have zero variance."""
    a, b = (
        np.asarray([x for x in a if x is not None], float),
        np.asarray([x for x in b if x is not None], float),
    )
    if len(a) < 2 or len(b) < 2 or (a.var() == 0 and b.var() == 0):
        return float("nan"), float("nan")
    with warnings.catch_warnings():  # nearly equal samples: scipy warns of precision loss, the result stands
        warnings.simplefilter("ignore", RuntimeWarning)
        res = scipy.stats.ttest_ind(a, b, equal_var=False)
    return float(res.statistic), float(res.pvalue)


def welch_from_stats(
    mean: float, std: float, n: int, t_mean: float, t_std: float, t_n: int
) -> tuple[float, float]:
    """Welch's test of a summary (mean, std, n) against another, e.g. the thesis's published one."""
    if n < 2 or not (std > 0 or t_std > 0):
        return float("nan"), float("nan")
    res = scipy.stats.ttest_ind_from_stats(mean, std, n, t_mean, t_std, t_n, equal_var=False)
    return float(res.statistic), float(res.pvalue)


def kaplan_meier(times: Sequence[float], observed: Sequence[bool]) -> tuple[np.ndarray, np.ndarray]:
    """Kaplan-Meier estimate of the survival function of right-censored times.

    ``times (n,)`` and ``observed (n,)`` (False: censored at that time, the event not seen by then). Returns
    ``(t (m,), S (m,))``: the distinct event times, ascending, and S(t) = P(T > t) just after each,
    the product over event times t_j <= t of (1 - d_j / n_j) (d_j events at t_j, n_j still at risk: times
    >= t_j, censored ones included, the usual convention that a censoring at t_j follows the events there)."""
    t, e = np.asarray(times, float), np.asarray(observed, bool)
    if t.shape != e.shape or t.ndim != 1:
        raise ValueError(f"times {t.shape} and observed {e.shape} must be two equal 1-d sequences")
    events = np.unique(t[e])
    at_risk = np.array([np.sum(t >= u) for u in events], float)
    died = np.array([np.sum((t == u) & e) for u in events], float)
    return events, np.cumprod(1.0 - died / at_risk)


def kaplan_meier_median(times: Sequence[float], observed: Sequence[bool]) -> float:
    """The Kaplan-Meier median: the first event time at which S(t) <= 1/2.

    ``inf`` when the estimate never falls to 1/2 (more than half of the trials censored before it does);
    NaN without trials."""
    if not len(times):
        return float("nan")
    t, s = kaplan_meier(times, observed)
    below = np.flatnonzero(s <= 0.5)
    return float(t[below[0]]) if below.size else float("inf")
