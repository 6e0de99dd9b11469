"""The step of the ML-II trust-region search, in numpy.

The steps of :func:`sarl_lib.gp_search.trust_region`. A step d ``(p,)`` minimises the quadratic model m(d) =
g'd + 1/2 d'Hd of f = -lml (``g (p,)``, exact Hessian ``H (p, p)``) over the search box, shifted to the
current point (lo <= d <= hi, lo <= 0 <= hi), and a trust region of radius r. Most steps are decided here,
without a QP:

* :func:`region_step` -- entries on a bound that the gradient pushes out stay there (the eps-active set of
  Bertsekas' projected Newton method); the others take the exact l2 trust-region step of the model reduced
  to them (Moré & Sorensen 1983, :func:`shifted_step`); entries that would cross the box are moved onto the
  bound they cross and the rest solved again. None when that is not a KKT point of the model in the box
  and the region: the box decides the step, and the caller solves the box QP (cvxpy, :mod:`sarl_lib.boxqp`)
  with the positive definite :func:`curvature_model`.
* :func:`cauchy_step` -- the fallback when the QP's step does not decrease the model.
* :func:`tail_step` -- at a stationary point, the entries still heading for a bound moved onto it.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "EIG_FLOOR",
    "TAIL_STEP",
    "cauchy_step",
    "curvature_model",
    "region_step",
    "shifted_step",
    "tail_step",
]

#: Smallest curvature a model keeps, relative to the largest |eigenvalue| of the Hessian.
EIG_FLOOR = 1e-8
#: Rounds of :func:`region_step` (each moves the entries that cross the box onto their bounds).
ROUNDS = 4
#: Shortest Newton step (log units) towards a bound at which :func:`tail_step` moves an entry onto it.
TAIL_STEP = 0.25
#: Relative accuracy of |d| = r in :func:`shifted_step` (Newton's iterates converge quadratically).
RADIUS_RTOL = 1e-10


def curvature_model(H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(B, U)``: a positive definite model B = U'U of H.

    H ``(p, p)`` is the Hessian of f = -lml. B = H where H is positive definite (Newton's model, exact near a
    maximum of the likelihood); otherwise every eigenvalue lambda of H is replaced by max(|lambda|, EIG_FLOOR
    max |lambda|), so the model keeps the size of the curvature in every direction and climbs out along the
    negative ones (the trust region bounds the step). U is upper triangular.
    """
    try:
        return H, np.linalg.cholesky(H).T
    except np.linalg.LinAlgError:
        lam, V = np.linalg.eigh(H)
        top = float(np.max(np.abs(lam))) if np.all(np.isfinite(lam)) else 0.0
        lam = np.maximum(np.abs(lam), max(EIG_FLOOR * top, 1e-300))
        B = (V * lam) @ V.T
        return B, np.linalg.qr(np.sqrt(lam)[:, None] * V.T, mode="r")


def shifted_step(lam: np.ndarray, c: np.ndarray, r: float) -> tuple[float, np.ndarray]:
    """``(mu, w)``: the exact l2 trust-region step in an eigenbasis.

    The model has eigenvalues ``lam (q,)`` and gradient ``c (q,)`` in its eigenbasis; w = -c / (lam + mu)
    (Moré & Sorensen 1983). mu = 0 (Newton's step) when all lam exceed EIG_FLOOR max |lam| and |w| <= r;
    otherwise mu >= max(0, -min lam) solves the secular equation |w(mu)| = r by Newton's method on
    1/|w(mu)| - 1/r (concave, so the iterates increase to the root from the left). In the hard case (c has no
    component along the lowest eigenvector and |w| < r at the smallest mu) the lowest eigenvector fills the
    step to |w| = r.
    """
    floor = EIG_FLOOR * max(float(np.max(np.abs(lam))), 1e-300)
    if lam[0] > floor:
        w = -c / lam
        if float(np.sqrt(w @ w)) <= r:
            return 0.0, w
    mu = max(0.0, -float(lam[0])) + (floor if lam[0] <= floor else 0.0)
    w = -c / (lam + mu)
    nw = float(np.sqrt(w @ w))
    if nw < r and lam[0] <= floor:  # hard case
        w[0] = np.sqrt(max(r * r - float(w[1:] @ w[1:]), 0.0)) * (1.0 if c[0] <= 0.0 else -1.0)
        return mu, w
    for _ in range(60):
        if abs(nw - r) <= RADIUS_RTOL * r:
            break
        q2 = float(np.sum(c * c / (lam + mu) ** 3))
        mu += (nw / r - 1.0) * nw * nw / q2
        w = -c / (lam + mu)
        nw = float(np.sqrt(w @ w))
    return mu, w


def region_step(
    g: np.ndarray, H: np.ndarray, lo: np.ndarray, hi: np.ndarray, r: float, eps: float
) -> np.ndarray | None:
    """The model's minimiser on the face the box holds, or None.

    The step d ``(p,)`` that minimises g'd + 1/2 d'Hd over lo <= d <= hi and |d|_2 <= r on the face the
    box holds, when that face decides it (the minimiser itself for a positive definite H), else None (the
    caller then solves the box QP).

    The entries within ``eps`` of a bound (hi_i <= eps or lo_i >= -eps) that the gradient pushes onto it
    (g_i < 0, resp. g_i > 0) move onto it (``eps`` below the radius, so that the bound is the box's). The
    free entries F take the :func:`shifted_step` of the model reduced to them, with gradient g_F + H_FA d_A
    and radius (r^2 - |d_A|^2)^1/2. Free entries that leave the box are moved onto the bound they cross and
    the free ones solved again (at most ROUNDS times). The result is a KKT point of the problem -- and, H_FF
    + mu I being positive semidefinite, its solution on that face -- when every bound-held entry's
    multiplier (g + H d + mu d)_i still pushes outwards; otherwise None.
    """
    up = (hi <= eps) & (g < 0.0)
    down = (lo >= -eps) & (g > 0.0) & ~up
    for _ in range(ROUNDS):
        bind = up | down
        d = np.where(up, hi, np.where(down, lo, 0.0))
        free = ~bind
        r_free2 = r * r - float(d @ d)
        if r_free2 <= 0.0:
            return None
        mu = 0.0
        if not np.any(bind):  # the common case: nothing held, the whole model
            lam, V = np.linalg.eigh(H)
            mu, w = shifted_step(lam, V.T @ g, r)
            d = V @ w
        elif np.any(free):
            rhs = g[free] + H[np.ix_(free, bind)] @ d[bind]
            lam, V = np.linalg.eigh(H[np.ix_(free, free)])
            mu, w = shifted_step(lam, V.T @ rhs, float(np.sqrt(r_free2)))
            d[free] = V @ w
        over, under = free & (d > hi), free & (d < lo)
        if not (np.any(over) or np.any(under)):
            mult = g + H @ d + mu * d
            return d if np.all(mult[up] <= 0.0) and np.all(mult[down] >= 0.0) else None
        up, down = up | over, down | under
    return None


def cauchy_step(g: np.ndarray, B: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """A model-decreasing step along the projected steepest descent path.

    clip(-t g, lo, hi), with t the model's minimiser along -g (g'g / g'Bg), halved until the model
    decreases: the fallback when the QP's step does not decrease the model (its solution is only as
    accurate as the solver's tolerances).
    """
    t = float(g @ g) / max(float(g @ B @ g), 1e-300)
    for _ in range(60):
        d = np.clip(-t * g, lo, hi)
        if -float(g @ d + 0.5 * d @ B @ d) > 0.0:
            break
        t *= 0.5
    return d


def tail_step(g: np.ndarray, H: np.ndarray, lo: np.ndarray, hi: np.ndarray, eps: float) -> np.ndarray | None:
    """The step ``(p,)`` moving entries still heading for a bound onto it.

    The entries whose Newton step heads for a bound by TAIL_STEP or more move onto it, the others stay;
    None if there are none or H is not positive definite on the free entries (those not held by the
    eps-active rule of :func:`region_step`).

    For a search that has met its gradient rule: in log space the likelihood approaches its bounds along
    exponential tails (a length scale growing past the spread of its feature, the noise shrinking below
    the resolution of the ratings), where f = c + a exp(-2 |u - u_bound|)-like, Newton's step stays about
    1/2 whatever the gradient and convergence is linear; the gradient rule stops such an entry short of
    the bound, by up to GTOL / 2 in f. The caller keeps the step only if f decreases.
    """
    held = ((hi <= eps) & (g < 0.0)) | ((lo >= -eps) & (g > 0.0))
    free = ~held
    if not np.any(free):
        return None
    try:
        c = np.linalg.cholesky(H[np.ix_(free, free)])
    except np.linalg.LinAlgError:
        return None
    d = np.zeros(len(g))
    d[free] = -np.linalg.solve(c.T, np.linalg.solve(c, g[free]))
    up, down = free & (d >= TAIL_STEP), free & (d <= -TAIL_STEP)
    if not (np.any(up) or np.any(down)):
        return None
    return np.where(up, hi, np.where(down, lo, 0.0))
