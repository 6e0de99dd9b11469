"""Which rollout (segment) the learner asks about: EPD and the alternatives of thesis Section 7-3.

The thesis's learners query the arg-max of the expected policy divergence while it is above lambda_a and
not yet rated (Alg. 2/3 lines 11-12). Section 7-3 finds that the segmented acquisition "often just
focuses on one particular segment" and names remedies; this module holds them, and the usual baselines,
as pure functions of the acquisition values of the current batch:

* random segment queries -- with probability ``random_fraction`` a query the EPD rule would ask is
  replaced by a uniformly drawn unrated (rollout, segment) of the batch; the EPD query still follows on
  the next round, so the random queries come *besides* the EPD ones ("similar to policy exploration
  noise") and make up that fraction of the active queries on average;
* expert segment weights -- the EPD values of segment s are multiplied by ``weights[s]`` before the
  arg-max and the threshold (:func:`computer_segment_weights`: 1 where the computer expert's objective has
  a term, a floor elsewhere);
* random queries and maximum predictive variance (uncertainty sampling) -- baselines with a fixed number
  of queries per policy update (``schedule``, e.g. EPD's mean per update, so the query count matches);
* expert interrupts -- :func:`interrupt_choice`: the segment of the batch with the worst true segment
  return, chosen by the computer expert with some probability per update and volunteered to the learner
  outside the acquisition function.

Arrays: ``values`` and ``rated`` are ``(K, S)`` over the K rollouts of the batch and S segments (S = 1 for
the single-GP model: whole trajectories; S = 4 for the multi-GP model). Random draws come from the
caller's generator (the learner's ``acquisition`` stream, the expert's ``interrupt`` stream), never from
the exploration stream, so the policy's exploration noise does not shift.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, Sequence

import numpy as np

from sarl_lib import config, experts, tasks
from sarl_lib.epd import expected_policy_divergence

Kind = Literal["epd", "random", "max_variance"]
KINDS: tuple[str, ...] = ("epd", "random", "max_variance")
N_SEGMENTS = tasks.N_SEGMENTS


@dataclass(frozen=True, kw_only=True)
class Rule:
    """How the next query is chosen (the acquisition fields of a learner configuration).

    Attributes
    ----------
    kind : "epd" (thesis 4-4-1 / 5-3), "random" or "max_variance".
    tol : lambda_a, the EPD threshold (Alg. 2/3 line 12); unused by the baselines.
    random_fraction : probability in [0, 1) that an EPD query is replaced by a random unrated one.
    weights : per-segment weights ``(4,)`` >= 0 of the EPD values (multi GP only), or None.
    schedule : queries per policy update ``(n_updates,)`` for "random" and "max_variance"; empty for EPD.
    """

    kind: Kind = "epd"
    tol: float = 0.1
    random_fraction: float = 0.0
    weights: tuple[float, ...] | None = None
    schedule: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        config.check_choice("acquisition", self.kind, KINDS)
        config.check_real("random_segment_fraction", self.random_fraction, 0.0, 1.0, high_open=True)
        if self.weights is not None:
            if len(self.weights) != N_SEGMENTS:
                raise ValueError(f"segment_weights must have {N_SEGMENTS} entries; got {list(self.weights)!r}")
            for s, w in enumerate(self.weights):
                config.check_real(f"segment_weights[{s}]", w, 0.0)
        for k, n in enumerate(self.schedule):
            if float(n) != int(n) or n < 0:
                raise ValueError(f"query_schedule[{k}] must be an integer >= 0; got {n!r}")
        if self.kind != "epd" and not self.schedule:
            raise ValueError(f"acquisition {self.kind!r} needs a query_schedule (queries per policy update)")
        if self.kind != "epd" and (self.random_fraction or self.weights is not None):
            raise ValueError(f"random_segment_fraction and segment_weights modify EPD; acquisition is {self.kind!r}")

    @staticmethod
    def of(cfg: Any) -> "Rule":
        """The rule of a learner configuration (its fields ``acquisition``, ``tol``,
        ``random_segment_fraction``, ``segment_weights``, ``query_schedule``)."""
        return Rule(kind=cfg.acquisition, tol=cfg.tol, random_fraction=cfg.random_segment_fraction,
                    weights=cfg.segment_weights, schedule=tuple(int(n) for n in cfg.query_schedule))


def values(kind: str, model: Any, trajs: np.ndarray, h: float) -> np.ndarray:
    """Acquisition values ``(K, S)`` of the batch ``trajs (K, 800, 2)``.

    "epd": :func:`sarl_lib.epd.expected_policy_divergence` of every rollout (segment) for the batch's own
    PI^BB update; "max_variance": the model's predictive standard deviation (noise included) of every
    rollout (single GP) or segment (multi GP); "random": zeros (the choice ignores them).
    """
    if kind == "epd":
        return expected_policy_divergence(model, trajs, trajs, h)
    if kind == "max_variance":
        if hasattr(model, "segment_predict"):
            return model.segment_predict(trajs)[1]
        return model.predict(trajs)[1][:, None]
    if kind == "random":
        n_seg = N_SEGMENTS if hasattr(model, "segment_predict") else 1
        return np.zeros((len(trajs), n_seg))
    raise ValueError(f"acquisition must be one of {', '.join(map(repr, KINDS))}; got {kind!r}")


def weighted(u: np.ndarray, weights: Sequence[float] | None) -> np.ndarray:
    """``u (K, S)`` with segment s multiplied by ``weights[s]`` (S = 4); unchanged when ``weights`` is None
    or the values are of whole trajectories (S = 1)."""
    if weights is None or u.shape[1] == 1:
        return u
    return u * np.asarray(weights, float)[None, :]


def random_unrated(rated: np.ndarray, *, rng: np.random.Generator) -> tuple[int, int] | None:
    """A uniformly drawn ``(rollout, segment)`` index pair with ``rated`` False; None if all are rated."""
    free = np.argwhere(~np.asarray(rated, bool))
    if len(free) == 0:
        return None
    j, s = free[int(rng.integers(len(free)))]
    return int(j), int(s)


def select(u: np.ndarray, rated: np.ndarray, rule: Rule, *, update: int, asked: int,
           rng: np.random.Generator) -> tuple[int, int, str] | None:
    """The next query ``(rollout index, segment index, how)`` in the batch, or None to stop querying.

    Parameters
    ----------
    u : ndarray (K, S)        acquisition values (:func:`values`)
    rated : ndarray (K, S)    True where that rollout (segment) is already in the demonstrations
    rule : Rule
    update : 0-based policy update k;  asked : queries already asked in this update
    rng : the acquisition stream (drawn from only when a random choice is made or may be made)

    EPD: the arg-max of the weighted values; stop if it is rated or not above ``tol`` (Alg. 2/3 line 12,
    unchanged when the weights are None and the fraction 0). Then, with probability ``random_fraction``,
    a random unrated pair instead (how = "random"). Baselines: stop after ``schedule[update]`` queries;
    "random" draws an unrated pair, "max_variance" takes the unrated arg-max of ``u``.
    """
    if rule.kind == "epd":
        w = weighted(u, rule.weights)
        j, s = np.unravel_index(int(np.argmax(w)), w.shape)
        if rated[j, s] or not w[j, s] > rule.tol:
            return None
        if rule.random_fraction > 0 and rng.random() < rule.random_fraction:
            pick = random_unrated(rated, rng=rng)
            if pick is not None:
                return pick[0], pick[1], "random"
        return int(j), int(s), "epd"
    if update >= len(rule.schedule) or asked >= rule.schedule[update]:
        return None
    if rule.kind == "random":
        pick = random_unrated(rated, rng=rng)
        return None if pick is None else (pick[0], pick[1], "random")
    masked = np.where(np.asarray(rated, bool), -np.inf, u)
    if not np.isfinite(masked).any():
        return None
    j, s = np.unravel_index(int(np.argmax(masked)), masked.shape)
    return int(j), int(s), "max_variance"


# -- the computer expert's side ---------------------------------------------------------------------------
def computer_segment_weights(task: tasks.TaskConfig, floor: float) -> tuple[float, ...]:
    """The computer expert's segment weights ``(4,)``: 1 where its objective has a term (the viapoint in
    segment 2, the viaplane in segment 4; 0-based 1 and 3), ``floor`` elsewhere."""
    config.check_real("weight floor", floor, 0.0, 1.0)
    on = experts.objective_segments(task)
    return tuple(1.0 if s in on else float(floor) for s in range(N_SEGMENTS))


def interrupt_choice(trajs: np.ndarray, task: tasks.TaskConfig, *, probability: float, segmented: bool,
                     rng: np.random.Generator, rated: np.ndarray | None = None) -> tuple[int, int | None] | None:
    """The computer expert's interrupt: with ``probability`` (one draw from ``rng``), the rollout index of
    ``trajs (K, 800, 2)`` and the segment with the worst (lowest) true segment return of the batch
    (:func:`sarl_lib.tasks.true_segment_returns`), skipping pairs marked in ``rated (K, S)``; segment None
    when ``segmented`` is False (the worst whole trajectory). None when it does not interrupt or every pair
    is rated. Ties: the first rollout, then the first segment."""
    config.check_real("interrupt probability", probability, 0.0, 1.0)
    if not rng.random() < probability:
        return None
    if segmented:
        worst = np.array([tasks.true_segment_returns(t, task) for t in trajs], float)  # (K, 4)
    else:
        worst = np.array([[tasks.true_return(t, task)] for t in trajs], float)  # (K, 1)
    if rated is not None:
        worst = np.where(np.asarray(rated, bool), np.inf, worst)
    if not np.isfinite(worst).any():
        return None
    j, s = np.unravel_index(int(np.argmin(worst)), worst.shape)
    return int(j), (int(s) if segmented else None)
