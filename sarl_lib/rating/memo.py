"""Memoised pure steps of a session's learner, for a cheap undo.

An undo (a replay of the log) recomputes nothing it has. Replaying the ratings is the source of truth for a
session's state (:func:`sarl_lib.rating.replay.replay`), but a full 49-update replay simulates some 350
rollouts and refits the GP after every rating. Both steps are pure and deterministic: the rollouts of given
DMP parameters (thesis Alg. 1 lines 5-8) and the ML-II fit of given data (thesis 4-3-3; with no random
restarts it draws nothing from its generator). A :class:`Memo` keeps their results keyed by the exact bytes of
their inputs, so a replay with the memo active returns the very arrays a fresh computation gives (bit for bit:
the same inputs, the same deterministic code) and the window's undo costs the EPD passes and the bookkeeping
only.

The rollouts go through the memo as the learner's simulator (``Learner(cfg, simulate=memo.simulator())``);
the GP fits while :meth:`Memo.active` is entered, which replaces the GP search's fit function
(:func:`sarl_lib.gp_search.fit`, and for a GP with comparisons the Laplace GP's
:func:`sarl_lib.pref_search.fit`, keyed by all of its :class:`~sarl_lib.pref_gp.PrefData`) by a memoising
wrapper and restores it on exit (the learner takes no fit hook of its own).
"""

from __future__ import annotations

import contextlib
import time
from typing import Any, Callable, Iterator

import numpy as np

from sarl_lib import gp_search, learner, pref_search


class Memo:
    """Cache of rollouts and GP fits of one session.

    See the module docstring.

    Attributes
    ----------
    hits, misses : ``{"simulate": n, "fit": n}`` lookups answered from the cache / computed.
    seconds : ``{"simulate": s, "fit": s}`` spent computing (misses only), for the bench's shares.
    """

    def __init__(self, max_entries: int = 20_000) -> None:
        self._rollouts: dict[tuple, np.ndarray] = {}
        self._fits: dict[tuple, Any] = {}
        self.max_entries = int(max_entries)
        self.hits = {"simulate": 0, "fit": 0}
        self.misses = {"simulate": 0, "fit": 0}
        self.seconds = {"simulate": 0.0, "fit": 0.0}

    def simulate(self, real: Callable, thetas: np.ndarray, cfg: Any) -> np.ndarray:
        """``real(thetas, cfg)``, memoised.

        Trajectories ``(n, 800, 2)`` of ``thetas (n, 2, n_basis)``.
        """
        thetas = np.ascontiguousarray(thetas)
        key = (cfg.arm, cfg.dmp, thetas.dtype.str, thetas.shape, thetas.tobytes())
        found = self._rollouts.get(key)
        if found is None:
            start = time.perf_counter()
            found = np.array(real(thetas, cfg))
            self.seconds["simulate"] += time.perf_counter() - start
            self._store(self._rollouts, key, found, "simulate")
        else:
            self.hits["simulate"] += 1
        return found.copy()

    def fit(
        self,
        real: Callable,
        X: np.ndarray,
        y: np.ndarray,
        *,
        rng,
        method: str = "trust-region-cvxpy",
        n_restarts: int = 0,
        **options: Any,
    ):
        """``real(X, y, rng=..., ...)`` memoised where it draws nothing.

        ``real`` is :func:`sarl_lib.gp_search.fit`; a call is memoised when it draws nothing from ``rng`` (no
        restarts) and uses the default box and iterations; any other call is passed through.
        """
        if n_restarts != 0 or options:
            return real(X, y, rng=rng, method=method, n_restarts=n_restarts, **options)
        X, y = np.ascontiguousarray(X), np.ascontiguousarray(y)
        key = (method, X.dtype.str, X.shape, X.tobytes(), y.dtype.str, y.tobytes())
        found = self._fits.get(key)
        if found is None:
            start = time.perf_counter()
            found = real(X, y, rng=rng, method=method, n_restarts=0)
            self.seconds["fit"] += time.perf_counter() - start
            self._store(self._fits, key, found, "fit")
        else:
            self.hits["fit"] += 1
        return found

    def pref_fit(
        self,
        real: Callable,
        data,
        *,
        rng,
        method: str = "trust-region-cvxpy",
        n_restarts: int = 0,
        **options: Any,
    ):
        """``real(data, rng=..., ...)`` (:func:`sarl_lib.pref_search.fit`) memoised where it draws nothing.

        As :meth:`fit`, keyed by the exact bytes of ``data``'s items, answer rows, ratings, codes and band."""
        if n_restarts != 0 or options:
            return real(data, rng=rng, method=method, n_restarts=n_restarts, **options)
        arrays = [np.ascontiguousarray(a) for a in (data.X, data.A, data.y, data.code)]
        key = ("pref", method, float(data.band), *((a.dtype.str, a.shape, a.tobytes()) for a in arrays))
        found = self._fits.get(key)
        if found is None:
            start = time.perf_counter()
            found = real(data, rng=rng, method=method, n_restarts=0)
            self.seconds["fit"] += time.perf_counter() - start
            self._store(self._fits, key, found, "fit")
        else:
            self.hits["fit"] += 1
        return found

    def _store(self, table: dict, key: tuple, value: Any, kind: str) -> None:
        self.misses[kind] += 1
        if len(table) >= self.max_entries:  # a bound, never reached by a 49-update session (about 400)
            table.pop(next(iter(table)))
        table[key] = value

    def simulator(self) -> Callable:
        """The learner's default simulator through this memo.

        The pybullet arm; pass as ``simulate=``.
        """
        real = learner.simulate
        return lambda thetas, cfg: self.simulate(real, thetas, cfg)

    @contextlib.contextmanager
    def active(self) -> Iterator["Memo"]:
        """Within this context the GP fits go through this memo."""
        real_fit, real_pref = gp_search.fit, pref_search.fit
        gp_search.fit = lambda X, y, **kw: self.fit(real_fit, X, y, **kw)
        pref_search.fit = lambda data, **kw: self.pref_fit(real_pref, data, **kw)
        try:
            yield self
        finally:
            gp_search.fit, pref_search.fit = real_fit, real_pref
