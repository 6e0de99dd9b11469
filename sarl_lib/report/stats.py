"""Welch's test: the one statistics helper of the conclusions and chapter 8.

Two-sided, unequal variances (scipy's ``ttest_ind`` and ``ttest_ind_from_stats``, ``equal_var=False``),
so a table's Welch t and p and a conclusion's t come from the same arithmetic.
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
