"""The why-this-query panel: the pass's best candidates, lambda_a, the multi GP's per-segment model."""

from __future__ import annotations

import dataclasses

import numpy as np

from sarl_lib.rating import sessions, why_panel
from sarl_lib.rating.sessions import Session
from sarl_lib.rating.window import RatingWindow


def _window(tmp_path, protocol, feedback="ratings"):
    cfg = dataclasses.replace(sessions.manual_config(protocol, seed=2, n_updates=2), feedback=feedback)
    session = Session.create(tmp_path / "why.jsonl", cfg, protocol=protocol)
    return RatingWindow(session, double_click_guard=0.0, results_folder=tmp_path / "results")


def _answer_until_active(w, answer):
    while w.query is not None and w.query.iteration == 0:
        w.keys.value = ""
        w.keys.value = answer


def test_an_initial_query_has_no_candidates_and_says_so(tmp_path):
    w = _window(tmp_path, "viapoint_single")
    assert w.why.shown["candidates"] == [] and "initial demonstration" in w.why.note.get_text()
    assert w.why.widget.outputs  # drawn once


def test_the_panel_shows_the_chosen_query_and_the_next_three_from_the_pass(tmp_path):
    w = _window(tmp_path, "viapoint_multi")
    _answer_until_active(w, "5\n")
    q, L = w.query, w.learner
    cands = w.why.shown["candidates"]
    p = L.current_passes[-1]
    assert p.query == q.index and len(cands) == why_panel.N_SHOWN
    # brute force: every finite value of the pass, sorted, against the panel's
    values = np.sort(p.values[np.isfinite(p.values)].ravel())[::-1]
    assert [c["value"] for c in cands] == list(values[: why_panel.N_SHOWN])
    assert (cands[0]["rollout"], cands[0]["segment"]) == (q.rollout_id, q.segment)
    assert cands[0]["value"] > w.cfg.tol == w.why.tol.get_xdata()[0]
    assert [b.get_width() for b in w.why.bars] == [c["value"] for c in cands]
    mean, std = L.model.segment_predict(q.traj[None])
    np.testing.assert_allclose(w.why.shown["model"][0], np.concatenate([mean[0], std[0]]), atol=1e-9)
    np.testing.assert_allclose(w.why.means[0].get_ydata(), mean[0], atol=1e-9)


def test_a_comparison_pass_shows_pairs_by_their_rollouts(tmp_path):
    w = _window(tmp_path, "viapoint_single", feedback="comparisons")
    _answer_until_active(w, "a")
    q, p = w.query, w.learner.current_passes[-1]
    cands = w.why.shown["candidates"]
    assert p.kind == "comparison" and cands[0]["kind"] == "comparison"
    assert (cands[0]["rollout"], cands[0]["other"]) == (q.rollout_id, q.other_id)
    assert cands[0]["value"] == np.nanmax(p.pair_values)
    assert why_panel.label(cands[0]) == f"r{q.rollout_id} vs r{q.other_id}"
