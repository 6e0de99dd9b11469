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
wrapper and restores it on exit (the learner takes no fit hook of its own). Likewise the comparisons' EPD
(:func:`sarl_lib.epd.expected_comparison_divergence`, the costliest step of a comparisons session's
replay), keyed by the exact value of the reward model (:func:`fingerprint`), the batch and h; and the
Laplace posterior at the fitted hyperparameters (:func:`sarl_lib.pref_gp.laplace` called with data and
hyperparameters only -- the evidence's warm-started calls inside a fit pass a start and are not kept).
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from typing import Any, Callable, Iterator

import numpy as np

from sarl_lib import gp_search, learner, pref_gp, pref_search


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
        self._epd: dict[tuple, np.ndarray] = {}
        self.hits = {"simulate": 0, "fit": 0, "epd": 0}
        self.misses = {"simulate": 0, "fit": 0, "epd": 0}
        self.seconds = {"simulate": 0.0, "fit": 0.0, "epd": 0.0}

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

    def comparison_epd(self, real: Callable, model, trajs: np.ndarray, h: float) -> np.ndarray:
        """``real(model, trajs, h)`` (:func:`sarl_lib.epd.expected_comparison_divergence`, ``(P, S)``),
        memoised by the exact value of ``model`` (:func:`fingerprint`; a model it cannot key is passed
        through)."""
        try:
            trajs = np.ascontiguousarray(trajs)
            key = (fingerprint(model), trajs.dtype.str, trajs.shape, trajs.tobytes(), float(h).hex())
        except TypeError:
            return real(model, trajs, h)
        found = self._epd.get(key)
        if found is None:
            start = time.perf_counter()
            found = np.array(real(model, trajs, h))
            self.seconds["epd"] += time.perf_counter() - start
            self._store(self._epd, key, found, "epd")
        else:
            self.hits["epd"] += 1
        return found.copy()

    def laplace(self, real: Callable, data, log_params: np.ndarray, *start):
        """``real(data, log_params)`` (:func:`sarl_lib.pref_gp.laplace`) memoised; a call with a start
        ``a0`` (the evidence's, inside a fit) is passed through."""
        if start:
            return real(data, log_params, *start)
        arrays = [np.ascontiguousarray(a) for a in (data.X, data.A, data.y, data.code, log_params)]
        key = ("laplace", float(data.band).hex(), *((a.dtype.str, a.shape, a.tobytes()) for a in arrays))
        found = self._fits.get(key)
        if found is None:
            start_time = time.perf_counter()
            found = real(data, log_params)
            self.seconds["fit"] += time.perf_counter() - start_time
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
        real_fit, real_pref, real_epd = gp_search.fit, pref_search.fit, learner.expected_comparison_divergence
        gp_search.fit = lambda X, y, **kw: self.fit(real_fit, X, y, **kw)
        pref_search.fit = lambda data, **kw: self.pref_fit(real_pref, data, **kw)
        learner.expected_comparison_divergence = lambda m, t, h: self.comparison_epd(real_epd, m, t, h)
        real_laplace = pref_gp.laplace
        pref_gp.laplace = lambda data, lp, *a0: self.laplace(real_laplace, data, lp, *a0)
        try:
            yield self
        finally:
            gp_search.fit, pref_search.fit = real_fit, real_pref
            learner.expected_comparison_divergence = real_epd
            pref_gp.laplace = real_laplace


def fingerprint(obj: Any) -> tuple:
    """The exact value of ``obj`` as a hashable key: frozen dataclasses field by field, arrays by dtype,
    shape and bytes, floats by their hex, tuples, ints, strings, bools and None; anything else is a
    ``TypeError`` (the caller then does not memoise)."""
    if isinstance(obj, np.ndarray):
        return ("array", obj.dtype.str, obj.shape, np.ascontiguousarray(obj).tobytes())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return (type(obj).__qualname__, *(fingerprint(getattr(obj, f.name)) for f in dataclasses.fields(obj)))
    if isinstance(obj, (tuple, list)):
        return ("seq", *(fingerprint(x) for x in obj))
    if isinstance(obj, (float, np.floating)):
        return ("float", float(obj).hex())
    if obj is None or isinstance(obj, (bool, int, str, np.integer, np.bool_)):
        return (type(obj).__name__, obj)
    raise TypeError(f"cannot fingerprint a {type(obj).__name__}")
