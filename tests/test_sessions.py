"""Rating session files (sarl_lib.sessions): format round trip, refusals, nothing ever rewritten."""
from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap

import pytest

from sarl_lib.rating import sessions
from sarl_lib.rating.sessions import (DamagedSessionError, ForeignFileError, RateEvent, RatingScale, ReplayMismatchError,
                               Session, SessionError, UndoEvent)


def _cfg(protocol="viapoint_single", n_updates=2, seed=3):
    return sessions.manual_config(protocol, seed=seed, n_updates=n_updates)


def _q(i, rollout=None, segment=None, iteration=0):
    return {"query": i, "rollout": i if rollout is None else rollout, "segment": segment, "iteration": iteration}


@pytest.fixture
def recorded(tmp_path):
    """A closed session file with 3 ratings, one undo, and one more rating (3 in effect)."""
    path = tmp_path / "alice.jsonl"
    with Session.create(path, _cfg(), protocol="viapoint_single") as s:
        s.log_rating(_q(0), 4.5)
        s.log_rating(_q(1), 7.0)
        s.log_rating(_q(2), 1.2)
        s.log_undo()
        s.log_rating(_q(2), 2.5)
    return path


# -- protocols --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name, task, reward, variance, tol", [
    ("viapoint_single", "viapoint", "single", False, 1e-1),
    ("viapoint_multi", "viapoint", "multi", False, 1e-1),
    ("advancedx_single", "viapoint_viaplane", "single", False, 1e-1),
    ("advancedx_multi", "viapoint_viaplane", "multi", False, 3e-2),
    ("advancedx_var_single", "viapoint_viaplane", "single", True, 1e-1),
    ("advancedx_var_multi", "viapoint_viaplane", "multi", True, 5e-2),
])
def test_manual_protocols_follow_the_original_manual_variants(name, task, reward, variance, tol):
    cfg = sessions.manual_config(name, seed=7)
    assert (cfg.task.task, cfg.reward, cfg.variance_features, cfg.tol, cfg.seed) == (task, reward, variance, tol, 7)
    assert cfg.pibb.n_updates == 49 and cfg.n_initial == 8
    assert sessions.manual_config(name, n_updates=3).pibb.n_updates == 3


def test_unknown_protocol_is_named():
    with pytest.raises(ValueError, match="'viapoint_double'"):
        sessions.manual_config("viapoint_double")


# -- round trip ---------------------------------------------------------------------------------------------
def test_round_trip_header_events_and_effective_ratings(recorded):
    lines = recorded.read_text().splitlines()
    header = json.loads(lines[0])
    assert header["format"] == sessions.FORMAT == "sarl-rating-session"
    assert header["version"] == sessions.VERSION == 1
    assert header["config"] == _cfg().to_dict() and header["seed"] == 3
    assert header["session"] == "alice" and header["protocol"] == "viapoint_single"
    assert header["scale"] == {"low": 0.0, "high": 10.0, "step": 0.1}
    assert [json.loads(line)["event"] for line in lines[1:]] == ["rate", "rate", "rate", "undo", "rate"]
    assert json.loads(lines[4]) | {"time": None} == {"n": 4, "event": "undo", "undoes": 3, "query": 2,
                                                     "reason": "expert", "time": None}

    contents = sessions.read_session(recorded)
    assert contents.header.learner_config() == _cfg()
    assert [e.rating for e in contents.effective] == [4.5, 7.0, 2.5]
    assert [e.n for e in contents.effective] == [1, 2, 5]
    assert contents.size == recorded.stat().st_size and contents.damaged_tail is None
    s = Session.open(recorded, readonly=True)
    assert s.ratings == [4.5, 7.0, 2.5] and s.readonly


def test_each_rating_is_on_disk_when_log_rating_returns(tmp_path):
    path = tmp_path / "s.jsonl"
    s = Session.create(path, _cfg())
    for i, r in enumerate([1.0, 2.0, 3.0]):
        s.log_rating(_q(i), r)
        # another reader (a fresh open of the file) sees it at once
        assert sessions.read_session(path).effective[-1].rating == r
    s.close()


def test_effective_ratings_is_a_stack():
    rate = lambda n, q, r: RateEvent(n, q, q, None, 0, r, "t")  # noqa: E731
    undo = lambda n, m, q: UndoEvent(n, m, q, "expert", "t")  # noqa: E731
    events = [rate(1, 0, 1.0), rate(2, 1, 2.0), undo(3, 2, 1), undo(4, 1, 0), rate(5, 0, 5.0), rate(6, 1, 6.0)]
    assert [e.rating for e in sessions.effective_ratings(events)] == [5.0, 6.0]


def test_resume_appends_after_the_existing_lines(recorded):
    before = recorded.read_bytes()
    with Session.open(recorded) as s:
        assert len(s.effective) == 3
        s.log_rating(_q(3), 9.9)
    after = recorded.read_bytes()
    assert after.startswith(before) and after.count(b"\n") == before.count(b"\n") + 1


# -- refusals when logging ----------------------------------------------------------------------------------
@pytest.mark.parametrize("bad, needle", [
    (float("nan"), "nan"), (float("inf"), "inf"), (-0.1, "-0.1"), (10.5, "10.5"), ("7", "'7'"), (True, "True"),
    (None, "None"),
])
def test_bad_ratings_are_refused_and_nothing_is_written(tmp_path, bad, needle):
    path = tmp_path / "s.jsonl"
    s = Session.create(path, _cfg())
    before = path.read_bytes()
    with pytest.raises(SessionError, match=needle.replace("(", r"\(")):
        s.log_rating(_q(0), bad)
    assert path.read_bytes() == before and s.events == []
    s.close()


def test_rating_for_a_query_that_is_not_pending_is_refused(tmp_path):
    path = tmp_path / "s.jsonl"
    s = Session.create(path, _cfg())
    s.log_rating(_q(0), 5.0)
    before = path.read_bytes()
    for wrong in (0, 2):
        with pytest.raises(SessionError, match=f"query {wrong}.*pending query is 1"):
            s.log_rating(_q(wrong), 5.0)
    assert path.read_bytes() == before
    s.close()


def test_undo_with_nothing_in_effect_is_refused(tmp_path):
    s = Session.create(tmp_path / "s.jsonl", _cfg())
    with pytest.raises(SessionError, match="nothing to undo"):
        s.log_undo()
    s.close()


def test_create_never_overwrites(recorded):
    before = recorded.read_bytes()
    with pytest.raises(SessionError, match="already exists"):
        Session.create(recorded, _cfg())
    assert recorded.read_bytes() == before


@pytest.mark.parametrize("name", ["", "../x", ".hidden", "a b", "x.jsonl", "a/b"])
def test_bad_session_names_are_refused(tmp_path, name):
    with pytest.raises(SessionError, match="invalid session name"):
        sessions.session_path(name, tmp_path)


def test_session_path_defaults_to_the_repository_ratings_folder():
    from sarl_lib import paths

    assert sessions.session_path("bob") == paths.RATINGS / "bob.jsonl"


def test_a_second_process_cannot_write_to_an_open_session(recorded):
    s = Session.open(recorded)
    code = textwrap.dedent(f"""
        from sarl_lib.rating import sessions
        try:
            sessions.Session.open({str(recorded)!r})
        except sessions.SessionError as exc:
            print("REFUSED", exc)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120).stdout
    s.close()
    assert out.startswith("REFUSED") and "open for rating in another process" in out


def test_reopening_in_the_same_process_supersedes_the_older_object(recorded):
    old = Session.open(recorded)
    new = Session.open(recorded)
    before = recorded.read_bytes()
    with pytest.raises(SessionError, match="reopened elsewhere"):
        old.log_rating(_q(3), 1.0)
    assert recorded.read_bytes() == before
    new.log_rating(_q(3), 1.0)
    new.close()


def test_a_file_changed_behind_the_session_is_not_appended_to(recorded):
    s = Session.open(recorded)
    with recorded.open("ab") as f:
        f.write(b'{"n": 6, "event": "undo", "undoes": 5, "query": 2, "reason": "x", "time": "t"}\n')
    before = recorded.read_bytes()
    with pytest.raises(SessionError, match="changed on disk"):
        s.log_rating(_q(3), 1.0)
    assert recorded.read_bytes() == before
    s.close()


# -- damaged and foreign files ------------------------------------------------------------------------------
def test_truncated_last_line_is_reported_and_appending_refused_until_repaired(recorded):
    data = recorded.read_bytes()
    cut = data[:-20]  # a write cut short: the last line lost its end and its newline
    recorded.write_bytes(cut)
    n_lines = cut.count(b"\n") + 1
    with pytest.raises(DamagedSessionError, match=f"line {n_lines} \\(the last line\\) is damaged") as info:
        Session.open(recorded)
    assert info.value.trailing and info.value.line_no == n_lines
    assert "repair_tail" in str(info.value)
    assert recorded.read_bytes() == cut  # nothing changed

    ro = Session.open(recorded, readonly=True)  # readable, with the damage shown
    assert ro.damaged_tail[0] == n_lines and len(ro.effective) == 2
    with pytest.raises(SessionError, match="read-only"):
        ro.log_rating(_q(2), 1.0)
    with pytest.raises(DamagedSessionError):
        sessions.session_results(recorded)
    assert recorded.read_bytes() == cut

    side = sessions.repair_tail(recorded)  # the user's decision: the damaged bytes go to a side file
    intact = cut[:cut.rindex(b"\n") + 1]
    assert side.read_bytes() == cut[len(intact):]
    assert recorded.read_bytes() == intact
    with Session.open(recorded) as s:
        assert [e.rating for e in s.effective] == [4.5, 7.0]
        s.log_rating(_q(2), 3.3)


def test_invalid_json_on_the_complete_last_line_is_a_damaged_tail(recorded):
    data = recorded.read_bytes() + b'{"n": 6, "event": "rate", "query": 3, "rating": 5.\n'
    recorded.write_bytes(data)
    with pytest.raises(DamagedSessionError, match="not valid JSON|is damaged") as info:
        Session.open(recorded)
    assert info.value.trailing
    assert recorded.read_bytes() == data


def test_invalid_json_inside_the_log_is_refused_and_not_repairable(recorded):
    lines = recorded.read_bytes().split(b"\n")
    lines[2] = lines[2][:15]
    data = b"\n".join(lines)
    recorded.write_bytes(data)
    with pytest.raises(DamagedSessionError, match="line 3 is not valid JSON") as info:
        Session.open(recorded)
    assert not info.value.trailing
    with pytest.raises(DamagedSessionError):
        sessions.repair_tail(recorded)
    assert recorded.read_bytes() == data


def _rewrite(path, line_index, change):
    lines = path.read_text().splitlines()
    obj = json.loads(lines[line_index])
    change(obj)
    lines[line_index] = json.dumps(obj)
    path.write_text("\n".join(lines) + "\n")
    return path.read_bytes()


@pytest.mark.parametrize("change, error, needle", [
    (lambda h: h.update(format="something-else"), ForeignFileError, "format='something-else'"),
    (lambda h: h.update(version=2), SessionError, "format version 2"),
    (lambda h: h["config"].update(reward="bayesian"), SessionError, "config fails validation.*'bayesian'"),
    (lambda h: h["config"].update(colour="red"), SessionError, "config fails validation.*colour"),
    (lambda h: h["config"].pop("tol"), SessionError, "config fails validation.*tol"),
    (lambda h: h["config"].update(reward="true"), SessionError, "asks no queries"),
    (lambda h: h.update(seed=4), SessionError, "seed 4 does not match"),
    (lambda h: h.update(protocol="mystery"), SessionError, "unknown protocol 'mystery'"),
    (lambda h: h.pop("scale"), SessionError, "missing key.*scale"),
    (lambda h: h.update(extra=1), SessionError, "unknown key.*extra"),
    (lambda h: h.update(scale={"low": 5, "high": 1, "step": 0.1}), SessionError, "low < high"),
])
def test_bad_headers_are_refused_naming_the_problem(recorded, change, error, needle):
    data = _rewrite(recorded, 0, change)
    with pytest.raises(error, match=needle):
        Session.open(recorded)
    assert recorded.read_bytes() == data


@pytest.mark.parametrize("line, change, needle", [
    (1, lambda e: e.update(rating=11.0), "line 2: rating 11.0 is outside the scale"),
    (1, lambda e: e.update(rating=None), "line 2: a rating must be a number"),
    (2, lambda e: e.update(n=7), "line 3: event number n=7, expected 2"),
    (2, lambda e: e.update(query=5), "line 3: rating for query 5"),
    (2, lambda e: e.update(event="edit"), "line 3: unknown event 'edit'"),
    (2, lambda e: e.pop("rollout"), "line 3 .*missing key.*rollout"),
    (2, lambda e: e.update(segment=4), "line 3: segment must be null or 0..3"),
    (4, lambda e: e.update(undoes=1), "line 5: undo of event 1"),
])
def test_bad_events_are_refused_naming_line_and_value(recorded, line, change, needle):
    data = _rewrite(recorded, line, change)
    with pytest.raises(SessionError, match=needle):
        Session.open(recorded)
    assert recorded.read_bytes() == data


def test_nan_written_into_the_file_is_refused(recorded):
    text = recorded.read_text().replace('"rating": 7.0', '"rating": NaN')
    recorded.write_text(text)
    with pytest.raises(DamagedSessionError, match="line 3 is not valid JSON.*NaN"):
        Session.open(recorded)


@pytest.mark.parametrize("content, needle", [
    (b"", "empty"),
    (b"time,x,y\n0,0.0,0.5\n", "line 1 is not a JSON header"),
    (json.dumps({"cells": [], "nbformat": 4}).encode() + b"\n", "format=None"),
    (b"[1, 2, 3]\n", "format='list'"),
    (b'{"format": "sarl-rating-session", "vers', "header line is cut short"),
])
def test_foreign_files_are_refused(tmp_path, content, needle):
    path = tmp_path / "foreign.jsonl"
    path.write_bytes(content)
    with pytest.raises(ForeignFileError, match=needle):
        Session.open(path)
    assert path.read_bytes() == content


def test_missing_session_is_named(tmp_path):
    with pytest.raises(SessionError, match="no rating session at .*nobody.jsonl"):
        Session.open(tmp_path / "nobody.jsonl")


# -- replay -------------------------------------------------------------------------------------------------
def _record_with_learner(path, ratings, protocol="viapoint_single"):
    """Rate the first len(ratings) queries of a real learner and log them; returns the learner."""
    from sarl_lib.learner import Learner

    cfg = _cfg(protocol)
    learner = Learner(cfg)
    with Session.create(path, cfg, protocol=protocol) as s:
        for r in ratings:
            q = learner.ask()
            s.log_rating(q.describe(), r)
            learner.tell(r, query_index=q.index)
    return learner


def test_replay_resumes_at_the_pending_query(tmp_path):
    path = tmp_path / "s.jsonl"
    live = _record_with_learner(path, [3.0, 6.0, 1.5], protocol="viapoint_multi")
    with Session.open(path) as s:
        learner = sessions.replay(s)
    assert learner.ask().describe() == live.ask().describe()
    assert learner.ask().index == 3 and learner.ask().segment == 3  # multi: rollout 0 segments 1..4 first
    assert (learner.ask().traj == live.ask().traj).all()


def test_replay_detects_a_log_that_does_not_match_the_learner(tmp_path):
    path = tmp_path / "s.jsonl"
    _record_with_learner(path, [3.0, 6.0])
    _rewrite(path, 2, lambda e: e.update(rollout=5))
    with Session.open(path) as s, pytest.raises(ReplayMismatchError, match="diverged at query 1.*rollout 5"):
        sessions.replay(s)


def test_session_results_refuses_an_unfinished_session(tmp_path):
    path = tmp_path / "s.jsonl"
    _record_with_learner(path, [3.0, 6.0])
    with pytest.raises(sessions.IncompleteSessionError, match="unfinished: it has 2 rating"):
        sessions.session_results(path)


def test_rating_scale_validation():
    with pytest.raises(SessionError, match="step"):
        RatingScale(0, 10, 0)
    assert RatingScale(-1, 9, 0.5).check(-1) == -1.0
    assert math.isclose(RatingScale().check(__import__("numpy").float64(2.5)), 2.5)
