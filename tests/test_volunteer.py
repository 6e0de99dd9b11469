"""Rate a segment now: a volunteered rating in the rating window (segment protocols), logged and replayed
like any other rating; bad input is refused with its reason and logs nothing."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_rating import _events, _window, assert_same_learner, expert_rating

from sarl_lib.rating import sessions
from sarl_lib.rating.sessions import SessionError


def _to_first_update(w) -> None:
    """Rate the initial demonstrations (by the slider and Rate) up to the first query of update 1."""
    while w.query.iteration == 0:
        w.slider.value = expert_rating(w.query)
        w.rate_button.click()


def _free(w):
    """A (rollout, segment) of the current batch not rated yet and not the one asked."""
    q, rated = w.query, {(r.rollout, r.segment) for r in w.learner.queries}
    return next(
        (r, s)
        for r in w.learner.current_batch
        for s in range(4)
        if (r, s) not in rated and (r, s) != (q.rollout_id, q.segment)
    )


@pytest.fixture(scope="module")
def volunteered(tmp_path_factory):
    """A finished 1-update multi-GP session with one volunteered rating, one volunteered and undone, and
    one undone by the key after it."""
    w = _window(tmp_path_factory.mktemp("ratings"), name="vol", protocol="viapoint_multi", n_updates=1)
    _to_first_update(w)
    pending = w.query
    rollout, segment = _free(w)
    w.volunteer(rollout, segment, 7.5)
    assert w.query == pending and w.learner.ask() == pending  # the query stays pending
    assert "Saved: volunteered rating of rollout" in w.message_text and "+ 1 volunteered" in w.counters.value
    other = _free(w)
    w.volunteer(*other, 1.0)
    w.keys.value = "u"  # undoes the latest rating in effect: the second volunteer
    assert "Undone: the volunteered rating" in w.message_text and w.query == pending
    while w.query is not None:
        w.slider.value = expert_rating(w.query)
        w.rate_button.click()
    return w, (rollout, segment)


def test_a_volunteered_rating_is_logged_and_replays_bit_for_bit(volunteered):
    w, (rollout, segment) = volunteered
    events = _events(w.session.path)
    vol = [e for e in events if e["event"] == "volunteer"]
    assert [(e["rollout"], e["segment"], e["rating"]) for e in vol][0] == (rollout, segment, 7.5) and len(
        vol
    ) == 2
    assert json.loads(w.session.path.read_text().splitlines()[0])["version"] == 4
    assert [(v.rollout, v.segment) for v in w.session.volunteered] == [(rollout, segment)]
    assert [q.source for q in w.learner.queries].count("volunteered") == 1
    headless = sessions.replay(sessions.Session.open(w.session.path, readonly=True))
    assert_same_learner(headless, w.learner)
    result = sessions.session_results(
        w.session.path
    )  # no warning: the done event counts the answered queries
    assert result.queries == w.result.queries and np.array_equal(result.final_traj, w.result.final_traj)
    assert sessions.results_summary(result)["n_volunteered"] == 1


def test_a_session_with_a_volunteer_resumes_at_the_same_state(tmp_path):
    w = _window(tmp_path, name="resume", protocol="viapoint_multi", n_updates=1)
    _to_first_update(w)
    w.volunteer(*_free(w), 4.0)  # volunteered while the query is pending, then the window is closed
    w.session.close()
    again = _window(tmp_path, name="resume", protocol="viapoint_multi", n_updates=1)
    assert again.query == w.query and "+ 1 volunteered" in again.counters.value
    assert_same_learner(again.learner, w.learner)


def test_bad_volunteers_are_refused_and_log_nothing(tmp_path):
    w = _window(tmp_path, name="bad", protocol="viapoint_multi", n_updates=1)
    log = w.session.path
    with pytest.raises(SessionError, match="no batch is current"):
        w.volunteer(0, 1, 5.0)  # during the initial demonstrations
    assert w.volunteer_row.button.disabled and w.volunteer_row.rollout.options == ()
    _to_first_update(w)
    before, batch = log.read_bytes(), w.learner.current_batch
    rollout, segment = _free(w)
    assert not w.volunteer_row.button.disabled and [v for _, v in w.volunteer_row.rollout.options] == list(
        batch
    )
    for args, reason in [
        ((rollout, segment, float("nan")), "finite"),
        ((rollout, segment, 10.5), "outside the scale"),
        ((rollout, segment, "7"), "must be a number"),
        ((rollout, 4, 5.0), "segment 4 does not exist"),
        ((rollout, -1, 5.0), "does not exist"),
        ((rollout, None, 5.0), "does not exist"),
        ((0, segment, 5.0), "rollout 0 is not in the current batch"),
        ((10_000, segment, 5.0), "not in the current batch"),
    ]:
        with pytest.raises(SessionError, match=reason) as refused:
            w.volunteer(*args)
        assert "nothing was logged" in str(refused.value) and log.read_bytes() == before
    w.volunteer(rollout, segment, 5.0)
    after = log.read_bytes()
    with pytest.raises(SessionError, match="is rated already"):
        w.volunteer(rollout, segment, 6.0)
    # through the row: a text that is not a number, and NaN, are refused in the message
    row = w.volunteer_row
    row.rollout.value, row.segment.value = _free(w)
    for text, reason in [
        ("abc", "'abc' is not a rating"),
        ("nan", "'nan' is not a rating"),
        ("7.25", "one decimal: 7.25"),
        ("", "type the rating"),
    ]:
        row.rating.value = text
        row.button.click()
        assert (
            w.message_text.startswith("Refused: ") and reason in w.message_text and log.read_bytes() == after
        )
    row.rating.value = "2.5"
    row.button.click()
    assert (
        _events(log)[-1]["event"] == "volunteer"
        and _events(log)[-1]["rating"] == 2.5
        and row.rating.value == ""
    )


def test_a_single_gp_window_has_no_volunteer_row(tmp_path):
    w = _window(tmp_path)
    assert w.volunteer_row is None
    with pytest.raises(SessionError, match="needs a segment protocol"):
        w.volunteer(0, 0, 5.0)


def test_the_reader_checks_volunteer_events(volunteered, tmp_path):
    w, _ = volunteered
    lines = w.session.path.read_text().splitlines()
    header = json.loads(lines[0])
    copy = tmp_path / "vol.jsonl"
    older = [json.dumps({k: v for k, v in json.loads(line).items() if k != "seconds"}) for line in lines[1:]]
    copy.write_text("\n".join([json.dumps({**header, "version": 2})] + older) + "\n")  # as version 2 wrote
    with pytest.raises(SessionError, match="volunteer event in a file of format version 2"):
        sessions.read_session(copy)
    i = next(i for i, line in enumerate(lines) if '"volunteer"' in line)
    bad = json.loads(lines[i])
    bad["query"] += 1
    copy.write_text("\n".join(lines[:i] + [json.dumps(bad)] + lines[i + 1 :]) + "\n")
    with pytest.raises(SessionError, match=f"line {i + 1}: volunteered rating while query {bad['query']}"):
        sessions.read_session(copy)
