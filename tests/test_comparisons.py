"""Comparison queries in the learner, the experts and EPD (chapter 9's feedback types).

References: replays of the learner's own event log (bit for bit), scipy.stats.norm (the expert's probit
answers), and EPD by brute force (each answer refitted in full at fixed hyperparameters).
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest
import scipy.stats

from sarl_lib import experts, pibb, pref_gp, tasks, threads
from sarl_lib.epd import expected_comparison_divergence
from sarl_lib.experts import ComputerExpert, ExpertConfig, SimulatedHumanExpert
from sarl_lib.learner import Learner, LearnerConfig, Query, run_trial
from sarl_lib.reward_models import MultiGPModel, SingleGPModel


def small(reward: str, feedback: str, **kw) -> LearnerConfig:
    return LearnerConfig(
        task=tasks.TaskConfig(task="viapoint"),
        reward=reward,
        tol=1e-3,
        n_initial=3,
        pibb=pibb.PIBBConfig(n_updates=2),
        seed=3,
        feedback=feedback,
        **kw,
    )


def answer_all(learner: Learner, expert, seed: int = 0) -> list:
    rng = np.random.default_rng(seed)
    answers = []
    while (q := learner.ask()) is not None:
        answers.append(expert.compare(q, rng=rng) if q.kind == "comparison" else expert.rate(q, rng=rng))
        learner.tell(answers[-1])
    return answers


def test_ratings_feedback_is_the_default_and_leaves_the_config_dict_unchanged():
    cfg = small("single", "ratings")
    assert "feedback" not in cfg.to_dict() and "query_cost" not in cfg.to_dict()
    assert LearnerConfig.from_dict(cfg.to_dict()) == cfg
    mixed = small("multi", "mixed", query_cost=(1.0, 0.5))
    assert LearnerConfig.from_dict(mixed.to_dict()) == mixed


@pytest.mark.parametrize(
    "bad, name",
    [
        ({"acquisition": "random"}, "acquisition"),
        ({"random_segment_fraction": 0.5}, "random_segment_fraction"),
    ],
)
def test_comparisons_need_the_epd_loop(bad, name):
    with pytest.raises(ValueError, match=name):
        small("single", "comparisons", **bad)
    with pytest.raises(ValueError, match="query_cost"):
        small("single", "mixed", query_cost=(1.0, 0.0))


@pytest.mark.parametrize("reward, feedback", [("single", "mixed"), ("multi", "comparisons")])
def test_a_comparison_trial_replays_bit_for_bit_from_its_event_log(reward, feedback):
    cfg = small(reward, feedback)
    learner = Learner(cfg)
    answers = answer_all(learner, ComputerExpert(cfg.task, ExpertConfig()))
    kinds = {q.kind for q in learner.queries}
    assert "comparison" in kinds
    logged = [e.get("answer", e.get("rating")) for e in learner.events if e["event"] == "tell"]
    assert logged == answers
    again = Learner.replay(cfg, logged)
    assert again.events == learner.events
    np.testing.assert_array_equal(again.theta, learner.theta)
    assert [h.true_return for h in again.history] == [h.true_return for h in learner.history]


def test_initial_comparisons_form_a_chain_per_segment():
    cfg = small("multi", "comparisons")
    learner = Learner(cfg)
    seen = []
    for _ in range((cfg.n_initial - 1) * 4):
        q = learner.ask()
        assert q.kind == "comparison" and q.iteration == 0
        assert q.describe() == {
            "query": q.index,
            "rollout": q.rollout_id,
            "segment": q.segment,
            "iteration": 0,
            "kind": "comparison",
            "other": q.other_id,
        }
        seen.append((q.rollout_id, q.other_id, q.segment))
        learner.tell("tie" if q.segment != 1 else "a")
    assert seen == [(i, i + 1, s) for i in range(cfg.n_initial - 1) for s in range(4)]


def _state(learner: Learner):
    return (len(learner.events), learner.n_queries, learner.model, learner.ask())


def test_malformed_answers_are_refused_by_name_and_change_nothing():
    cfg = small("single", "mixed")
    learner = Learner(cfg)
    while (q := learner.ask()).iteration == 0:
        learner.tell(-0.05)
    before = _state(learner)
    cases = [
        (lambda: learner.volunteer_comparison(99, 0, None, "a"), "unknown rollout 99"),
        (lambda: learner.volunteer_comparison(1, 1, None, "a"), "a = b = 1"),
        (lambda: learner.volunteer_comparison(0, 1, 2, "a"), "segment 2"),
        (lambda: learner.volunteer_comparison(0, 1, None, "c"), "'c'"),
    ]
    if q.kind == "comparison":
        cases += [(lambda: learner.tell("maybe"), "'maybe'"), (lambda: learner.tell(0.5), "0.5")]
    else:
        cases += [(lambda: learner.tell("a"), "'a'")]
    for call, name in cases:
        with pytest.raises(ValueError, match=name):
            call()
        assert _state(learner)[:2] == before[:2] and learner.model is before[2] and learner.ask() is before[3]


def test_a_volunteered_comparison_is_logged_and_replayed():
    cfg = small("single", "mixed")
    learner = Learner(cfg)
    while learner.ask().iteration == 0:
        learner.tell(-0.05)
    learner.volunteer_comparison(0, 2, None, "b")
    vol = [e for e in learner.events if e["event"] == "volunteer"]
    assert vol[0]["kind"] == "comparison" and learner.queries[-1].source == "volunteered"
    assert learner.queries[-1].query is None and learner.queries[-1].answer == "b"
    answers = answer_all(learner, ComputerExpert(cfg.task, ExpertConfig()))
    again = Learner.replay(cfg, [-0.05] * cfg.n_initial + answers, volunteered=vol)
    assert again.events == learner.events


def test_a_comparison_costing_far_more_is_never_asked_in_mixed():
    cfg = small("single", "mixed", query_cost=(1.0, 1e9))
    result = run_trial(cfg, ComputerExpert(cfg.task, ExpertConfig()))
    assert result.queries_by_kind["comparison"] == 0 and result.queries_by_kind["rating"] == result.n_queries


def _query(a: np.ndarray, b: np.ndarray, segment=None) -> Query:
    return Query(0, 0, segment, 1, a, "comparison", 1, b)


def test_the_computer_expert_compares_with_the_noise_of_two_ratings():
    cfg = ExpertConfig(sigma=0.004)
    assert cfg.comparison_noise() == pytest.approx(math.sqrt(2) * 0.004, rel=1e-15)
    assert ExpertConfig(sigma=0.004, noise="uniform").comparison_noise() == pytest.approx(
        math.sqrt(2) * 0.004 / math.sqrt(12)
    )
    rng = np.random.default_rng(0)
    n, diff, noise = 4000, 0.003, cfg.comparison_noise()
    wins = sum(experts._judge(diff, noise, 0.0, rng=rng) == "a" for _ in range(n))
    p = scipy.stats.norm.cdf(diff / noise)
    assert abs(wins / n - p) <= 4 * math.sqrt(p * (1 - p) / n)
    ties = [experts._judge(diff, noise, 0.01, rng=rng) for _ in range(n)]
    p_tie = scipy.stats.norm.cdf((0.01 - diff) / noise) - scipy.stats.norm.cdf((-0.01 - diff) / noise)
    assert abs(ties.count("tie") / n - p_tie) <= 4 * math.sqrt(p_tie * (1 - p_tie) / n)


def test_experts_tie_on_segments_without_an_objective_and_replay_answers():
    task = tasks.TaskConfig(task="viapoint")
    t = np.linspace(0, 1, 800)[:, None]
    a, b = np.hstack([t, t]), np.hstack([t, 0.5 * t])
    rng = np.random.default_rng(0)
    for expert in (ComputerExpert(task, ExpertConfig()), SimulatedHumanExpert(task, ExpertConfig(sigma=0.3))):
        assert expert.compare(_query(a, b, segment=0), rng=rng) == "tie"
        assert expert.compare(_query(a, b), rng=rng) in experts.ANSWERS
    replay = experts.ReplayExpert(["a", 0.5])
    assert replay.compare(_query(a, b), rng=None) == "a"
    with pytest.raises(ValueError, match="'x'"):
        experts.ReplayExpert(["x"]).compare(_query(a, b))


def _trajs(rng: np.random.Generator, n: int) -> np.ndarray:
    t = np.linspace(0.0, 1.0, 800)
    base = np.stack([0.5 * t, 0.5 - 0.2 * t], axis=1)
    bumps = np.stack([np.sin(np.pi * t * (j + 1)) for j in range(4)], axis=1)
    return base[None] + np.einsum("tj,njd->ntd", bumps, rng.normal(0.0, 0.05, size=(n, 4, 2)))


def _viapoint(traj: np.ndarray) -> float:
    return -float(np.sum((traj[299] - (0.3, 0.6)) ** 2))


def _brute_force_epd(model, batch: np.ndarray, h: float) -> np.ndarray:
    """EPD of every pair and segment with each answer's posterior refitted in full (hyperparameters fixed)."""
    current = pibb.weights(model.returns(batch), h)
    gps = [model.gp] if isinstance(model, SingleGPModel) else list(model.gps)
    X = model.inputs(batch)
    X = X[:, None] if isinstance(model, SingleGPModel) else X  # (K, S, D)
    seg_means = np.stack([g.latent(X[:, s])[0] for s, g in enumerate(gps)])
    out = np.zeros((len(batch) * (len(batch) - 1) // 2, len(gps)))
    for p, (i, j) in enumerate(zip(*np.triu_indices(len(batch), 1))):
        for s, g in enumerate(gps):
            lp = g.post.log_params
            mean, S = g.latent(X[[i, j], s])
            probs = pref_gp.answer_probabilities(
                mean[0] - mean[1], S[0, 0] + S[1, 1] - 2 * S[0, 1], float(np.exp(lp[-1])), g.post.data.band
            )
            for k, answer in enumerate(("a", "b", "tie")):
                if answer == "tie" and not g.post.data.band > 0:
                    continue
                new = g.add_comparison(X[i, s], X[j, s], answer)
                data = dataclasses.replace(new.pref_data(), band=g.post.data.band)
                means = pref_gp.predict(pref_gp.laplace(data, lp), X[:, s], noise=False)[0]
                w = pibb.weights(seg_means.sum(0) - seg_means[s] + means, h)
                out[p, s] += probs[k] * float(np.sum(w * (np.log(w) - np.log(current))))
    return out


@pytest.mark.parametrize("layout", ["single", "multi"])
def test_comparison_epd_matches_brute_force_refits(layout):
    """Within 6 % of the largest EPD of refitting each answer's mode in full, the same arg max.

    Measured: 4.5 % (single GP, whose fitted sigma_p makes the new term's curvature move the old terms'
    most) and 2.1 % (multi GP).
    """
    rng = np.random.default_rng(2)
    model = SingleGPModel.empty(False) if layout == "single" else MultiGPModel.empty(False)
    trajs = _trajs(rng, 10)
    for k, traj in enumerate(trajs[:4]):
        r = _viapoint(traj) + 0.004 * rng.standard_normal()
        model = model.add(traj, r) if layout == "single" else model.add(traj, r if k % 2 else 0.0, 1)
    for a, b in ((4, 5), (6, 7), (8, 9), (4, 9)):
        ans = "a" if _viapoint(trajs[a]) > _viapoint(trajs[b]) else "b"
        for s in [None] if layout == "single" else range(4):
            model = model.add_comparison(trajs[a], trajs[b], ans if s in (None, 1) else "tie", s)
    with threads.one_blas_thread():
        model = model.refit(None, rng=rng, method="lbfgsb")
        batch = _trajs(rng, 5)
        got = expected_comparison_divergence(model, batch, 10.0)
        ref = _brute_force_epd(model, batch, 10.0)
    assert got.shape == ref.shape
    np.testing.assert_allclose(got, ref, rtol=0, atol=0.06 * ref.max())
    assert np.argmax(got) == np.argmax(ref)


def test_a_model_copy_is_not_needed_for_hypothetical_answers():
    """The hypothetical comparisons leave the model as it was (models are immutable)."""
    rng = np.random.default_rng(1)
    model = SingleGPModel.empty(False)
    for traj in _trajs(rng, 4):
        model = model.add(traj, _viapoint(traj))
    model = model.refit(None, rng=rng, method="lbfgsb")
    before = copy.deepcopy(model.gp.y)
    expected_comparison_divergence(model, _trajs(rng, 4), 10.0)
    np.testing.assert_array_equal(model.gp.y, before)
