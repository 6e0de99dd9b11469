"""Session format version 4: compare events, the seconds of every answer, older files unchanged."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from sarl_lib.learner import Learner
from sarl_lib.rating import compare, launch, sessions
from sarl_lib.rating.sessions import CompareEvent, RateEvent, Session, SessionError
from sarl_lib.report import chapter6
from sarl_lib.runs import chapter9
from sarl_lib.runs.chapter6 import LABEL


def _cfg(feedback="comparisons", n_updates=1, seed=3):
    cfg = sessions.manual_config("viapoint_single", seed=seed, n_updates=n_updates)
    return dataclasses.replace(cfg, feedback=feedback)


def _q(i, rollout=None, segment=None, iteration=0, other=None):
    q = {"query": i, "rollout": i if rollout is None else rollout, "segment": segment, "iteration": iteration}
    if other is not None:
        q |= {"kind": "comparison", "other": other}
    return q


def _lines(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def _record(path, answers, cfg=None):
    """Answer the first len(answers) queries of a real learner, logging each (with seconds 1, 2, ...) first;
    a None answer is an undo of the last one. Returns the live learner."""
    cfg = cfg or _cfg()
    learner = Learner(cfg)
    with Session.create(path, cfg) as s:
        for k, answer in enumerate(answers):
            if answer is None:
                s.log_undo()
                learner = Learner.replay(cfg, s.ratings)
                continue
            q = learner.ask()
            if q.kind == "comparison":
                s.log_comparison(q.describe(), answer, seconds=float(k + 1))
            else:
                s.log_rating(q.describe(), answer, seconds=float(k + 1))
            learner.tell(answer, query_index=q.index)
    return learner


def test_comparisons_are_logged_undone_and_replayed_bit_for_bit(tmp_path):
    path = tmp_path / "pairs.jsonl"
    live = _record(path, ["a", "b", None, "tie", "b"])
    events = _lines(path)
    assert events[0]["version"] == sessions.VERSION == 4
    assert [e["event"] for e in events[1:]] == ["compare", "compare", "undo", "compare", "compare"]
    first = events[1] | {"time": None}
    assert first == {
        "n": 1,
        "event": "compare",
        "query": 0,
        "rollout": 0,
        "other": 1,
        "segment": None,
        "iteration": 0,
        "answer": "a",
        "seconds": 1.0,
        "time": None,
    }
    with Session.open(path, readonly=True) as s:
        assert s.ratings == ["a", "tie", "b"]
        assert all(isinstance(e, CompareEvent) for e in s.effective)
        assert [e.seconds for e in s.effective] == [1.0, 4.0, 5.0]  # the undone answer's 2 s do not count
        headless = sessions.replay(s)
    assert headless.ask().describe() == live.ask().describe()
    np.testing.assert_array_equal(headless.theta, live.theta)
    np.testing.assert_array_equal(headless.ask().traj, live.ask().traj)


def test_a_rating_session_times_its_ratings_and_replays_unchanged(tmp_path):
    path = tmp_path / "timed.jsonl"
    live = _record(path, [3.0, 6.5, 1.0], cfg=_cfg("ratings"))
    rates = [e for e in _lines(path)[1:] if e["event"] == "rate"]
    assert [e["seconds"] for e in rates] == [1.0, 2.0, 3.0]
    with Session.open(path, readonly=True) as s:
        assert s.ratings == [3.0, 6.5, 1.0] and all(isinstance(e, RateEvent) for e in s.effective)
        assert sessions.replay(s).ask().describe() == live.ask().describe()


def _as_version_3(path):
    """Rewrite a v4 ratings-only file as format version 3 wrote it (no seconds)."""
    lines = _lines(path)
    lines[0]["version"] = 3
    for e in lines[1:]:
        e.pop("seconds", None)
    path.write_text("".join(json.dumps(e) + "\n" for e in lines))
    return path.read_bytes()


def test_a_version_3_session_opens_replays_and_keeps_its_format_when_resumed(tmp_path):
    path = tmp_path / "old.jsonl"
    live = _record(path, [3.0, 6.5], cfg=_cfg("ratings"))
    old = _as_version_3(path)
    with Session.open(path) as s:
        assert s.header.version == 3 and not s.timed and [e.seconds for e in s.effective] == [None, None]
        learner = sessions.replay(s)
        assert learner.ask().describe() == live.ask().describe()
        q = learner.ask()
        s.log_rating(q.describe(), 4.0, seconds=2.5)
        with pytest.raises(SessionError, match="format version 3, which has no comparisons"):
            s.log_comparison(_q(3, rollout=0, other=1), "a")
    added = _lines(path)[-1]
    assert path.read_bytes().startswith(old) and "seconds" not in added and added["rating"] == 4.0
    assert compare.session_seconds(path).rows() == []


@pytest.mark.parametrize(
    "call, needle",
    [
        (lambda s: s.log_comparison(_q(0, rollout=0, other=1), "c"), "answer must be one of 'a', 'b', 'tie'"),
        (lambda s: s.log_comparison(_q(0, rollout=0, other=1), 1.0), "got 1.0"),
        (lambda s: s.log_comparison(_q(1, rollout=0, other=1), "a"), "answers query 1.*pending query is 0"),
        (lambda s: s.log_comparison(_q(0), "a"), "query 0 asks for a rating, not a comparison"),
        (lambda s: s.log_rating(_q(0, rollout=0, other=1), 5.0), "asks for a comparison, not a rating"),
        (lambda s: s.log_comparison(_q(0, rollout=2, other=2), "a"), "rollout 2 with itself"),
        (lambda s: s.log_comparison(_q(0, rollout=0, other=1), "a", seconds=-1), "seconds must be .* >= 0"),
        (lambda s: s.log_rating(_q(0), 5.0, seconds=float("nan")), "seconds must be a finite"),
        (lambda s: s.log_rating(_q(0), 5.0, seconds="3"), "seconds must be a number or null"),
    ],
)
def test_bad_answers_are_refused_by_name_and_nothing_is_logged(tmp_path, call, needle):
    path = tmp_path / "s.jsonl"
    with Session.create(path, _cfg()) as s:
        before = path.read_bytes()
        with pytest.raises(SessionError, match=needle):
            call(s)
        assert path.read_bytes() == before and s.events == []


def _rewrite(path, index, change):
    lines = _lines(path)
    change(lines[index])
    path.write_text("".join(json.dumps(e) + "\n" for e in lines))
    return path.read_bytes()


@pytest.mark.parametrize(
    "change, needle",
    [
        (lambda e: e.update(other=e["rollout"]), "line 2: a comparison of rollout 0 with itself"),
        (lambda e: e.update(answer="A"), "line 2: answer must be one of"),
        (lambda e: e.update(seconds="1"), "line 2: seconds must be null or a number"),
        (lambda e: e.update(seconds=-2.0), "line 2: seconds must be a finite number >= 0"),
        (lambda e: e.pop("seconds"), "line 2 .*missing key.*seconds"),
        (lambda e: e.update(other=-1), "line 2: other must be an integer >= 0"),
    ],
)
def test_hand_edited_comparisons_are_refused_naming_line_and_value(tmp_path, change, needle):
    path = tmp_path / "pairs.jsonl"
    _record(path, ["a", "b"])
    data = _rewrite(path, 1, change)
    with pytest.raises(SessionError, match=needle):
        Session.open(path)
    assert path.read_bytes() == data


def test_a_compare_event_in_an_older_or_a_ratings_only_file_is_refused_naming_the_version(tmp_path):
    path = tmp_path / "pairs.jsonl"
    _record(path, ["a"])
    _rewrite(path, 0, lambda h: h.update(version=3))
    with pytest.raises(SessionError, match="compare event in a file of format version 3"):
        Session.open(path)
    _rewrite(path, 0, lambda h: (h.update(version=4), h["config"].update(feedback="ratings")))
    with pytest.raises(SessionError, match="line 2: a compare event in a session whose config asks ratings"):
        Session.open(path)


def _timed_finished(path, rating_seconds, comparison_seconds=(), done=True):
    """A mixed session file (no learner: the log's own rules) with the given seconds per answer."""
    with Session.create(path, _cfg("mixed")) as s:
        i = 0
        for sec in rating_seconds:
            s.log_rating(_q(i), 5.0, seconds=sec)
            i += 1
        for sec in comparison_seconds:
            s.log_comparison(_q(i, rollout=0, other=1), "tie", seconds=sec)
            i += 1
        if done:
            s.log_done(i, 0.01, 0.0)
    return path


def test_seconds_per_session_and_kind_median_and_quartiles_by_hand(tmp_path):
    path = _timed_finished(tmp_path / "t.jsonl", [4.0, 1.0, 3.0, 2.0], [10.0])
    got = compare.session_seconds(path)
    assert got.finished and got.session == "t"
    # sorted 1, 2, 3, 4: median (2 + 3) / 2; linear quartiles at positions 0.75 and 2.25
    assert got.rows() == [
        {"session": "t", "kind": "rating", "n": 4, "median": 2.5, "q25": 1.75, "q75": 3.25},
        {"session": "t", "kind": "comparison", "n": 1, "median": 10.0, "q25": 10.0, "q75": 10.0},
    ]


def test_query_costs_use_the_recorded_medians_and_say_which(tmp_path):
    params = {"assumed_cost": [4.0, 6.0]}
    empty = chapter9.query_costs(params, tmp_path)
    assert empty == chapter9.query_costs(params, tmp_path / "none") == chapter9.query_costs(params)
    assert (empty.rating, empty.comparison, empty.assumed) == (4.0, 6.0, True)
    _timed_finished(tmp_path / "a.jsonl", [1.0, 9.0, 2.0])
    _timed_finished(tmp_path / "b.jsonl", [3.0, 3.0])
    _timed_finished(tmp_path / "c.jsonl", [100.0, 100.0, 100.0], [7.0], done=False)  # unfinished: not used
    got = chapter9.query_costs(params, tmp_path)
    # pooled 1, 2, 3, 3, 9: median 3; no finished session timed a comparison: the assumption stays
    assert (got.rating, got.comparison, got.assumed) == (3.0, 6.0, True)
    assert "rating: measured, median of 5 timed answers in 2 finished session(s)" in got.source
    assert "comparison: assumption" in got.source
    _timed_finished(tmp_path / "d.jsonl", [], [8.0, 12.0])
    both = chapter9.query_costs(params, tmp_path)
    assert (both.rating, both.comparison, both.assumed) == (3.0, 10.0, False)


def test_the_window_logs_the_seconds_from_the_query_drawn_to_the_answer(tmp_path):
    """A fake clock: the seconds are the clock's advance since the query was drawn; an undo and a reopened
    window restart it (the time the session was closed never counts); a click the double-click guard ignored
    does not restart it."""
    now = [100.0]
    open_window = dict(n_updates=1, ratings_dir=tmp_path, results_folder=tmp_path / "r", clock=lambda: now[0])
    w = launch.open_rating("s", "viapoint_single", double_click_guard=0.4, **open_window)
    now[0] += 3.5
    w.slider.value = 5.0
    w.rate_button.click()  # drawn at 100, answered at 103.5; the next query is drawn at 103.5 (fake clock)
    now[0] += 0.1
    w.slider.value = 6.0
    w.rate_button.click()  # within the guard: ignored
    now[0] += 0.15
    w.rate_button.click()  # 0.25 s after the query was drawn
    now[0] += 7.0
    w.undo_button.click()  # query 1 drawn again at 110.75
    now[0] += 2.25
    w.slider.value = 6.5
    w.rate_button.click()
    w.session.close()
    now[0] = 5000.0  # the session was closed for more than an hour
    again = launch.open_rating("s", "viapoint_single", double_click_guard=0.0, **open_window)
    now[0] += 1.0
    again.slider.value = 7.0
    again.rate_button.click()
    rates = [e for e in _lines(again.session.path)[1:] if e["event"] == "rate"]
    assert [(e["rating"], e["seconds"]) for e in rates] == [(5.0, 3.5), (6.0, 0.25), (6.5, 2.25), (7.0, 1.0)]
    assert [e.seconds for e in again.session.effective] == [3.5, 2.25, 1.0]


def test_the_report_table_shows_the_seconds_per_session_and_kind(tmp_path):
    path = _timed_finished(tmp_path / "t.jsonl", [4.0, 1.0, 3.0, 2.0], [10.0])
    run = type("Run", (), {"sessions": {"single": [path]}})()
    table = chapter6.seconds_table(run)
    assert list(table.index) == [(LABEL["single"], "t", "rating"), (LABEL["single"], "t", "comparison")]
    assert list(table["median [s]"]) == [2.5, 10.0] and list(table["answers"]) == [4, 1]
    assert chapter6.seconds_table(type("Run", (), {"sessions": {}})()) is None
