"""The ask/tell learner: SARL and its PI^BB baseline as one loop.

Segmented active reward learning is the thesis's Algorithms 2 and 3. The learning loop is written once, as a
generator (:meth:`Learner._loop`) that reads like the thesis's pseudo code and *yields* a :class:`Query`
whenever it needs the expert. :meth:`Learner.ask` runs it up to the next query (and is idempotent);
:meth:`Learner.tell` sends the rating in (or, for a comparison query, "a", "b" or "tie": chapter 9's
``LearnerConfig.feedback``, :mod:`sarl_lib.queries`). Three drivers use the same loop: a computer expert
(:func:`run_trial`), the replay of a recorded session (:meth:`Learner.replay`) and the JupyterLab rating
widget, whose button callback calls ``tell`` and then shows ``ask``.

Every ask and tell is an event in :attr:`Learner.events`; the learner is deterministic given its config
(seed included) and the sequence of ratings, so replaying the ratings rebuilds the session exactly.
What it did is kept as frozen records (:mod:`sarl_lib.records`): every rollout, every rating, every
validation rollout and every policy update with its batch and query-loop passes.

The simulator is passed in (``Learner(cfg, simulate=...)``); the default one runs the pybullet arm
(:func:`simulate`; :mod:`sarl_lib.sim` imports pybullet when the first arm is built).
"""

from __future__ import annotations

import math
from typing import Any, Generator

import numpy as np

from sarl_lib import deviations, dmp, pibb, queries, reward_models, seeding, tasks, threads
from sarl_lib.epd import expected_comparison_divergence, expected_policy_divergence
from sarl_lib.learner_config import LearnerConfig, Simulator
from sarl_lib.queries import Query, check_rating
from sarl_lib.records import (
    AcquisitionPass,
    RatedQuery,
    Rollout,
    Source,
    TrialResult,
    UpdateRecord,
    Validation,
)
from sarl_lib.sim import AnalyticArm, Arm

_ARMS: dict = {}


def simulate(thetas: np.ndarray, cfg: LearnerConfig) -> np.ndarray:
    """Tool trajectories of DMP parameters on the pybullet arm.

    ``thetas (n, 2, n_basis)`` -> ``(n, 800, 2)``. The default simulator of :class:`Learner`. One pybullet
    client per process and arm configuration (reset between rollouts, never reconnected), created at the first
    call.
    """
    arm = _ARMS.get(cfg.arm)
    if arm is None:
        rk4 = cfg.arm.plant == "analytic_rk4"
        arm = _ARMS[cfg.arm] = AnalyticArm(cfg.arm, integrator="rk4") if rk4 else Arm(cfg.arm)
    return arm.run_batch(dmp.rollout_batch(thetas, cfg.dmp))


_DEFAULT_SIMULATOR = simulate


class Learner:
    """Ask/tell shell over the learning loop (see the module docstring).

    Parameters
    ----------
    cfg : LearnerConfig
    simulate : the simulator (:data:`Simulator`), default :func:`simulate` (the pybullet arm).

    Records (append-only, frozen; :mod:`sarl_lib.records`): ``rollouts`` (id -> :class:`Rollout`),
    ``queries`` (:class:`RatedQuery`, one per rating), ``history`` (:class:`Validation`, one per update
    plus the final one), ``updates`` (:class:`UpdateRecord`, one per finished update), ``events``.
    """

    def __init__(self, cfg: LearnerConfig, *, simulate: Simulator | None = None) -> None:
        self.cfg = cfg
        self._simulate = simulate if simulate is not None else _DEFAULT_SIMULATOR
        self.rng = seeding.streams(cfg.seed)
        self.theta = np.zeros((2, cfg.dmp.n_basis))
        self.model = (
            None if cfg.reward == "true" else reward_models.empty_model(cfg.reward, cfg.variance_features)
        )
        if self.model is not None and cfg.deviations.sigma_points == "latent":  # chapter 10's ablation
            self.model = reward_models.with_sigma_points(self.model, noise=False)
        self.events: list[dict[str, Any]] = []
        self.rollouts: dict[int, Rollout] = {}
        self._queries: list[RatedQuery] = []
        self._history: list[Validation] = []
        self._updates: list[UpdateRecord] = []
        self._search_stops: list[str] = []
        self._rated_keys: set[tuple[int, int | None]] = set()
        self._compared_keys: set[tuple[int, int, int | None]] = set()
        self._n_asked = 0
        self._batch, self._passes = (), []
        self._pending: Query | None = None
        self._done = False
        self._loop_gen = self._loop()
        self._advance(None)

    # -- the ask/tell shell -------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self._done

    @property
    def n_queries(self) -> int:
        return len(self._queries)

    @property
    def n_rollouts(self) -> int:
        return len(self.rollouts)

    @property
    def queries(self) -> tuple[RatedQuery, ...]:
        return tuple(self._queries)

    @property
    def history(self) -> tuple[Validation, ...]:
        return tuple(self._history)

    @property
    def updates(self) -> tuple[UpdateRecord, ...]:
        return tuple(self._updates)

    @property
    def search_stops(self) -> tuple[str, ...]:
        """Why each hyperparameter search so far stopped.

        One entry per GP refitted (:data:`sarl_lib.gp_search.STOPS`; "max_evals" where ``gp_max_evals``
        ended it).
        """
        return tuple(self._search_stops)

    @property
    def current_batch(self) -> tuple[int, ...]:
        """Rollout ids of the batch of the update in progress (new first; () outside an update)."""
        return self._batch

    @property
    def current_passes(self) -> tuple[AcquisitionPass, ...]:
        """The acquisition passes of the update in progress so far: the last one chose the pending query."""
        return tuple(self._passes)

    def ask(self) -> Query | None:
        """The pending query, or None when learning is done (idempotent)."""
        return self._pending

    def tell(self, answer: float | str, query_index: int | None = None) -> None:
        """Answer the pending query; run the loop to the next one.

        ``answer`` is a rating (a finite number) for a rating query, "a", "b" or "tie" for a comparison
        (:attr:`Query.kind`). Logged as ``{"event": "tell", "query", "rating"}`` or ``{"event": "tell",
        "query", "answer"}``.

        Raises
        ------
        ValueError
            if nothing is pending, ``query_index`` is not the pending query's index, or ``answer`` is not
            an answer of the pending query's kind. The learner's state is unchanged when it raises.
        """
        if self._pending is None:
            raise ValueError("no query is pending: learning is done" if self._done else "no query is pending")
        if query_index is not None and query_index != self._pending.index:
            raise ValueError(
                f"rating answers query {query_index}, but the pending query is {self._pending.index}"
            )
        if self._pending.kind == "comparison":
            answer = queries.check_answer(answer)
            self.events.append({"event": "tell", "query": self._pending.index, "answer": answer})
        else:
            answer = check_rating(answer)
            self.events.append({"event": "tell", "query": self._pending.index, "rating": answer})
        self._advance(answer)

    def volunteer(self, rollout_id: int, segment: int | None, rating: float) -> None:
        """Add a rating the expert volunteers, outside the acquisition function.

        For ``segment`` of rollout ``rollout_id`` (thesis 7-3, "expert interrupts"). Allowed while a query of
        a policy update is pending (between ``ask`` and ``tell``, iteration >= 1), for a simulated rollout and
        a (rollout, segment) not rated yet (segment None for the single GP). The rating goes into the model at
        once and that GP's hyperparameters are refitted; the pending query stays pending. Logged as
        ``{"event": "volunteer", "query": <pending index>, "rollout", "segment", "rating"}`` and replayed by
        :meth:`replay` (``volunteered=``).

        Raises
        ------
        ValueError
            at any other point, for an unknown rollout, a segment the model does not rate, a (rollout,
            segment) already rated, or a rating that is not a finite number; the state is then unchanged.
        """
        pending = self._pending
        if pending is None or pending.iteration == 0:
            raise ValueError("a rating can be volunteered only while a query of a policy update is pending")
        if rollout_id not in self.rollouts:
            raise ValueError(
                f"unknown rollout {rollout_id!r}; rollouts 0..{self.n_rollouts - 1} were simulated"
            )
        if (segment is not None) if self.cfg.reward == "single" else segment not in range(tasks.N_SEGMENTS):
            raise ValueError(f"segment {segment!r} cannot be rated by the {self.cfg.reward} model")
        if (rollout_id, segment) in self._rated_keys:
            raise ValueError(f"rollout {rollout_id}, segment {segment} is rated already")
        if self.cfg.feedback == "comparisons":
            raise ValueError("a learner with feedback='comparisons' takes no ratings")
        rating = check_rating(rating)
        self.events.append(
            {
                "event": "volunteer",
                "query": pending.index,
                "rollout": rollout_id,
                "segment": segment,
                "rating": rating,
            }
        )
        with threads.one_blas_thread():
            self._add(self.rollouts[rollout_id], segment, rating, pending.iteration, None, "volunteered")
            self.model = self._refit(segment)

    def volunteer_comparison(self, rollout_id: int, other_id: int, segment: int | None, answer: str) -> None:
        """Add a comparison the expert volunteers (A ``rollout_id``, B ``other_id``), as :meth:`volunteer`.

        Allowed while a query of a policy update is pending and feedback is not "ratings"; checked by
        :func:`sarl_lib.queries.check_comparison` (unknown rollout, a = b, a segment the model does not
        have, an answer not "a", "b", "tie": ``ValueError``, state unchanged). Logged as ``{"event":
        "volunteer", "kind": "comparison", "query", "rollout", "other", "segment", "answer"}``.
        """
        pending = self._pending
        if pending is None or pending.iteration == 0 or self.cfg.feedback == "ratings":
            raise ValueError(
                "a comparison can be volunteered only during a policy update, feedback not 'ratings'"
            )
        answer = queries.check_comparison(
            self.rollouts, rollout_id, other_id, segment, self.cfg.reward, answer
        )
        event = {"event": "volunteer", "kind": "comparison", "query": pending.index, "rollout": rollout_id}
        self.events.append(event | {"other": other_id, "segment": segment, "answer": answer})
        a, b = self.rollouts[rollout_id], self.rollouts[other_id]
        with threads.one_blas_thread():
            self._add_comparison(a, b, segment, answer, pending.iteration, None, "volunteered")
            self.model = self._refit(segment)

    @classmethod
    def replay(
        cls, cfg: LearnerConfig, ratings, *, volunteered=(), simulate: Simulator | None = None
    ) -> "Learner":
        """Rebuild a learner by answering its queries with ``ratings``, in order.

        Each of ``volunteered`` (the "volunteer" events of the log) is volunteered again while its query is
        pending, those of the query left pending after the last rating included.
        """
        learner = cls(cfg, simulate=simulate)
        extra = list(volunteered)
        for i, rating in enumerate([*ratings, None]):
            if learner.ask() is None:
                if rating is None:
                    break
                raise ValueError(f"replay: {len(ratings)} ratings given but the session ended after {i}")
            while extra and extra[0]["query"] == learner.ask().index:
                e = extra.pop(0)
                if e.get("kind") == "comparison":
                    learner.volunteer_comparison(e["rollout"], e["other"], e["segment"], e["answer"])
                else:
                    learner.volunteer(e["rollout"], e["segment"], e["rating"])
            if rating is not None:
                learner.tell(rating)
        if extra:
            raise ValueError(f"replay: volunteered rating(s) for queries never asked: {extra}")
        return learner

    def _advance(self, rating: float | str | None) -> None:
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
            self._validate(k)
            n_new = cfg.pibb.n_first if k == 0 else cfg.pibb.n_new
            std = pibb.exploration_std(cfg.pibb, k)
            batch = self._sample(n_new, std) + reused  # lines 5-6
            self._batch = tuple(r.id for r in batch)
            self._passes = passes = []
            first_query = self.n_queries
            if self.model is not None:
                yield from self._nominee_loop(batch, k, passes)  # lines 8-17
            reused = self._update(k, std, batch, len(reused), passes, first_query)  # lines 19-21
            self._batch, self._passes = (), []
        self._validate(cfg.pibb.n_updates)

    def _initial_demonstrations(self) -> Generator[Query, float | str, None]:
        """D_0: ``n_initial`` rollouts at theta_0 (first exploration std), all rated (or compared in a chain).

        With feedback "comparisons" each pair of :func:`sarl_lib.queries.chain_pairs` is compared, whole
        (single GP) or segment by segment (multi GP); otherwise every demonstration is rated.
        """
        demos = self._sample(self.cfg.n_initial, pibb.exploration_std(self.cfg.pibb, 0))
        segments = [None] if self.cfg.reward == "single" else list(range(tasks.N_SEGMENTS))
        if self.cfg.feedback == "comparisons":
            for i, j in queries.chain_pairs(len(demos)):
                for segment in segments:
                    answer = yield self._query(demos[i], segment, 0, demos[j])
                    self._add_comparison(demos[i], demos[j], segment, answer, 0, None, "initial")
        else:
            for rollout in demos:
                for segment in segments:
                    rating = yield self._query(rollout, segment, 0)
                    self._add(rollout, segment, rating, 0, None, "initial")
        self.model = self._refit(None)

    def _nominee_loop(
        self, batch: list[Rollout], k: int, passes: list[AcquisitionPass]
    ) -> Generator[Query, float, None]:
        """Alg. 2/3 lines 8-17: the query loop over one batch.

        Query the arg-max-EPD rollout (segment) while it is new and above tol (or a baseline acquisition,
        or a random segment: :class:`LearnerConfig`).
        """
        trajs = np.stack([r.traj for r in batch])
        if self.cfg.feedback != "ratings":
            yield from self._choice_loop(batch, trajs, k, passes)
            return
        budget = None if self.cfg.acquisition == "epd" else self._budget()
        while True:
            done = self._pass(batch, trajs, budget, passes)
            passes.append(done)
            if done.query is None:
                return
            j, s = done.nominee
            segment = None if self.cfg.reward == "single" else s
            value = float(done.values[j, s]) if done.decision == "asked" else None
            rating = yield self._query(batch[j], segment, k + 1)
            self._add(
                batch[j], segment, rating, k + 1, value, "acquisition" if value is not None else "random"
            )
            self.model = self._refit(segment)

    def _choice_loop(
        self, batch: list[Rollout], trajs: np.ndarray, k: int, passes: list[AcquisitionPass]
    ) -> Generator[Query, float | str, None]:
        """The query loop of feedback "comparisons" / "mixed": EPD of ratings and pairs, per unit cost.

        Each pass scores the rating candidates (unless feedback is "comparisons") and the pairs of the batch
        (:func:`sarl_lib.epd.expected_comparison_divergence`), divides by ``query_cost`` and asks the arg max
        while it is new and above tol (:func:`sarl_lib.queries.choose`).
        """
        cfg = self.cfg
        cost_r, cost_c = cfg.query_cost if cfg.query_cost is not None else (1.0, 1.0)
        first, second = queries.batch_pairs(len(batch))
        segs = [None] if cfg.reward == "single" else list(range(tasks.N_SEGMENTS))
        while True:
            pv = expected_comparison_divergence(self.model, trajs, cfg.pibb.h) / cost_c
            if cfg.feedback == "comparisons":
                u = np.full((len(batch), len(segs)), np.nan)
            else:
                u = expected_policy_divergence(self.model, trajs, trajs, cfg.pibb.h) / cost_r
            rated = np.array([[(r.id, s) in self._rated_keys for s in segs] for r in batch], bool)
            compared = np.array(
                [
                    [_pair_key(batch[a], batch[b], s) in self._compared_keys for s in segs]
                    for a, b in zip(first, second)
                ],
                bool,
            ).reshape(len(first), len(segs))
            done = queries.choose(u, pv, rated, compared, cfg.tol, self._n_asked)
            passes.append(done)
            if done.query is None:
                return
            j, s = done.nominee
            segment = segs[s]
            if done.kind == "rating":
                rating = yield self._query(batch[j], segment, k + 1)
                self._add(batch[j], segment, rating, k + 1, float(u[j, s]), "acquisition")
            else:
                a, b = batch[first[j]], batch[second[j]]
                answer = yield self._query(a, segment, k + 1, b)
                self._add_comparison(a, b, segment, answer, k + 1, float(pv[j, s]), "acquisition")
            self.model = self._refit(segment)

    def _pass(
        self, batch: list[Rollout], trajs: np.ndarray, budget: int | None, passes: list[AcquisitionPass]
    ) -> AcquisitionPass:
        """One pass of the query loop over the batch: its acquisition values and what the loop does."""
        cfg, rng = self.cfg, self.rng["acquisition"]
        u = self._acquisition_values(trajs)  # (K, S)
        rated = np.array(
            [
                [(r.id, None if cfg.reward == "single" else s) in self._rated_keys for s in range(u.shape[1])]
                for r in batch
            ]
        )
        rated = deviations.in_demonstrations(cfg.deviations, rated)
        if cfg.random_segment_fraction > 0 and rng.random() < cfg.random_segment_fraction and not rated.all():
            free = np.argwhere(~rated)
            j, s = (int(i) for i in free[int(rng.integers(len(free)))])
            return AcquisitionPass(u, (j, s), "random", self._n_asked)
        queried = [p.nominee[0] for p in passes if p.decision in ("asked", "random")]
        pick = deviations.candidate_values(cfg.deviations, u, queried)
        if pick is None:  # the original's loop with every candidate queried (so rated): it ends
            return AcquisitionPass(u, passes[-1].nominee, "already rated", None)
        j, s = (int(i) for i in np.unravel_index(int(np.argmax(pick)), u.shape))
        if budget is not None:  # the baselines: a fixed number of queries, never a rated one twice
            if sum(p.decision == "asked" for p in passes) >= budget or rated.all():
                return AcquisitionPass(u, (j, s), "budget spent", None)
            masked = np.where(
                rated, -np.inf, u + (rng.random(u.shape) if cfg.acquisition == "random" else 0.0)
            )
            j, s = (int(i) for i in np.unravel_index(int(np.argmax(masked)), u.shape))
            return AcquisitionPass(u, (j, s), "asked", self._n_asked)
        if rated[j, s]:
            return AcquisitionPass(u, (j, s), "already rated", None)
        if not u[j, s] > cfg.tol:
            return AcquisitionPass(u, (j, s), "below threshold", None)
        return AcquisitionPass(u, (j, s), "asked", self._n_asked)

    def _acquisition_values(self, trajs: np.ndarray) -> np.ndarray:
        """``(K, S)`` acquisition values of the batch.

        EPD (thesis 4-4-1 / 5-3), the predictive std, or 0 (random), times the segment weights if any.
        """
        if self.cfg.acquisition == "epd":
            u = expected_policy_divergence(self.model, trajs, trajs, self.cfg.pibb.h)
        elif self.cfg.acquisition == "max_variance":
            u = (
                self.model.segment_predict(trajs)[1]
                if isinstance(self.model, reward_models.MultiGPModel)
                else self.model.predict(trajs)[1][:, None]
            )
        else:
            u = np.zeros((len(trajs), tasks.N_SEGMENTS if self.cfg.reward == "multi" else 1))
        if self.cfg.segment_weights is not None:
            u = u * np.asarray(self.cfg.segment_weights)
        return u

    def _budget(self) -> int:
        """The baselines' budget: ``queries_per_update``, stochastically rounded."""
        whole, frac = divmod(self.cfg.queries_per_update, 1.0)
        return int(whole) + int(self.rng["acquisition"].random() < frac)

    def _refit(self, segment: int | None):
        """The model with GP ``segment`` refitted (None: all GPs), Alg. 2/3 line 15."""
        model = self.model.refit(
            segment,
            rng=self.rng["restarts"],
            method=self.cfg.gp_method,
            n_restarts=self.cfg.gp_restarts,
            max_iter=self.cfg.gp_max_iter,
            max_evals=self.cfg.gp_max_evals,
        )
        self._search_stops.extend(g.stop for g in model.fitted(segment))
        return model

    def _update(
        self,
        k: int,
        std: float,
        batch: list[Rollout],
        n_reused: int,
        passes: list[AcquisitionPass],
        first_query: int,
    ) -> list[Rollout]:
        """Alg. 2/3 lines 19-21: the PI^BB update, recorded.

        Returns of the batch, the update, and the rollouts reused next.
        """
        returns = self._returns(batch)
        thetas = np.stack([r.theta.ravel() for r in batch])
        new_theta, diag = pibb.update(self.theta.ravel(), thetas, returns, self.cfg.pibb.h)
        self.theta = new_theta.reshape(self.theta.shape)
        kept = [batch[i] for i in pibb.select_reuse(returns, self.cfg.pibb.n_reuse)]
        self._updates.append(
            UpdateRecord(
                iteration=k,
                exploration_std=std,
                batch=tuple(r.id for r in batch),
                reused=(False,) * (len(batch) - n_reused) + (True,) * n_reused,
                passes=tuple(passes),
                queries=tuple(range(first_query, self.n_queries)),
                returns=returns,
                weights=diag["weights"],
                entropy=diag["entropy"],
                ess=diag["ess"],
                step_norm=diag["step_norm"],
                kept=tuple(r.id for r in kept),
            )
        )
        return kept

    # -- helpers ---------------------------------------------------------------------------------------
    def _sample(self, n: int, std: float) -> list[Rollout]:
        """``n`` exploration rollouts theta + eps (Alg. 1 lines 5-8).

        eps ~ N(0, std^2 I).
        """
        thetas = pibb.sample(self.theta.ravel(), n, std, rng=self.rng["exploration"])
        thetas = thetas.reshape(n, *self.theta.shape)
        trajs = self._simulate(thetas, self.cfg)
        out = [Rollout(self.n_rollouts + i, thetas[i], trajs[i]) for i in range(n)]
        self.rollouts.update((r.id, r) for r in out)
        return out

    def _query(
        self, rollout: Rollout, segment: int | None, iteration: int, other: Rollout | None = None
    ) -> Query:
        self._n_asked += 1
        if other is None:
            return Query(self._n_asked - 1, rollout.id, segment, iteration, rollout.traj)
        return Query(
            self._n_asked - 1,
            rollout.id,
            segment,
            iteration,
            rollout.traj,
            "comparison",
            other.id,
            other.traj,
        )

    def _add_comparison(
        self, a: Rollout, b: Rollout, segment, answer: str, iteration: int, value, source: Source
    ) -> None:
        self.model = self.model.add_comparison(a.traj, b.traj, answer, segment)
        index = None if source == "volunteered" else self._n_asked - 1
        fields = (index, a.id, segment, iteration, math.nan, value, source, "comparison", b.id, answer)
        self._queries.append(RatedQuery(*fields))
        self._compared_keys.add(_pair_key(a, b, segment))

    def _add(
        self, rollout: Rollout, segment, rating: float, iteration: int, value: float | None, source: Source
    ) -> None:
        self.model = self.model.add(rollout.traj, rating, segment)
        index = None if source == "volunteered" else self._n_asked - 1
        self._queries.append(RatedQuery(index, rollout.id, segment, iteration, rating, value, source))
        self._rated_keys.add((rollout.id, segment))

    def _returns(self, batch: list[Rollout]) -> np.ndarray:
        trajs = np.stack([r.traj for r in batch])
        if self.model is None:
            return np.array([tasks.true_return(t, self.cfg.task) for t in trajs])
        return self.model.returns(trajs)

    def _validate(self, k: int) -> None:
        """The noiseless validation rollout of update ``k``, scored.

        Thesis 6-1-1; scored by the model and the hand-coded return.
        """
        traj = self._simulate(self.theta[None], self.cfg)[0]
        scores: dict[str, Any] = {}
        if self.model is not None:
            mean, std = self.model.predict(traj[None])
            scores["model_return"], scores["model_std"] = float(mean[0]), float(std[0])
            if isinstance(self.model, reward_models.MultiGPModel):
                seg_mean, seg_std = self.model.segment_predict(traj[None])
                scores["model_segment_returns"], scores["model_segment_std"] = seg_mean[0], seg_std[0]
        self._history.append(
            Validation(
                iteration=k,
                theta=self.theta.copy(),
                traj=traj,
                true_return=float(tasks.true_return(traj, self.cfg.task)),
                true_segment_returns=np.asarray(tasks.true_segment_returns(traj, self.cfg.task), float),
                viapoint_distance=float(tasks.viapoint_distance(traj)),
                viaplane_sse=float(tasks.viaplane_sse(traj)),
                n_queries=self.n_queries,
                n_rollouts=self.n_rollouts,
                **scores,
            )
        )


def _pair_key(a: Rollout, b: Rollout, segment: int | None) -> tuple[int, int, int | None]:
    """The key of a compared pair: the two ids in ascending order and the segment."""
    return min(a.id, b.id), max(a.id, b.id), segment


def run_trial(cfg: LearnerConfig, expert, *, simulate: Simulator | None = None) -> TrialResult:
    """One run, an expert answering every query.

    ``expert.rate(query, rng=...)`` for a rating query, ``expert.compare(query, rng=...)`` for a comparison.
    """
    learner = Learner(cfg, simulate=simulate)
    rng = seeding.stream(cfg.seed, "expert")
    while (query := learner.ask()) is not None:
        if query.kind == "comparison":
            learner.tell(expert.compare(query, rng=rng))
        else:
            learner.tell(expert.rate(query, rng=rng))
    return TrialResult.from_learner(learner)
