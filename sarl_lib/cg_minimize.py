"""Polak-Ribiere conjugate gradients with a cubic/quadratic line search: the original's GP search.

The original fitted its GP hyperparameters with gpml's ``minimize`` (Rasmussen's conjugate-gradient
minimiser) with length -100: at most 100 function evaluations, no bounds (facts §6.3). This module is that
method, written here from its published description, not from its code:

* directions: Polak-Ribiere, s <- (g1'g1 - g0'g1) / (g0'g0) s - g1, reset to steepest descent when it is
  not a descent direction;
* line search: extrapolate while the slope is still steep and the value satisfies the sufficient-decrease
  test (cubic extrapolation, at most EXT times the last step, at least INT of the bracket beyond it);
  then interpolate (quadratic when the value rose above the start, else cubic, kept INT of the bracket from
  either end) until the Wolfe-Powell conditions hold: f(x + a s) <= f(x) + RHO a d0 and |d(a)| <= -SIG d0;
  at most MAX evaluations per line search;
* the first step is 1 / (1 - d0) (d0 = s's with s = -g), later ones the last step times
  min(RATIO, d_old / d_new);
* a failed line search restarts along the steepest descent from the best point so far; two failures in a
  row end the search;
* a point where f or its gradient is not finite during extrapolation is replaced by the midpoint of the
  bracket (bisection) and tried again.
"""

from __future__ import annotations

import math
from typing import Any, Callable, NamedTuple

import numpy as np

#: The line search's constants: INT (how close to a bracket end a new point may come), EXT (largest
#: extrapolation factor), MAX (evaluations per line search), RATIO (largest growth of the first step), SIG
#: and RHO (the Wolfe-Powell curvature and sufficient-decrease constants).
INT, EXT, MAX, RATIO, SIG = 0.1, 3.0, 20, 10.0, 0.1
RHO = SIG / 2.0
#: The original's evaluation budget: gpml ``minimize`` with length -100 (facts §6.3).
ORIGINAL_LENGTH = 100
_TINY = np.finfo(float).tiny


class _Counter:
    """f with the evaluation count and the best point seen (the search ends there)."""

    def __init__(self, f: Callable[[np.ndarray], tuple[float, np.ndarray]], length: int):
        self.f, self.length, self.n = f, length, 0

    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        self.n += 1
        value, grad = self.f(x)
        return float(value), np.asarray(grad, float)

    @property
    def left(self) -> int:
        return self.length - self.n


def _finite(value: float, grad: np.ndarray) -> bool:
    return math.isfinite(value) and bool(np.all(np.isfinite(grad)))


def _cubic_extrapolation(x1, f1, d1, x2, f2, d2) -> float:
    """The next trial step beyond ``x2`` from the cubic through (x1, f1, d1) and (x2, f2, d2)."""
    h = x2 - x1
    a = 6.0 * (f1 - f2) + 3.0 * (d2 + d1) * h
    b = 3.0 * (f2 - f1) - (2.0 * d1 + d2) * h
    disc = b * b - a * d1 * h
    x3 = x1 - d1 * h * h / (b + math.sqrt(disc)) if disc >= 0 and b + math.sqrt(disc) != 0 else math.nan
    if not math.isfinite(x3) or x3 < 0 or x3 > x2 * EXT:
        return x2 * EXT
    return max(x3, x2 + INT * h)


def _interpolation(x2, f2, d2, x4, f4, d4, f0) -> float:
    """A trial step inside the bracket [x2, x4]: quadratic when f4 > f0, else cubic; INT from the ends."""
    h = x4 - x2
    if f4 > f0:
        den = f4 - f2 - d2 * h
        x3 = x2 - 0.5 * d2 * h * h / den if den != 0 else math.nan
    else:
        a = 6.0 * (f2 - f4) / h + 3.0 * (d4 + d2)
        b = 3.0 * (f4 - f2) - (2.0 * d2 + d4) * h
        disc = b * b - a * d2 * h * h
        x3 = x2 + (math.sqrt(disc) - b) / a if disc >= 0 and a != 0 else math.nan
    if not math.isfinite(x3):
        x3 = 0.5 * (x2 + x4)
    return max(min(x3, x4 - INT * h), x2 + INT * h)


def _line_search(fun: _Counter, x, f0, g0, s, d0, x3, best):
    """One line search along ``s`` from ``x`` (value ``f0``, slope ``d0``), first trial step ``x3``.

    Returns (success, step, f3, g3); ``best`` ([f, x, g], the lowest point of this line search, ``x`` at
    its start) is updated in place. The extrapolation's cubic runs through the last two trial points.
    """
    budget = min(MAX, fun.left)
    x2, f2, d2, f3, g3, d3 = 0.0, f0, d0, f0, g0, d0
    while True:  # extrapolation
        ok = False
        while not ok and budget > 0:
            budget -= 1
            f3, g3 = fun(x + x3 * s)
            ok = _finite(f3, g3)
            if not ok:
                x3 = 0.5 * (x2 + x3)  # bisect towards the last good point and try again
        if not ok:
            return False, 0.0, f0, g0
        if f3 < best[0]:
            best[:] = [f3, x + x3 * s, g3]
        d3 = float(g3 @ s)
        if d3 > SIG * d0 or f3 > f0 + x3 * RHO * d0 or budget == 0:
            break
        x1, f1, d1, x2, f2, d2 = x2, f2, d2, x3, f3, d3
        x3 = _cubic_extrapolation(x1, f1, d1, x2, f2, d2)
    x4 = f4 = d4 = math.nan
    while (abs(d3) > -SIG * d0 or f3 > f0 + x3 * RHO * d0) and budget > 0:  # interpolation
        if d3 > 0 or f3 > f0 + x3 * RHO * d0:
            x4, f4, d4 = x3, f3, d3
        else:
            x2, f2, d2 = x3, f3, d3
        x3 = _interpolation(x2, f2, d2, x4, f4, d4, f0)
        budget -= 1
        f3, g3 = fun(x + x3 * s)
        if not _finite(f3, g3):
            return False, 0.0, f0, g0
        if f3 < best[0]:
            best[:] = [f3, x + x3 * s, g3]
        d3 = float(g3 @ s)
    success = abs(d3) < -SIG * d0 and f3 < f0 + x3 * RHO * d0
    return success, x3, f3, g3


def minimize(
    f: Callable[[np.ndarray], tuple[float, np.ndarray]], x0: np.ndarray, length: int = 100
) -> tuple[np.ndarray, float, int, int, str]:
    """Minimise ``f(x) -> (value, gradient (p,))`` from ``x0 (p,)`` with at most ``length`` evaluations.

    Returns ``(x, f(x), n_evals, n_line_searches, stop)``: the last accepted point (or, after a failed line
    search, the best point of that search), its value, the
    evaluations used, the successful line searches and why it stopped ("max_evals": the budget is spent;
    "step": two line searches in a row failed, as at a minimum to working precision; "failed": f is not
    finite at ``x0``).
    """
    fun = _Counter(f, int(length))
    x = np.array(x0, float)
    f0, g0 = fun(x)
    if not _finite(f0, g0):
        return x, f0, fun.n, 0, "failed"
    s = -g0
    d0 = float(-s @ s)
    x3 = 1.0 / (1.0 - d0)
    failed_last, n_ls = False, 0
    while fun.left > 0:
        if d0 == 0.0:  # zero gradient: a stationary point
            return x, f0, fun.n, n_ls, "step"
        best = [f0, x.copy(), g0]
        ok, step, f3, g3 = _line_search(fun, x, f0, g0, s, d0, x3, best)
        if ok:
            x, f0, n_ls = x + step * s, f3, n_ls + 1
            s = float(g3 @ g3 - g0 @ g3) / float(g0 @ g0) * s - g3  # Polak-Ribiere
            g0, d_old, d0 = g3, d0, float(g3 @ s)
            if d0 > 0:  # not a descent direction: steepest descent
                s, d0 = -g0, float(-g0 @ g0)
            x3 = step * min(RATIO, d_old / (d0 - _TINY))
            failed_last = False
            continue
        f0, x, g0 = best[0], best[1], best[2]  # back to the line search's best point, steepest descent
        if failed_last or fun.left <= 0:
            return x, f0, fun.n, n_ls, "step" if fun.left > 0 else "max_evals"
        s = -g0
        d0 = float(-s @ s)
        x3 = 1.0 / (1.0 - d0)
        failed_last = True
    return x, f0, fun.n, n_ls, "max_evals"


class Outcome(NamedTuple):
    """One search's outcome, the fields of :mod:`sarl_lib.gp_search`'s outcomes."""

    x: np.ndarray
    f: float
    n_qp: int
    n_steps: int
    stop: str
    g: np.ndarray | None = None


def gp_search_method(fun: Any, x0: np.ndarray, bounds: Any, max_iter: int) -> Outcome:
    """The original's GP search as a method of :data:`sarl_lib.gp_search.OPTIMISERS` ("cg-gpml").

    :func:`minimize` of ``fun`` (-lml and its gradient) from the unclipped start ``x0``, at most
    ORIGINAL_LENGTH evaluations (``fun.max_evals`` if fewer); no step cap (``max_iter`` unused) and no box
    (``bounds`` unused): :func:`sarl_lib.gp_search.fit` clips the end point into its box, which for this
    method is :func:`sarl_lib.gp_search.open_bounds`, the original's clamp at -10.
    """
    length = min(ORIGINAL_LENGTH, fun.max_evals or ORIGINAL_LENGTH)
    with np.errstate(all="ignore"):  # far out, lml is not finite: the line search bisects back
        x, f, _, n_ls, stop = minimize(fun, np.asarray(x0, float), length)
    return Outcome(x, f, 0, n_ls, stop)


def quietly(search: Callable[..., Any]) -> Callable[..., Any]:
    """``search`` (a method of :data:`sarl_lib.gp_search.OPTIMISERS`) with numpy's floating-point warnings
    off: in the original's open box the likelihood overflows far out, which the search handles (a
    non-finite value is a rejected step)."""

    def run(*args, **kwargs):
        with np.errstate(all="ignore"):
            return search(*args, **kwargs)

    return run
