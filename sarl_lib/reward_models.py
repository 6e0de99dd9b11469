"""Reward models over time-segment features (thesis 5-1 and 5-2).

Two layouts, one interface:

* :class:`SingleGPModel` -- one GP over the segment-grouped features of whole trajectories (thesis 5-1,
  Fig. 5-2); the expert rates whole trajectories.
* :class:`MultiGPModel` -- one GP per time segment over that segment's features; the return of a
  trajectory is the sum of the segment GPs' means (thesis 5-2, the equation for R~ in 5-3); the expert
  rates single segments.

Models are immutable: :meth:`add` and :meth:`refit` return new models. Hyperparameters are fitted by
:func:`sarl_lib.gp_search.fit`, re-initialised from the data before every fit (original code, facts §6.3).
For EPD, :meth:`hypothetical_returns` gives the returns of a batch after one more (hypothetical) rating
with the hyperparameters held fixed, in closed form (thesis 4-4-1, 5-3).

Comparisons (chapter 9): ``add_comparison(traj_a, traj_b, answer, segment)`` adds "which is better" -- of
the whole trajectories to the single GP, of segment s to GP s of the multi GP only. A GP with comparisons
is the Laplace GP of :mod:`sarl_lib.pref_gp` over all its answers (ratings too), fitted by
:func:`sarl_lib.pref_search.fit`; a GP without comparisons runs exactly today's code (:mod:`sarl_lib.gp`,
:func:`sarl_lib.gp_search.fit`), so rating-only models are unchanged bit for bit.
:meth:`hypothetical_comparison_returns` gives the returns of the batch after each answer to each pair of
the batch, with the answers' predicted probabilities (:meth:`SegmentGP.comparison_update`).
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np

from sarl_lib import features, gp, gp_search, pref_gp, pref_search
from sarl_lib.tasks import N_SEGMENTS

GPMethod = Literal["trust-region-cvxpy", "lbfgsb"]


@dataclass(frozen=True)
class SegmentGP:
    """One GP's rated data and fitted state.

    Attributes
    ----------
    X : ndarray (n, D)   rated feature vectors
    y : ndarray (n,)     ratings
    post : gp.Posterior, pref_gp.Laplace (with comparisons) or None   posterior at the fitted
        hyperparameters (None before the first fit)
    at_bounds : tuple of str      hyperparameters that ended on a bound in the last fit
    Xa, Xb : ndarray (c, D) or None   the compared feature vectors (None: no comparison yet)
    codes : ndarray (c,) or None      their answers, :data:`sarl_lib.pref_gp.ANSWER_CODES`
    """

    X: np.ndarray
    y: np.ndarray
    post: gp.Posterior | pref_gp.Laplace | None = None
    at_bounds: tuple[str, ...] = ()
    stop: str = ""  # why the last hyperparameter search stopped (gp_search.STOPS; "" before the first)
    Xa: np.ndarray | None = None
    Xb: np.ndarray | None = None
    codes: np.ndarray | None = None

    @staticmethod
    def empty(dim: int) -> "SegmentGP":
        return SegmentGP(np.empty((0, dim)), np.empty(0))

    def add(self, x: np.ndarray, rating: float) -> "SegmentGP":
        """Append one rated point; the posterior stays stale.

        It stays until :meth:`refit`.
        """
        return dataclasses.replace(self, X=np.vstack([self.X, x[None]]), y=np.append(self.y, rating))

    def add_comparison(self, xa: np.ndarray, xb: np.ndarray, answer: str) -> "SegmentGP":
        """Append one comparison of ``xa (D,)`` with ``xb`` ("a", "b" or "tie"); the posterior stays stale."""
        code = pref_gp.ANSWER_CODES[answer]
        if self.Xa is None:
            return dataclasses.replace(self, Xa=xa[None].copy(), Xb=xb[None].copy(), codes=np.array([code]))
        return dataclasses.replace(
            self,
            Xa=np.vstack([self.Xa, xa[None]]),
            Xb=np.vstack([self.Xb, xb[None]]),
            codes=np.append(self.codes, code),
        )

    @property
    def n_comparisons(self) -> int:
        return 0 if self.codes is None else len(self.codes)

    def pref_data(self) -> pref_gp.PrefData:
        """All answers as :class:`sarl_lib.pref_gp.PrefData`; the tie band is on once a tie was answered."""
        band = pref_gp.TIE_BAND if np.any(self.codes == 0) else 0.0
        return pref_gp.pref_data(self.X, self.y, self.Xa, self.Xb, self.codes, band)

    def refit(
        self,
        *,
        rng: np.random.Generator,
        method: GPMethod,
        n_restarts: int,
        max_iter: int | None = None,
        max_evals: int | None = None,
    ) -> "SegmentGP":
        """ML-II hyperparameters and the posterior at them.

        The bounded search of thesis 4-3-3; ``max_iter`` caps its iterations per start (None: the search's
        default), ``max_evals`` its likelihood evaluations per start (None: no cap; facts §6.3's original
        capped them at 100).
        """
        cap = {k: v for k, v in (("max_iter", max_iter), ("max_evals", max_evals)) if v is not None}
        if self.n_comparisons:
            data = self.pref_data()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", gp_search.HyperparameterBoundWarning)
                fit = pref_search.fit(data, rng=rng, method=method, n_restarts=n_restarts, **cap)
            post = pref_gp.laplace(data, fit.log_params)
            return dataclasses.replace(self, post=post, at_bounds=tuple(fit.at_bounds), stop=fit.stop)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", gp_search.HyperparameterBoundWarning)
            fit = gp_search.fit(self.X, self.y, rng=rng, method=method, n_restarts=n_restarts, **cap)
        post = gp.posterior(self.X, self.y, fit.log_params)
        return dataclasses.replace(self, post=post, at_bounds=tuple(fit.at_bounds), stop=fit.stop)

    def predict(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predictive mean and std at ``X (m, D)``.

        The std includes the noise, as the original's EPD.
        """
        if isinstance(self.post, pref_gp.Laplace):
            return pref_gp.predict(self.post, X, noise=True)
        return gp.predict(self.post, X, noise=True)

    def latent(self, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean ``(K,)`` and covariance ``(K, K)`` of the latent at ``B (K, D)`` (no noise)."""
        if isinstance(self.post, pref_gp.Laplace):
            return pref_gp.predict(self.post, B, noise=False)[0], pref_gp.cov(self.post, B, B)
        return gp.predict(self.post, B, noise=False)[0], gp.cov(self.post, B, B)

    def comparison_update(self, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Means at the batch ``B (K, D)`` after each answer to each pair of it; the answers' probabilities.

        Pairs (i, j), i < j, in ``numpy.triu_indices(K, 1)`` order. Each answer's posterior is the Laplace
        update of :func:`sarl_lib.pref_gp.comparison_update`: the one new probit term's mode under the
        current (Gaussian, Laplace) posterior, hyperparameters and the old terms' curvature held fixed --
        not a full refit of the mode. A GP without comparisons uses sigma_p = sigma_n (a comparison as
        noisy as the difference of two ratings) and no tie band.

        Returns
        -------
        means : ndarray (P, 3, K), answers in the order "a", "b", "tie"
        probs : ndarray (P, 3)
        """
        mean, S = self.latent(B)
        if isinstance(self.post, pref_gp.Laplace):
            sp, band = float(np.exp(self.post.log_params[-1])), self.post.data.band
        else:
            sp, band = float(np.sqrt(self.post.noise_var)), 0.0
        return pref_gp.comparison_update(mean, S, sp, band)

    def hypothetical_means(self, C: np.ndarray, B: np.ndarray) -> np.ndarray:
        """Means at B after rating each candidate at its sigma points.

        ``B (K, D)``; each candidate of ``C (c, D)`` is added at its two sigma points.

        The sigma points are m(c) +- s(c), with s the predictive std including the noise (thesis 4-4-1;
        the original's EPD); the closed form is :func:`sarl_lib.gp.hypothetical_means`.

        Returns
        -------
        ndarray (c, 2, K): index 1 is (+sigma, -sigma).
        """
        mean_c, std_c = self.predict(C)
        sigma_points = np.stack([mean_c + std_c, mean_c - std_c], axis=1)
        if isinstance(self.post, pref_gp.Laplace):
            return pref_gp.hypothetical_means(self.post, C, sigma_points, B)
        return gp.hypothetical_means(self.post, C, sigma_points, B)


@dataclass(frozen=True)
class SingleGPModel:
    """One GP over the feature-major inputs of all segments.

    8-D inputs, or 16-D with the variance features.
    """

    variance: bool
    gp: SegmentGP

    @staticmethod
    def empty(variance: bool) -> "SingleGPModel":
        dim = N_SEGMENTS * (4 if variance else 2)
        return SingleGPModel(variance, SegmentGP.empty(dim))

    def inputs(self, trajs: np.ndarray) -> np.ndarray:
        """GP inputs ``(n, 4F)`` of trajectories ``(n, 800, 2)``."""
        return features.single_gp_inputs(features.segment_features(trajs, self.variance))

    def add(self, traj: np.ndarray, rating: float, segment: int | None = None) -> "SingleGPModel":
        if segment is not None:
            raise ValueError("the single-GP model takes ratings of whole trajectories (segment=None)")
        return dataclasses.replace(self, gp=self.gp.add(self.inputs(traj[None])[0], rating))

    def add_comparison(
        self, traj_a: np.ndarray, traj_b: np.ndarray, answer: str, segment: int | None = None
    ) -> "SingleGPModel":
        """Add "which whole trajectory is better" ("a", "b" or "tie"); the posterior stays stale."""
        if segment is not None:
            raise ValueError("the single-GP model compares whole trajectories (segment=None)")
        x = self.inputs(np.stack([traj_a, traj_b]))
        return dataclasses.replace(self, gp=self.gp.add_comparison(x[0], x[1], answer))

    def refit(
        self,
        segment: int | None,
        *,
        rng,
        method: GPMethod,
        n_restarts: int = 0,
        max_iter: int | None = None,
        max_evals: int | None = None,
    ) -> "SingleGPModel":
        return dataclasses.replace(
            self,
            gp=self.gp.refit(
                rng=rng, method=method, n_restarts=n_restarts, max_iter=max_iter, max_evals=max_evals
            ),
        )

    def fitted(self, segment: int | None) -> tuple[SegmentGP, ...]:
        """The GP(s) that :meth:`refit` with this ``segment`` refits: the one GP."""
        return (self.gp,)

    def predict(self, trajs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Model return mean and std ``(n,)`` of trajectories ``(n, 800, 2)``."""
        return self.gp.predict(self.inputs(trajs))

    def returns(self, trajs: np.ndarray) -> np.ndarray:
        """Model returns ``(n,)`` (thesis Alg. 2 line 20)."""
        return self.predict(trajs)[0]

    def hypothetical_returns(self, cands: np.ndarray, batch: np.ndarray) -> np.ndarray:
        """Returns of the batch after a sigma-point rating per candidate.

        ``batch (K, 800, 2)``, ``cands (c, 800, 2)``.

        Returns ndarray (c, 1, 2, K): one "segment" (the whole trajectory), two sigma points.
        """
        return self.gp.hypothetical_means(self.inputs(cands), self.inputs(batch))[:, None]

    def hypothetical_comparison_returns(self, batch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Returns ``(P, 1, 3, K)`` of the batch after each answer to each pair; probabilities (P, 1, 3)."""
        means, probs = self.gp.comparison_update(self.inputs(batch))
        return means[:, None], probs[:, None]

    @property
    def n_ratings(self) -> int:
        return len(self.gp.y)


@dataclass(frozen=True)
class MultiGPModel:
    """One GP per time segment over that segment's features.

    The features are (mean x, mean y[, var x, var y]).
    """

    variance: bool
    gps: tuple[SegmentGP, ...]

    @staticmethod
    def empty(variance: bool) -> "MultiGPModel":
        dim = 4 if variance else 2
        return MultiGPModel(variance, tuple(SegmentGP.empty(dim) for _ in range(N_SEGMENTS)))

    def inputs(self, trajs: np.ndarray) -> np.ndarray:
        """Per-segment GP inputs ``(n, 4, F)`` of trajectories ``(n, 800, 2)``."""
        return features.segment_features(trajs, self.variance)

    def add(self, traj: np.ndarray, rating: float, segment: int | None = None) -> "MultiGPModel":
        if segment is None or not 0 <= segment < N_SEGMENTS:
            raise ValueError(f"the multi-GP model takes ratings of one segment 0..3; got segment={segment!r}")
        x = self.inputs(traj[None])[0, segment]
        gps = tuple(g.add(x, rating) if s == segment else g for s, g in enumerate(self.gps))
        return dataclasses.replace(self, gps=gps)

    def add_comparison(
        self, traj_a: np.ndarray, traj_b: np.ndarray, answer: str, segment: int | None = None
    ) -> "MultiGPModel":
        """Add "in segment s, which is better" to GP ``segment`` only; the posterior stays stale."""
        if segment is None or not 0 <= segment < N_SEGMENTS:
            raise ValueError(f"the multi-GP model compares one segment 0..3; got segment={segment!r}")
        x = self.inputs(np.stack([traj_a, traj_b]))[:, segment]
        gps = tuple(
            g.add_comparison(x[0], x[1], answer) if s == segment else g for s, g in enumerate(self.gps)
        )
        return dataclasses.replace(self, gps=gps)

    def refit(
        self,
        segment: int | None,
        *,
        rng,
        method: GPMethod,
        n_restarts: int = 0,
        max_iter: int | None = None,
        max_evals: int | None = None,
    ) -> "MultiGPModel":
        """Refit GP ``segment``, or all of them for None.

        Thesis Alg. 3 line 15.
        """
        gps = tuple(
            g.refit(rng=rng, method=method, n_restarts=n_restarts, max_iter=max_iter, max_evals=max_evals)
            if segment in (None, s)
            else g
            for s, g in enumerate(self.gps)
        )
        return dataclasses.replace(self, gps=gps)

    def fitted(self, segment: int | None) -> tuple[SegmentGP, ...]:
        """The GPs that :meth:`refit` with this ``segment`` refits.

        GP ``segment``, or all of them with None.
        """
        return tuple(g for s, g in enumerate(self.gps) if segment in (None, s))

    def segment_predict(self, trajs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-segment mean and std, each ``(n, 4)``."""
        X = self.inputs(trajs)
        pairs = [g.predict(X[:, s]) for s, g in enumerate(self.gps)]
        return np.stack([m for m, _ in pairs], axis=1), np.stack([s for _, s in pairs], axis=1)

    def predict(self, trajs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return mean (sum of segment means) and std (segment GPs independent) ``(n,)``."""
        mean, std = self.segment_predict(trajs)
        return mean.sum(axis=1), np.sqrt((std**2).sum(axis=1))

    def returns(self, trajs: np.ndarray) -> np.ndarray:
        """Model returns ``(n,)``: the sum over segment GPs.

        Thesis Alg. 3 line 20.
        """
        return self.segment_predict(trajs)[0].sum(axis=1)

    def hypothetical_returns(self, cands: np.ndarray, batch: np.ndarray) -> np.ndarray:
        """Returns of the batch after a sigma-point segment rating per candidate.

        Thesis 5-3: segment s of each candidate.

        Only GP s is altered; the other segments keep their means.

        Returns ndarray (c, 4, 2, K).
        """
        Xc, Xb = self.inputs(cands), self.inputs(batch)
        seg_means = np.stack([g.predict(Xb[:, s])[0] for s, g in enumerate(self.gps)])  # (4, K)
        total = seg_means.sum(axis=0)
        out = []
        for s, g in enumerate(self.gps):
            hyp = g.hypothetical_means(Xc[:, s], Xb[:, s])  # (c, 2, K)
            out.append(total - seg_means[s] + hyp)
        return np.stack(out, axis=1)

    def hypothetical_comparison_returns(self, batch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Returns ``(P, 4, 3, K)`` after each answer to each pair in segment s (GP s only).

        With the answers' probabilities ``(P, 4, 3)``.
        """
        Xb = self.inputs(batch)
        seg_means = np.stack([g.latent(Xb[:, s])[0] for s, g in enumerate(self.gps)])  # (4, K)
        total = seg_means.sum(axis=0)
        out, probs = [], []
        for s, g in enumerate(self.gps):
            means, p = g.comparison_update(Xb[:, s])  # (P, 3, K), (P, 3)
            out.append(total - seg_means[s] + means)
            probs.append(p)
        return np.stack(out, axis=1), np.stack(probs, axis=1)

    @property
    def n_ratings(self) -> int:
        return sum(len(g.y) for g in self.gps)


RewardModel = SingleGPModel | MultiGPModel


def empty_model(kind: Literal["single", "multi"], variance: bool) -> RewardModel:
    """An empty reward model of layout ``kind``.

    "single": thesis 5-1, "multi": thesis 5-2.
    """
    if kind == "single":
        return SingleGPModel.empty(variance)
    if kind == "multi":
        return MultiGPModel.empty(variance)
    raise ValueError(f"reward model must be 'single' or 'multi'; got {kind!r}")
