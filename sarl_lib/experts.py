"""Experts that answer the learner's queries (thesis 6-1).

* :class:`ComputerExpert` -- the hand-coded return plus rating noise (thesis 6-1-1, facts §2.3). It rates
  whole trajectories (single-GP learner) or one segment (multi-GP learner); segments that carry no
  objective get exactly 0 with no noise, as the original's segmented experts.
* :class:`SimulatedHumanExpert` -- a stand-in for a person: its own 0-10 scale, monotone in the true
  return, with human-sized judgement noise. Results that use it are labelled simulated.
* :class:`ReplayExpert` -- the ratings of a recorded session, in order.

All experts share one method, ``rate(query, *, rng) -> float``; for a comparison query (``query.kind ==
"comparison"``: is rollout A, ``query.traj``, or B, ``query.other_traj``, better -- in ``query.segment`` or
whole) they answer ``compare(query, *, rng) -> "a" | "b" | "tie"``.

Comparison noise. A comparison is answered from the noisy difference d = R(A) - R(B) + sigma_c z, z ~ N(0,
1): "tie" when |d| < ``tie_threshold``, else "a" if d > 0, "b" if d < 0. The default sigma_c = sqrt(2) times
the rating noise's standard deviation (``sigma`` for Gaussian noise, ``sigma / sqrt(12)`` for the uniform
one) gives a comparison exactly the noise of the difference of two independent ratings, so a comparison and
a rating of the same expert carry the same information about R: what chapter 9 compares is then the query
type, not two experts of different skill. A segment that carries no objective is rated exactly 0 with no
noise; two such segments are compared exactly, as "tie".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from sarl_lib import config, tasks

Noise = Literal["gaussian", "uniform"]


@dataclass(frozen=True, kw_only=True)
class ExpertConfig:
    """How queries are answered in a headless run.

    Attributes
    ----------
    kind : "computer" (thesis 6-1-1) or "simulated_human" (:class:`SimulatedHumanExpert`, a stand-in
        for a person; its ``sigma`` is judgement noise on its 0-10 scale, e.g. 0.3).
    sigma : rating noise scale. Gaussian noise has standard deviation ``sigma``; "uniform" noise is
        ``sigma * U(0, 1)`` -- biased, mean sigma/2 -- which is what the original code's viapoint
        single-GP expert used (facts §2.3, §9.2 item 5), while the thesis text says zero-mean Gaussian.
    noise : "gaussian" or "uniform".
    sigma_c : probit noise std of a comparison (module docstring), on the rating's scale; None: sqrt(2) x
        the rating noise's std (:meth:`comparison_noise`).
    tie_threshold : a comparison whose noisy difference is below this in magnitude is answered "tie";
        0 (the default) never ties, except on segments without an objective.
    """

    kind: Literal["computer", "simulated_human"] = "computer"
    sigma: float = 0.004
    noise: Noise = "gaussian"
    # options added after sessions were recorded (config.added): their defaults leave ratings unchanged
    sigma_c: float | None = config.added(None)
    tie_threshold: float = config.added(0.0)

    def __post_init__(self) -> None:
        config.check_literals(self)
        config.check_real("ExpertConfig.sigma", self.sigma, 0.0)
        if self.sigma_c is not None:
            config.check_real("ExpertConfig.sigma_c", self.sigma_c, 0.0)
        config.check_real("ExpertConfig.tie_threshold", self.tie_threshold, 0.0)

    def comparison_noise(self) -> float:
        """sigma_c: the configured one, or sqrt(2) x the rating noise's std (module docstring)."""
        if self.sigma_c is not None:
            return float(self.sigma_c)
        std = self.sigma / math.sqrt(12.0) if self.noise == "uniform" else self.sigma
        return math.sqrt(2.0) * std


Answer = Literal["a", "b", "tie"]
#: The answers of a comparison query, in the order the models code them (+1, -1, 0).
ANSWERS: tuple[str, ...] = ("a", "b", "tie")


def check_answer(answer) -> str:
    """``answer`` if it is one of :data:`ANSWERS`; ``ValueError`` naming it otherwise."""
    if not isinstance(answer, str) or answer not in ANSWERS:
        raise ValueError(f"a comparison answer must be one of 'a', 'b', 'tie'; got {answer!r}")
    return answer


def _judge(diff: float, noise_std: float, tie_threshold: float, *, rng: np.random.Generator) -> str:
    """The answer of a noisy difference R(A) - R(B) (module docstring); draws one normal from ``rng``."""
    d = diff + noise_std * float(rng.standard_normal())
    if abs(d) < tie_threshold:
        return "tie"
    return "a" if d > 0 else "b"


def objective_segments(task: tasks.TaskConfig) -> tuple[int, ...]:
    """0-based segments that carry an objective term.

    The viapoint's segment 1, and the viaplane's segment 3.
    """
    return (1,) if task.task == "viapoint" else (1, 3)


def objective_weights(task: tasks.TaskConfig, floor: float = 0.1) -> tuple[float, ...]:
    """Per-segment weights of the acquisition values (thesis 7-3).

    "Expert-weighted segments": 1 where the task's objective has a term (:func:`objective_segments`),
    ``floor`` elsewhere.
    """
    config.check_real("floor", floor, 0.0, 1.0, low_open=True)
    return tuple(1.0 if s in objective_segments(task) else float(floor) for s in range(tasks.N_SEGMENTS))


def worst_segment(trajs: np.ndarray, task: tasks.TaskConfig) -> tuple[int, int]:
    """``(rollout index, segment)`` of the lowest true segment return.

    Among ``trajs (K, 800, 2)``: the segment a computer expert volunteers a rating for (thesis 7-3,
    "expert interrupts").
    """
    returns = np.asarray(tasks.true_segment_returns(trajs, task), float)  # (K, 4)
    j, s = np.unravel_index(int(np.argmin(returns)), returns.shape)
    return int(j), int(s)


@dataclass(frozen=True)
class ComputerExpert:
    """Noisy hand-coded return (thesis 6-1-1): R_E = R_true + noise."""

    task: tasks.TaskConfig
    cfg: ExpertConfig

    def noise(self, *, rng: np.random.Generator) -> float:
        """One draw of the rating noise."""
        if self.cfg.noise == "uniform":
            return self.cfg.sigma * float(rng.random())
        return self.cfg.sigma * float(rng.standard_normal())

    def rate(self, query, *, rng: np.random.Generator) -> float:
        """Rating of ``query.traj (800, 2)``: the whole trajectory, or segment ``query.segment``."""
        if query.segment is None:
            return float(tasks.true_return(query.traj, self.task)) + self.noise(rng=rng)
        value = float(tasks.true_segment_returns(query.traj, self.task)[query.segment])
        if query.segment in objective_segments(self.task):
            value += self.noise(rng=rng)
        return value

    def compare(self, query, *, rng: np.random.Generator) -> str:
        """The answer ("a", "b" or "tie") to a comparison query: true (segment) returns, probit noise.

        See the module docstring.
        """
        if query.segment is None:
            diff = float(
                tasks.true_return(query.traj, self.task) - tasks.true_return(query.other_traj, self.task)
            )
        elif query.segment in objective_segments(self.task):
            a = tasks.true_segment_returns(query.traj, self.task)[query.segment]
            diff = float(a - tasks.true_segment_returns(query.other_traj, self.task)[query.segment])
        else:
            return "tie"
        return _judge(diff, self.cfg.comparison_noise(), self.cfg.tie_threshold, rng=rng)


@dataclass
class ReplayExpert:
    """The ratings of a recorded session, answered in order.

    The thesis's human-expert runs, headless. With ``queries`` (the recorded ``Query.describe()`` dicts) every
    query asked is checked against the recorded one, so a session replayed under a configuration or code that
    asks differently is refused instead of silently answered with the wrong ratings.
    """

    ratings: Sequence[float | str]
    queries: Sequence[dict] | None = None
    position: int = 0

    def rate(self, query, *, rng: np.random.Generator | None = None) -> float:
        return float(self._next(query))

    def compare(self, query, *, rng: np.random.Generator | None = None) -> str:
        """The recorded answer ("a", "b" or "tie") of a comparison query."""
        return check_answer(self._next(query))

    def _next(self, query):
        if self.position >= len(self.ratings):
            raise ValueError(
                f"the recorded session has {len(self.ratings)} ratings but the learner asked query "
                f"{query.index}: the session does not match this configuration"
            )
        if self.queries is not None and dict(self.queries[self.position]) != query.describe():
            raise ValueError(
                f"replay mismatch at rating {self.position}: the learner asked {query.describe()}, "
                f"the session recorded {dict(self.queries[self.position])}"
            )
        value = self.ratings[self.position]
        self.position += 1
        return value


@dataclass(frozen=True)
class SimulatedHumanExpert:
    """A stand-in for a person where no session was recorded.

    Results that use it are labelled "simulated". People rate on a scale of their own: the thesis's author
    used about 0 (bad) ... 9 (good) with one decimal, and 0 for segments without an objective (facts §8.5).
    This rater maps the hand-coded return R <= 0 monotonically onto 0 ... 10,

        rating = 10 exp(-sqrt(-R) / scale),

    (sqrt(-R) is the viapoint distance in metres for the viapoint task), adds judgement noise with
    standard deviation ``cfg.sigma`` on that scale, rounds to one decimal and clips to [0, 10].

    ``scale`` = 0.15 m puts the initial demonstrations (viapoint distance about 0.24 m, plane error
    sqrt(SSE) about 0.17 m) near 2 on the scale, as a person uses the range of what they are shown, and
    still separates 1 cm from 2 cm by about 0.6 -- twice the judgement noise; a scale of 0.05 m would rate
    every initial rollout about 0.1, below the noise.
    """

    task: tasks.TaskConfig
    cfg: ExpertConfig
    scale: float = 0.15

    def rate(self, query, *, rng: np.random.Generator) -> float:
        score = self._score(query.traj, query.segment)
        if score is None:
            return 0.0
        return float(np.clip(np.round(score + self.cfg.sigma * rng.standard_normal(), 1), 0.0, 10.0))

    def compare(self, query, *, rng: np.random.Generator) -> str:
        """The answer ("a", "b" or "tie"): the difference of the two (unrounded) scores plus judgement noise.

        Noise std sigma_c on the 0-10 scale (default sqrt(2) ``cfg.sigma``, the difference of two
        ratings' noise), ties below ``cfg.tie_threshold``; segments without an objective tie. Simulated.
        """
        a, b = self._score(query.traj, query.segment), self._score(query.other_traj, query.segment)
        if a is None:
            return "tie"
        return _judge(a - b, self.cfg.comparison_noise(), self.cfg.tie_threshold, rng=rng)

    def _score(self, traj: np.ndarray, segment: int | None) -> float | None:
        """The noiseless 0-10 score of ``traj`` (or its segment); None for a segment without an objective."""
        if segment is None:
            value = float(tasks.true_return(traj, self.task))
        elif segment in objective_segments(self.task):
            value = float(tasks.true_segment_returns(traj, self.task)[segment])
        else:
            return None
        return float(10.0 * np.exp(-np.sqrt(max(-value, 0.0)) / self.scale))


def make_expert(task: tasks.TaskConfig, cfg: ExpertConfig):
    """The expert that ``cfg.kind`` names, for ``task``."""
    if cfg.kind == "computer":
        return ComputerExpert(task, cfg)
    return SimulatedHumanExpert(task, cfg)
