"""Discrete dynamic movement primitives (DMPs), one per tool coordinate.

As in the original implementation. The policy of the thesis (Section 1-1, 2-3-2) is a pair of discrete DMPs
[Ijspeert, Nakanishi, Schaal], one for tool x and one for tool y, with 20 radial basis functions each. This
module follows the original MATLAB implementation exactly (facts §3), quirks included:

* time constant ``tau = 0.5 / duration`` (the 0.5 s nominal convention), i.e. 0.0625 for 8 s;
* canonical phase by explicit Euler, ``x_1 = 1``, ``x_k = x_{k-1} (1 - alpha_x tau dt)``;
* centres ``c_i = exp(-alpha_x 0.5 (i-1)/(n_basis-1))`` (evenly spaced in time over the duration), widths
  ``h_i = 1 / (0.55 (c_{i+1} - c_i))**2`` with ``h_n = h_{n-1}``,
  basis ``psi_i(x) = exp(-h_i (x - c_i)**2 / 2)``;
* forcing ``f_k = x_k sum_i w_i psi_i(x_k) / (sum_i psi_i(x_k) + n_basis 1e-10)``, **no** (g - y0) amplitude
  scaling;
* transformation system with ``z_1 = 0``, ``y_1 = y0`` and, for k >= 2,
  ``zd_k = tau (alpha_z (beta_z (g - y_{k-1}) - z_{k-1}) + f_k)``, ``z_k = z_{k-1} + dt zd_k``,
  ``y_k = y_{k-1} + dt tau z_{k-1}`` (the position uses the *old* z).

With ``theta = 0`` this gives the reference (0.3393, 0.3643) at sample 300 and (0.4931, 0.3028) at sample 800
(facts §3): with this tau the spring-damper has not reached the goal after 8 s.

Shapes: ``theta`` is ``(2, n_basis)`` (row d = the weights of the DMP of tool coordinate d); a trajectory is
``(n_samples, 2)`` with ``n_samples = round(duration / dt)`` = 800; a batch is ``(n, n_samples, 2)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sarl_lib import config

__all__ = [
    "DMPConfig",
    "tau",
    "n_samples",
    "phase",
    "centres",
    "widths",
    "basis",
    "forcing_basis",
    "forcing",
    "integrate",
    "rollout",
    "rollout_batch",
    "target_forcing",
    "fit",
]

#: Regulariser of the basis normalisation, per basis function (Schaal's ``sum(psi + 1e-10)``).
PSI_EPS = 1e-10


@dataclass(frozen=True, kw_only=True)
class DMPConfig:
    """Parameters of the two DMPs (facts §3; thesis Section 1-1).

    Attributes
    ----------
    n_basis : int
        Radial basis functions per DMP (20).
    alpha_z, beta_z : float
        Transformation-system gains (25, 25/4): critically damped.
    alpha_x : float
        Canonical-system gain (25/3).
    duration : float
        Movement duration in seconds (8); ``tau = 0.5 / duration``.
    dt : float
        Sample time in seconds (0.01).
    start, goal : tuple of float
        Tool (x, y) start and goal in metres: (0, 0.5) and (0.5, 0.3).
    """

    n_basis: int = 20
    alpha_z: float = 25.0
    beta_z: float = 6.25
    alpha_x: float = 25.0 / 3.0
    duration: float = 8.0
    dt: float = 0.01
    start: tuple[float, float] = (0.0, 0.5)
    goal: tuple[float, float] = (0.5, 0.3)

    def __post_init__(self) -> None:
        config.check_int("DMPConfig.n_basis", self.n_basis, 2)
        for name in ("alpha_z", "beta_z", "alpha_x", "duration", "dt"):
            config.check_real(f"DMPConfig.{name}", getattr(self, name), 0.0, low_open=True)
        if self.dt > self.duration:
            raise ValueError(
                f"DMPConfig.dt must not exceed duration, got dt={self.dt!r} > duration={self.duration!r}"
            )
        for name in ("start", "goal"):
            object.__setattr__(self, name, config.check_pair(f"DMPConfig.{name}", getattr(self, name)))


def tau(cfg: DMPConfig) -> float:
    """Time constant ``0.5 / duration`` of the original (facts §3).

    0.0625 for the 8 s movement.
    """
    return 0.5 / cfg.duration


def n_samples(cfg: DMPConfig) -> int:
    """Number of samples ``round(duration / dt)`` (800)."""
    return int(round(cfg.duration / cfg.dt))


def _horizon(cfg: DMPConfig, horizon: int | None) -> int:
    if horizon is None:
        return n_samples(cfg)
    return config.check_int("horizon", horizon, 2)


def phase(cfg: DMPConfig, *, horizon: int | None = None) -> np.ndarray:
    """Canonical phase by explicit Euler (facts §3).

    ``x_1 = 1``, ``x_k = x_{k-1} (1 - alpha_x tau dt)``.

    Parameters
    ----------
    horizon : int, optional
        Number of samples; default ``n_samples(cfg)``. A longer horizon integrates past the duration with the
        same tau (used to check the goal attractor).

    Returns
    -------
    ndarray of shape (horizon,)
        Phase at samples 1..horizon (x(3 s) ~ 0.210, x(7.99 s) ~ 0.01542 for the defaults).
    """
    decay = 1.0 - cfg.alpha_x * tau(cfg) * cfg.dt
    factors = np.full(_horizon(cfg, horizon), decay)
    factors[0] = 1.0
    return np.cumprod(factors)  # the recursion itself, not decay**k, which rounds differently


def centres(cfg: DMPConfig) -> np.ndarray:
    """Basis centres ``c_i = exp(-alpha_x 0.5 (i-1)/(n_basis-1))``.

    From 1 down to exp(-alpha_x/2).

    Returns
    -------
    ndarray of shape (n_basis,)
    """
    return np.exp(-cfg.alpha_x * 0.5 * np.arange(cfg.n_basis) / (cfg.n_basis - 1))


def widths(cfg: DMPConfig) -> np.ndarray:
    """Basis widths ``h_i = 1 / (0.55 (c_{i+1} - c_i))**2`` (facts §3).

    The last width repeats the one before: ``h_n = h_{n-1}``.

    Returns
    -------
    ndarray of shape (n_basis,)
    """
    h = 1.0 / (0.55 * np.diff(centres(cfg))) ** 2
    return np.append(h, h[-1])


def basis(x: np.ndarray, cfg: DMPConfig) -> np.ndarray:
    """Gaussian basis ``psi_i(x) = exp(-h_i (x - c_i)**2 / 2)``.

    Parameters
    ----------
    x : ndarray of shape (m,)
        Phase values.

    Returns
    -------
    ndarray of shape (m, n_basis)
    """
    x = np.asarray(x, dtype=float)
    return np.exp(-0.5 * widths(cfg) * (x[:, None] - centres(cfg)) ** 2)


def forcing_basis(cfg: DMPConfig, *, horizon: int | None = None) -> np.ndarray:
    """Matrix ``Phi`` of the forcing term: ``f_k = Phi[k] @ w``.

    ``Phi[k, i] = x_k psi_i(x_k) / (sum_j psi_j(x_k) + n 1e-10)``.

    Returns
    -------
    ndarray of shape (horizon, n_basis)
        ``horizon`` defaults to ``n_samples(cfg)``, see :func:`phase`.
    """
    x = phase(cfg, horizon=horizon)
    psi = basis(x, cfg)
    return x[:, None] * psi / (psi.sum(axis=1, keepdims=True) + cfg.n_basis * PSI_EPS)


def forcing(thetas: np.ndarray, cfg: DMPConfig, *, horizon: int | None = None) -> np.ndarray:
    """Forcing terms of a batch of parameter matrices (facts §3).

    No amplitude scaling, as the original.

    Parameters
    ----------
    thetas : ndarray of shape (n, 2, n_basis)
    horizon : int, optional
        Number of samples, default ``n_samples(cfg)``.

    Returns
    -------
    ndarray of shape (n, horizon, 2)
        ``f[r, k, d]`` for rollout r, sample k+1, coordinate d.

    Notes
    -----
    The weighted sum is an elementwise product summed over the contiguous basis axis (no BLAS), so each row's
    result depends only on that row: this is what makes :func:`rollout_batch` bit-identical per row.
    """
    phi = forcing_basis(cfg, horizon=horizon)  # (T, B)
    f = (thetas[:, :, None, :] * phi[None, None, :, :]).sum(axis=-1)  # (n, 2, T)
    return np.ascontiguousarray(f.transpose(0, 2, 1))


def integrate(f: np.ndarray, cfg: DMPConfig) -> np.ndarray:
    """The original's explicit-Euler transformation system, given forcing terms (facts §3).

    ``z_1 = 0``, ``y_1 = y0``; for k >= 2: ``zd_k = tau (alpha_z (beta_z (g - y_{k-1}) - z_{k-1}) + f_k)``,
    ``z_k = z_{k-1} + dt zd_k``, ``y_k = y_{k-1} + dt tau z_{k-1}``.

    Parameters
    ----------
    f : ndarray of shape (n, n_samples, 2)
        Forcing terms (``f[:, 0]`` is not used: it would only drive z_1, which is fixed at 0).

    Returns
    -------
    ndarray of shape (n, n_samples, 2)
        Positions y_1..y_N.

    Notes
    -----
    The recurrence runs per rollout and coordinate on Python floats: the same IEEE operations in the same
    order as the elementwise array form (bit-identical to it, ``tests/test_dmp.py``), without an array
    operation's call overhead per sample, which costs more than the arithmetic (docs/performance.md).
    """
    t = tau(cfg)
    dt, az, bz = cfg.dt, cfg.alpha_z, cfg.beta_z
    dt_tau = dt * t  # ``dt * tau * z`` is evaluated left to right: (dt tau) z
    y = np.empty_like(f)
    for r in range(f.shape[0]):
        for d, (y_prev, g) in enumerate(zip(cfg.start, cfg.goal)):
            y_prev, z_prev, g = float(y_prev), 0.0, float(g)
            ys = [y_prev]
            for f_k in f[r, 1:, d].tolist():
                zd = t * (az * (bz * (g - y_prev) - z_prev) + f_k)
                y_prev = y_prev + dt_tau * z_prev
                z_prev = z_prev + dt * zd
                ys.append(y_prev)
            y[r, :, d] = ys
    return y


def rollout_batch(thetas: np.ndarray, cfg: DMPConfig, *, horizon: int | None = None) -> np.ndarray:
    """Reference trajectories of a batch of DMP parameter matrices.

    Parameters
    ----------
    thetas : ndarray of shape (n, 2, n_basis)
        Row d of ``thetas[r]`` holds the weights of the DMP of tool coordinate d (x, y).
    horizon : int, optional
        Number of samples, default ``n_samples(cfg)`` (800); longer horizons keep tau, see :func:`phase`.

    Returns
    -------
    ndarray of shape (n, horizon, 2)
        Tool (x, y) reference; sample 1 is the start. Row r is bit-identical to ``rollout(thetas[r], cfg)``.
    """
    thetas = np.asarray(thetas, dtype=float)
    if thetas.ndim != 3 or thetas.shape[1:] != (2, cfg.n_basis):
        raise ValueError(f"thetas must have shape (n, 2, {cfg.n_basis}), got {thetas.shape}")
    return integrate(forcing(thetas, cfg, horizon=horizon), cfg)


def rollout(theta: np.ndarray, cfg: DMPConfig, *, horizon: int | None = None) -> np.ndarray:
    """Reference trajectory of one DMP parameter matrix (thesis Section 1-1; facts §3).

    Parameters
    ----------
    theta : ndarray of shape (2, n_basis)
    horizon : int, optional
        Number of samples, default ``n_samples(cfg)`` (800).

    Returns
    -------
    ndarray of shape (horizon, 2)
    """
    theta = np.asarray(theta, dtype=float)
    if theta.shape != (2, cfg.n_basis):
        raise ValueError(f"theta must have shape (2, {cfg.n_basis}), got {theta.shape}")
    return rollout_batch(theta[None], cfg, horizon=horizon)[0]


def target_forcing(traj: np.ndarray, cfg: DMPConfig) -> np.ndarray:
    """Forcing terms under which :func:`integrate` reproduces ``traj`` exactly.

    The inverse of :func:`integrate`. From ``y_k = y_{k-1} + dt tau z_{k-1}``:
    ``z_k = (y_{k+1} - y_k) / (dt tau)`` for k = 1..N-1; from ``z_k = z_{k-1} + dt zd_k``:
    ``zd_k = (z_k - z_{k-1}) / dt``; then ``f_k = zd_k / tau - alpha_z (beta_z (g - y_{k-1}) - z_{k-1})``
    for k = 2..N-1. f_N moves only z_N, which no position depends on, so it is not determined.

    Parameters
    ----------
    traj : ndarray of shape (n_samples, 2)

    Returns
    -------
    ndarray of shape (n_samples - 2, 2)
        f_2..f_{N-1}. Exact when ``traj[1] == traj[0]`` (the scheme's z_1 = 0); otherwise the demonstration's
        initial velocity is kept in z_1 and the rollout, which starts at rest, cannot match it.
    """
    t = tau(cfg)
    z = np.diff(traj, axis=0) / (cfg.dt * t)  # z_1..z_{N-1}
    zd = np.diff(z, axis=0) / cfg.dt  # zd_2..zd_{N-1}
    g = np.asarray(cfg.goal)
    return zd / t - cfg.alpha_z * (cfg.beta_z * (g - traj[:-2]) - z[:-1])


def fit(traj: np.ndarray, cfg: DMPConfig) -> np.ndarray:
    """Imitation: least-squares DMP weights matching a demonstration's forcing.

    Solves ``min_w || Phi[1:N-1] w_d - f_d ||^2`` per coordinate d, with ``Phi`` from :func:`forcing_basis`
    and ``f_d`` from :func:`target_forcing`. The demonstration should start at ``cfg.start`` (at rest) and
    end near ``cfg.goal``: the start is not a parameter.

    Parameters
    ----------
    traj : ndarray of shape (n_samples, 2)

    Returns
    -------
    ndarray of shape (2, n_basis)
        ``rollout(fit(rollout(theta)))`` recovers theta up to the conditioning of ``Phi``.
    """
    traj = np.asarray(traj, dtype=float)
    if traj.shape != (n_samples(cfg), 2):
        raise ValueError(f"traj must have shape ({n_samples(cfg)}, 2), got {traj.shape}")
    phi = forcing_basis(cfg)[1:-1]
    w, *_ = np.linalg.lstsq(phi, target_forcing(traj, cfg), rcond=None)
    return np.ascontiguousarray(w.T)
