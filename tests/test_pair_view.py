"""The rating window's pair view: comparisons answered by key or button, bad input refused, nothing logged."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from conftest import assert_identical

from sarl_lib.learner import Learner
from sarl_lib.rating import memo, pair_view, sessions
from sarl_lib.rating.sessions import Session, SessionError
from sarl_lib.rating.window import RatingWindow


def _window(tmp_path, feedback="comparisons", protocol="viapoint_single", n_updates=1, **kw):
    cfg = dataclasses.replace(
        sessions.manual_config(protocol, seed=2, n_updates=n_updates), feedback=feedback
    )
    kw.setdefault("double_click_guard", 0.0)
    session = Session.create(tmp_path / "pairs.jsonl", cfg, protocol=protocol)
    return RatingWindow(session, results_folder=tmp_path / "results", **kw)


def _events(w):
    return [json.loads(line) for line in w.session.path.read_text().splitlines()[1:]]


def _type(w, text):
    w.keys.value = text


def test_a_comparison_is_drawn_as_a_pair_and_answered_with_the_keys(tmp_path):
    w = _window(tmp_path)
    q = w.query
    assert q.kind == "comparison" and w.shown["kind"] == "comparison"
    assert (w.shown["rollout"], w.shown["other"]) == (q.rollout_id, q.other_id) == (0, 1)
    assert w.pair_row.widget.layout.display == "flex" and not w.pair_row.buttons["a"].disabled
    assert "A" in w.question.value and "B" in w.question.value
    # the B artists hold B's trajectory, A's the query's
    np.testing.assert_array_equal(w.canvas.full_b[2].get_xydata(), q.other_traj)
    np.testing.assert_array_equal(w.canvas.full[2].get_xydata(), q.traj)
    assert w.canvas.legends["pair"].get_visible() and not w.canvas.legends["whole"].get_visible()
    _type(w, "a")
    assert w.query.index == 1 and w.keys.value == ""
    _type(w, "=")
    _type(w, "b")
    assert [(e["event"], e.get("answer")) for e in _events(w)] == [
        ("compare", "a"),
        ("compare", "tie"),
        ("compare", "b"),
    ]
    _type(w, "u")
    assert _events(w)[-1]["event"] == "undo" and w.query.index == 2
    assert w.session.ratings == ["a", "tie"] and "answer 'b'" in w.message_text
    w.pair_row.buttons["tie"].click()
    assert w.session.ratings == ["a", "tie", "tie"]
    headless = sessions.replay(Session.open(w.session.path, readonly=True))
    assert headless.ask().describe() == w.learner.ask().describe()


@pytest.mark.parametrize(
    "act, needle",
    [
        (lambda w: _type(w, "x"), "'x' is not an answer to a comparison"),
        (lambda w: _type(w, "5\n"), "'5' is not an answer to a comparison"),
        (lambda w: _type(w, "z"), "'z' is not an answer to a comparison"),
        (lambda w: w.rate(5.0), "asks for a comparison, not a rating"),
        (lambda w: pair_view.answer(w, "c"), "'c' is not an answer to a comparison"),
    ],
)
def test_input_that_is_not_an_answer_is_refused_by_name_and_nothing_logged(tmp_path, act, needle):
    w = _window(tmp_path)
    try:
        act(w)
    except SessionError as exc:  # the API raises; the field shows the message
        w._say("error", f"Refused: {exc}")
    assert needle in w.message_text and _events(w) == [] and w.query.index == 0


def test_a_double_key_press_answers_once(tmp_path):
    w = _window(tmp_path)
    _type(w, "a")
    _type(w, "aa")  # the second press reached the kernel after the field was emptied for the next query
    assert [e["answer"] for e in _events(w)] == ["a"] and w.query.index == 1
    assert "typed before the query appeared" in w.message_text


def test_an_answer_to_a_query_no_longer_pending_is_refused(tmp_path):
    w = _window(tmp_path)
    stale = w.query
    _type(w, "b")
    w.query = stale  # a window showing an answered query (e.g. a second window's state)
    with pytest.raises(SessionError, match="query index 0 is not pending"):
        pair_view.answer(w, "a")
    assert [e["answer"] for e in _events(w)] == ["b"]


def test_a_rating_query_refuses_a_comparison_answer_and_keeps_its_keys(tmp_path):
    w = _window(tmp_path, feedback="ratings")
    assert w.query.kind == "rating" and w.pair_row.widget.layout.display == "none"
    with pytest.raises(SessionError, match="asks for a rating: there is no comparison"):
        pair_view.answer(w, "a")
    _type(w, "a")  # not a key of the rating field: a number is expected
    assert _events(w) == []
    _type(w, "")
    _type(w, "z")
    assert [e["rating"] for e in _events(w)] == [0.0]


def test_undo_of_a_comparison_with_the_memo_equals_a_fresh_replay_bit_for_bit(tmp_path):
    """The Laplace GP fits and the comparisons' EPD go through the memo too (the undo's replay takes them
    from it), and the result is a fresh replay's bit for bit."""
    w = _window(tmp_path, n_updates=2)
    rng = np.random.default_rng(1)
    while w.query is not None and w.query.index < 12:
        _type(w, "")
        _type(w, rng.choice(["a", "b", "="]))
    assert w.memo.misses["fit"] > 0
    hits = dict(w.memo.hits)
    w.undo_button.click()
    assert w.memo.hits["fit"] > hits["fit"] and w.memo.hits["simulate"] > hits["simulate"]
    assert w.memo.hits["epd"] > hits["epd"]  # the comparisons' EPD passes too
    fresh = Learner.replay(w.cfg, w.session.ratings)  # no memo: computed anew
    assert fresh.events == w.learner.events
    for name in ("queries", "history", "theta", "model", "n_rollouts"):
        assert_identical(getattr(fresh, name), getattr(w.learner, name), name)
    assert_identical(fresh.ask(), w.learner.ask(), "pending query")


def test_the_memo_fingerprint_is_the_exact_value():
    a = sessions.manual_config("viapoint_single")  # a frozen dataclass tree
    x = np.arange(6.0).reshape(2, 3)
    assert memo.fingerprint((x, a, 0.1, None)) == memo.fingerprint((x.copy(), a, 0.1, None))
    y = x.copy()
    y[1, 2] = np.nextafter(y[1, 2], 9.0)  # one ulp
    assert memo.fingerprint(y) != memo.fingerprint(x)
    assert memo.fingerprint(x.astype(np.float32)) != memo.fingerprint(x)
    assert memo.fingerprint(0.1) != memo.fingerprint(0.1 + 1e-17 + 2**-56)
    with pytest.raises(TypeError, match="cannot fingerprint a object"):
        memo.fingerprint(object())


def test_a_comparison_hides_the_rating_controls_and_maps_the_arrow_keys(tmp_path):
    """While a comparison is shown the slider, Rate and 0 are hidden (in place); the page script that turns
    the arrow keys into ``a`` / ``b`` is in the pair row's output (the browser test presses them)."""
    w = _window(tmp_path)
    for control in (w.slider, w.rate_button, w.zero_button):
        assert control.layout.visibility == "hidden"
    script = w.pair_row.script.outputs[0]["data"]["application/javascript"]
    assert script == pair_view.ARROW_KEYS_JS and "ArrowLeft: 'a', ArrowRight: 'b'" in script
    rated = _window(tmp_path / "r", feedback="ratings")
    for control in (rated.slider, rated.rate_button, rated.zero_button):
        assert control.layout.visibility == "visible"
