"""The ask/tell learner: segmented active reward learning (thesis Algorithms 2 and 3) and its PI^BB
baseline, as one loop.

The learning loop is written once, as a generator (:meth:`Learner._loop`) that reads like the thesis's
pseudo code and *yields* a :class:`Query` whenever it needs the expert. :meth:`Learner.ask` runs it up to
the next query (and is idempotent); :meth:`Learner.tell` sends the rating in. Three drivers use the same
loop: a computer expert (:func:`run_trial`), the replay of a recorded session (:meth:`Learner.replay`)
and the JupyterLab rating widget, whose button callback calls ``tell`` and then shows ``ask``.

Every ask and tell is an event in :attr:`Learner.events`; the learner is deterministic given its config
(seed included) and the sequence of ratings, so replaying the ratings rebuilds the session exactly.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Generator, Literal

import numpy as np
from sarl_lib import config, dmp, pibb, reward_models, seeding, tasks, threads
from sarl_lib.sim.arm import Arm, ArmConfig
from sarl_lib.epd import expected_policy_divergence

N_SEGMENTS = tasks.N_SEGMENTS


@dataclass(frozen=True, kw_only=True)
class LearnerConfig:
    """Everything that decides a learning run.

    Attributes
    ----------
    task : the task and its objective weights (thesis 6-1-1).
    reward : "single" (Alg. 2 with the grouped-feature GP, thesis 5-1), "multi" (Alg. 3, one GP per
        segment, thesis 5-2) or "true" (PI^BB on the hand-coded return: the thesis's RL baseline).
    variance_features : add each segment's variance of x and y to the features (thesis 6-5).
    tol : EPD threshold lambda_a (Alg. 2/3 line 12).
    n_initial : initial demonstrations D_0, rated whole (single) or per segment (multi).
    gp_method, gp_restarts : hyperparameter search (see :func:`sarl_lib.gp_search.fit`).
    seed : the trial's seed; spawned into named streams (:mod:`sarl_lib.seeding`).
    """

    task: tasks.TaskConfig = tasks.TaskConfig(task="viapoint")
    reward: Literal["single", "multi", "true"] = "single"
    variance_features: bool = False
    tol: float = 0.1
    n_initial: int = 8
    pibb: pibb.PIBBConfig = pibb.PIBBConfig()
    dmp: dmp.DMPConfig = dmp.DMPConfig()
    arm: ArmConfig = ArmConfig()
    gp_method: reward_models.GPMethod = "trust-region-cvxpy"
    gp_restarts: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        config.check_literals(self)
        config.check_real("LearnerConfig.tol", self.tol, 0.0)
        config.check_int("LearnerConfig.n_initial", self.n_initial, 2)  # a GP needs data
        config.check_int("LearnerConfig.gp_restarts", self.gp_restarts, 0)
        config.check_int("LearnerConfig.seed", self.seed, 0)

    def to_dict(self) -> dict[str, Any]:
        return config.to_dict(self)

    @staticmethod
    def from_dict(data: dict[str, Any]) -> "LearnerConfig":
        return config.from_dict(LearnerConfig, data)


@dataclass(frozen=True)
class Query:
    """A question for the expert: rate rollout ``rollout_id`` (whole, or only ``segment``).

    Attributes
    ----------
    index : 0-based number of the query in the session.
    rollout_id : id of the rollout (every simulated exploration rollout gets the next id).
    segment : 0-based segment to rate, or None for the whole trajectory.
    iteration : 0 for the initial demonstrations, k + 1 for a query during policy update k.
    traj : ndarray (800, 2), tool positions.
    """

    index: int
    rollout_id: int
    segment: int | None
    iteration: int
    traj: np.ndarray = field(repr=False, compare=False)

    def describe(self) -> dict[str, Any]:
        return {"query": self.index, "rollout": self.rollout_id, "segment": self.segment, "iteration": self.iteration}


@dataclass(frozen=True)
class Rollout:
    """An exploration rollout: its id, the perturbed parameters it ran with, its trajectory."""

    id: int
    theta: np.ndarray  # (2, n_basis)
    traj: np.ndarray  # (800, 2)


_ARMS: dict[ArmConfig, Arm] = {}


def simulate(thetas: np.ndarray, cfg: LearnerConfig) -> np.ndarray:
    """Tool trajectories ``(n, 800, 2)`` of DMP parameters ``thetas (n, 2, n_basis)`` on the arm.

    One pybullet client per process and arm configuration (reset between rollouts, never reconnected).
    """
    arm = _ARMS.get(cfg.arm)
    if arm is None:
        arm = _ARMS[cfg.arm] = Arm(cfg.arm)
    return arm.run_batch(dmp.rollout_batch(thetas, cfg.dmp))


class Learner:
    """Ask/tell shell over the learning loop. See the module docstring."""

    def __init__(self, cfg: LearnerConfig) -> None:
        self.cfg = cfg
        self.rng = seeding.streams(cfg.seed)
        self.theta = np.zeros((2, cfg.dmp.n_basis))
        self.model = None if cfg.reward == "true" else reward_models.empty_model(cfg.reward, cfg.variance_features)
        self.events: list[dict[str, Any]] = []
        self.history: list[dict[str, Any]] = []
        self.rated: list[dict[str, Any]] = []
        self.n_rollouts = 0
        self._pending: Query | None = None
        self._done = False
        self._ratings: list[float] = []
        self._loop_gen = self._loop()
        self._advance(None)

    # -- the ask/tell shell -------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self._done

    @property
    def n_queries(self) -> int:
        return len(self._ratings)

    def ask(self) -> Query | None:
        """The pending query, or None when learning is done. Asking twice returns the same query."""
        return self._pending

    def tell(self, rating: float, query_index: int | None = None) -> None:
        """Answer the pending query with ``rating`` and run the loop up to the next query.

        Raises
        ------
        ValueError
            if nothing is pending, ``query_index`` is not the pending query's index, or ``rating`` is not
            a finite number. The learner's state is unchanged when it raises.
        """
        if self._pending is None:
            raise ValueError("no query is pending: learning is done" if self._done else "no query is pending")
        if query_index is not None and query_index != self._pending.index:
            raise ValueError(
                f"rating answers query {query_index}, but the pending query is {self._pending.index}"
            )
        if isinstance(rating, bool) or not isinstance(rating, (int, float, np.floating, np.integer)):
            raise ValueError(f"a rating must be a number; got {rating!r}")
        if not math.isfinite(float(rating)):
            raise ValueError(f"a rating must be finite; got {rating!r}")
        rating = float(rating)
        self.events.append({"event": "tell", "query": self._pending.index, "rating": rating})
        self._ratings.append(rating)
        self._advance(rating)

    @classmethod
    def replay(cls, cfg: LearnerConfig, ratings) -> "Learner":
        """Rebuild a learner by answering its queries with ``ratings``, in order."""
        learner = cls(cfg)
        for i, rating in enumerate(ratings):
            if learner.ask() is None:
                raise ValueError(f"replay: {len(ratings)} ratings given but the session ended after {i}")
            learner.tell(rating)
        return learner

    def _advance(self, rating: float | None) -> None:
        # One BLAS thread: the hyperparameter search amplifies last-bit differences between thread
        # counts, and a session must replay identically whichever driver runs it.
        try:
            with threads.one_blas_thread():
                query = self._loop_gen.send(rating)
        except StopIteration:
            self._pending, self._done = None, True
            self.events.append({"event": "done", "n_queries": self.n_queries})
            return
        self._pending = query
        self.events.append({"event": "ask", **query.describe()})

    # -- the loop (thesis Alg. 2 / Alg. 3) ------------------------------------------------------------
    def _loop(self) -> Generator[Query, float, None]:
        cfg = self.cfg
        if self.model is not None:  # line 2: initial reward model from D_0
            yield from self._initial_demonstrations()
        reused: list[Rollout] = []
        for k in range(cfg.pibb.n_updates):  # line 4
            self._record(k)
            n_new = cfg.pibb.n_first if k == 0 else cfg.pibb.n_new
            batch = self._sample(n_new, pibb.exploration_std(cfg.pibb, k)) + reused  # lines 5-6
            if self.model is not None:
                yield from self._nominee_loop(batch, k)  # lines 8-17
            returns = self._returns(batch)  # lines 19-20
            thetas = np.stack([r.theta.ravel() for r in batch])
            new_theta, diag = pibb.update(self.theta.ravel(), thetas, returns, cfg.pibb.h)  # line 21
            self.history[-1]["update"] = diag
            self.theta = new_theta.reshape(self.theta.shape)
            reused = [batch[i] for i in pibb.select_reuse(returns, cfg.pibb.n_reuse)]
        self._record(cfg.pibb.n_updates)

    def _initial_demonstrations(self) -> Generator[Query, float, None]:
        """D_0: ``n_initial`` rollouts at theta_0 with the first exploration std, every one rated."""
        demos = self._sample(self.cfg.n_initial, pibb.exploration_std(self.cfg.pibb, 0))
        segments = [None] if self.cfg.reward == "single" else list(range(N_SEGMENTS))
        for rollout in demos:
            for segment in segments:
                rating = yield self._query(rollout, segment, 0)
                self._add(rollout, segment, rating, 0)
        self.model = self.model.refit(None, rng=self.rng["restarts"], method=self.cfg.gp_method,
                                      n_restarts=self.cfg.gp_restarts)

    def _nominee_loop(self, batch: list[Rollout], k: int) -> Generator[Query, float, None]:
        """Alg. 2/3 lines 8-17: query the arg-max-EPD rollout (segment) while it is new and above tol."""
        trajs = np.stack([r.traj for r in batch])
        while True:
            u = expected_policy_divergence(self.model, trajs, trajs, self.cfg.pibb.h)  # (K, S)
            j, s = np.unravel_index(int(np.argmax(u)), u.shape)
            segment = None if self.cfg.reward == "single" else int(s)
            if self._in_demonstrations(batch[j].id, segment) or not u[j, s] > self.cfg.tol:
                return
            rating = yield self._query(batch[j], segment, k + 1)
            self._add(batch[j], segment, rating, k + 1, epd=float(u[j, s]))
            self.model = self.model.refit(segment, rng=self.rng["restarts"], method=self.cfg.gp_method,
                                          n_restarts=self.cfg.gp_restarts)

    # -- helpers ---------------------------------------------------------------------------------------
    def _sample(self, n: int, std: float) -> list[Rollout]:
        """``n`` rollouts theta + eps, eps ~ N(0, std^2 I) (Alg. 1 lines 5-8)."""
        thetas = pibb.sample(self.theta.ravel(), n, std, rng=self.rng["exploration"])
        thetas = thetas.reshape(n, *self.theta.shape)
        trajs = simulate(thetas, self.cfg)
        out = [Rollout(self.n_rollouts + i, thetas[i], trajs[i]) for i in range(n)]
        self.n_rollouts += n
        return out

    def _query(self, rollout: Rollout, segment: int | None, iteration: int) -> Query:
        return Query(self.n_queries, rollout.id, segment, iteration, rollout.traj)

    def _add(self, rollout: Rollout, segment, rating: float, iteration: int, epd: float | None = None) -> None:
        self.model = self.model.add(rollout.traj, rating, segment)
        self.rated.append({"rollout": rollout.id, "segment": segment, "rating": rating,
                           "iteration": iteration, "epd": epd, "traj": rollout.traj})

    def _in_demonstrations(self, rollout_id: int, segment: int | None) -> bool:
        """tau_+ in D (Alg. 2 line 12), or tau_+^(i) in D^(i) for the multi-GP model (Alg. 3 line 12)."""
        return any(r["rollout"] == rollout_id and r["segment"] == segment for r in self.rated)

    def _returns(self, batch: list[Rollout]) -> np.ndarray:
        trajs = np.stack([r.traj for r in batch])
        if self.model is None:
            return np.array([tasks.true_return(t, self.cfg.task) for t in trajs])
        return self.model.returns(trajs)

    def _record(self, k: int) -> None:
        """The noiseless validation rollout of update ``k`` (thesis 6-1-1), scored by model and truth."""
        traj = simulate(self.theta[None], self.cfg)[0]
        entry: dict[str, Any] = {
            "iteration": k,
            "theta": self.theta.copy(),
            "validation_traj": traj,
            "true_return": float(tasks.true_return(traj, self.cfg.task)),
            "true_segment_returns": np.asarray(tasks.true_segment_returns(traj, self.cfg.task), float),
            "viapoint_distance": float(tasks.viapoint_distance(traj)),
            "viaplane_sse": float(tasks.viaplane_sse(traj)),
            "n_queries": self.n_queries,
            "n_rollouts": self.n_rollouts,
        }
        if self.model is not None:
            mean, std = self.model.predict(traj[None])
            entry["model_return"], entry["model_std"] = float(mean[0]), float(std[0])
            if isinstance(self.model, reward_models.MultiGPModel):
                seg_mean, seg_std = self.model.segment_predict(traj[None])
                entry["model_segment_returns"], entry["model_segment_std"] = seg_mean[0], seg_std[0]
        self.history.append(entry)


@dataclass(frozen=True)
class TrialResult:
    """Outcome of one learning run (the measures of thesis Tables 6-2 ... 6-7).

    ``n_queries`` includes the initial demonstrations (8 single, 32 multi), as the thesis counts them.
    """

    config: dict[str, Any]
    final_traj: np.ndarray
    viapoint_distance: float
    viaplane_sse: float
    n_queries: int
    n_initial_queries: int
    n_rollouts: int
    queries: tuple[dict[str, Any], ...]
    history: tuple[dict[str, Any], ...]
    model: Any = None

    @staticmethod
    def from_learner(learner: Learner) -> "TrialResult":
        if not learner.done:
            raise ValueError("the learner has not finished; answer its pending queries first")
        final = learner.history[-1]["validation_traj"]
        n_init = sum(1 for r in learner.rated if r["iteration"] == 0)
        queries = tuple({k: v for k, v in r.items() if k != "traj"} for r in learner.rated)
        return TrialResult(
            config=learner.cfg.to_dict(), final_traj=final,
            viapoint_distance=float(tasks.viapoint_distance(final)), viaplane_sse=float(tasks.viaplane_sse(final)),
            n_queries=learner.n_queries, n_initial_queries=n_init, n_rollouts=learner.n_rollouts,
            queries=queries, history=tuple(learner.history), model=learner.model,
        )


def run_trial(cfg: LearnerConfig, expert) -> TrialResult:
    """One run with an expert answering every query (``expert.rate(query, rng=...)``)."""
    learner = Learner(cfg)
    rng = seeding.stream(cfg.seed, "expert")
    while (query := learner.ask()) is not None:
        learner.tell(expert.rate(query, rng=rng))
    return TrialResult.from_learner(learner)
