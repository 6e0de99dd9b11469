"""Rating session files (sarl_lib.sessions): format round trip, refusals, nothing ever rewritten."""

from __future__ import annotations

import errno
import json
import math
import os
import signal
import subprocess
import sys
import textwrap

import pytest

from sarl_lib import files, paths
from sarl_lib.learner import Learner
from sarl_lib.rating import catalogue, log, reader, sessions
from sarl_lib.rating.sessions import (
    DamagedSessionError,
    ForeignFileError,
    RateEvent,
    RatingScale,
    ReplayMismatchError,
    Session,
    SessionError,
    UndoEvent,
)


def _cfg(protocol="viapoint_single", n_updates=2, seed=3):
    return sessions.manual_config(protocol, seed=seed, n_updates=n_updates)


def _q(i, rollout=None, segment=None, iteration=0):
    return {
        "query": i,
        "rollout": i if rollout is None else rollout,
        "segment": segment,
        "iteration": iteration,
    }


@pytest.fixture
def recorded(tmp_path):
    """A closed session file with 3 ratings, one undo, and one more rating (3 in effect)."""
    path = tmp_path / "alice.jsonl"
    with Session.create(path, _cfg(), protocol="viapoint_single", rater="alice") as s:
        s.log_rating(_q(0), 4.5)
        s.log_rating(_q(1), 7.0)
        s.log_rating(_q(2), 1.2)
        s.log_undo()
        s.log_rating(_q(2), 2.5)
    return path


# -- protocols --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name, task, reward, variance, tol",
    [
        ("viapoint_single", "viapoint", "single", False, 1e-1),
        ("viapoint_multi", "viapoint", "multi", False, 1e-1),
        ("advancedx_single", "viapoint_viaplane", "single", False, 1e-1),
        ("advancedx_multi", "viapoint_viaplane", "multi", False, 3e-2),
        ("advancedx_var_single", "viapoint_viaplane", "single", True, 1e-1),
        ("advancedx_var_multi", "viapoint_viaplane", "multi", True, 5e-2),
    ],
)
def test_manual_protocols_follow_the_original_manual_variants(name, task, reward, variance, tol):
    cfg = sessions.manual_config(name, seed=7)
    assert (cfg.task.task, cfg.reward, cfg.variance_features, cfg.tol, cfg.seed) == (
        task,
        reward,
        variance,
        tol,
        7,
    )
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
    assert header["version"] == sessions.VERSION == 4 and header["rater"] == "alice"
    assert header["config"] == _cfg().to_dict() and header["seed"] == 3
    assert header["session"] == "alice" and header["protocol"] == "viapoint_single"
    assert header["scale"] == {"low": 0.0, "high": 10.0, "step": 0.1}
    assert [json.loads(line)["event"] for line in lines[1:]] == ["rate", "rate", "rate", "undo", "rate"]
    assert json.loads(lines[4]) | {"time": None} == {
        "n": 4,
        "event": "undo",
        "undoes": 3,
        "query": 2,
        "reason": "expert",
        "time": None,
    }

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
    events = [
        rate(1, 0, 1.0),
        rate(2, 1, 2.0),
        undo(3, 2, 1),
        undo(4, 1, 0),
        rate(5, 0, 5.0),
        rate(6, 1, 6.0),
    ]
    assert [e.rating for e in sessions.effective_ratings(events)] == [5.0, 6.0]


def test_resume_appends_after_the_existing_lines(recorded):
    before = recorded.read_bytes()
    with Session.open(recorded) as s:
        assert len(s.effective) == 3
        s.log_rating(_q(3), 9.9)
    after = recorded.read_bytes()
    assert after.startswith(before) and after.count(b"\n") == before.count(b"\n") + 1


# -- refusals when logging ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "bad, needle",
    [
        (float("nan"), "nan"),
        (float("inf"), "inf"),
        (-0.1, "-0.1"),
        (10.5, "10.5"),
        ("7", "'7'"),
        (True, "True"),
        (None, "None"),
    ],
)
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


@pytest.mark.parametrize(
    "name", ["", "../x", "..", ".hidden", "a b", "x.jsonl", "a/b", "bob\n", "bob\n.jsonl", "a\nb"]
)
def test_bad_session_names_are_refused(tmp_path, name):
    with pytest.raises(SessionError, match="invalid session name"):
        sessions.session_path(name, tmp_path)


def test_session_path_defaults_to_the_repository_ratings_folder():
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
    intact = cut[: cut.rindex(b"\n") + 1]
    assert side.read_bytes() == cut[len(intact) :]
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


@pytest.mark.parametrize(
    "change, error, needle",
    [
        (lambda h: h.update(format="something-else"), ForeignFileError, "format='something-else'"),
        (lambda h: h.update(version=5), SessionError, "format version 5"),
        (lambda h: h.update(version=True), SessionError, "format version True"),
        (lambda h: h.update(session="bob"), SessionError, "file name says session 'alice'.*header.*'bob'"),
        (lambda h: h.update(created=20240101), SessionError, "created must be a string"),
        (lambda h: h.update(rater=7), SessionError, "rater must be a name"),
        (lambda h: h.pop("rater"), SessionError, "missing key.*rater"),
        (
            lambda h: h["config"].update(reward="bayesian"),
            SessionError,
            "config fails validation.*'bayesian'",
        ),
        (lambda h: h["config"].update(colour="red"), SessionError, "config fails validation.*colour"),
        (lambda h: h["config"].pop("tol"), SessionError, "config fails validation.*tol"),
        (lambda h: h["config"].update(reward="true"), SessionError, "asks no queries"),
        (lambda h: h.update(seed=4), SessionError, "seed 4 does not match"),
        (lambda h: h.update(protocol="mystery"), SessionError, "unknown protocol 'mystery'"),
        (lambda h: h.pop("scale"), SessionError, "missing key.*scale"),
        (lambda h: h.update(extra=1), SessionError, "unknown key.*extra"),
        (lambda h: h.update(scale={"low": 5, "high": 1, "step": 0.1}), SessionError, "low < high"),
    ],
)
def test_bad_headers_are_refused_naming_the_problem(recorded, change, error, needle):
    data = _rewrite(recorded, 0, change)
    with pytest.raises(error, match=needle):
        Session.open(recorded)
    assert recorded.read_bytes() == data


@pytest.mark.parametrize(
    "line, change, needle",
    [
        (1, lambda e: e.update(rating=11.0), "line 2: rating 11.0 is outside the scale"),
        (1, lambda e: e.update(rating=None), "line 2: rating must be a number; got None"),
        (2, lambda e: e.update(n=7), "line 3: event number n=7, expected 2"),
        (2, lambda e: e.update(query=5), "line 3: rating for query 5"),
        (2, lambda e: e.update(event="edit"), "line 3: unknown event 'edit'"),
        (2, lambda e: e.pop("rollout"), "line 3 .*missing key.*rollout"),
        (2, lambda e: e.update(segment=4), "line 3: segment must be null or 0..3"),
        (4, lambda e: e.update(undoes=1), "line 5: undo of event 1"),
        (1, lambda e: e.update(n=True), "line 2: n must be an integer; got True"),
        (1, lambda e: e.update(n=1.0), "line 2: n must be an integer; got 1.0"),
        (2, lambda e: e.update(query=1.0), "line 3: query must be an integer; got 1.0"),
        (2, lambda e: e.update(segment=False), "line 3: segment must be null or an integer"),
        (1, lambda e: e.update(time=12), "line 2: time must be a string; got 12"),
        (1, lambda e: e.update(time=None), "line 2: time must be a string; got None"),
        (4, lambda e: e.update(reason=["x"]), "line 5: reason must be a string"),
        (1, lambda e: e.update(rating="7"), "line 2: rating must be a number; got '7'"),
    ],
)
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


@pytest.mark.parametrize(
    "content, needle",
    [
        (b"", "empty"),
        (b"time,x,y\n0,0.0,0.5\n", "line 1 is not a JSON header"),
        (json.dumps({"cells": [], "nbformat": 4}).encode() + b"\n", "format=None"),
        (b"[1, 2, 3]\n", "format='list'"),
        (b'{"format": "sarl-rating-session", "vers', "header line is cut short"),
    ],
)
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


def test_a_version_1_file_without_rater_is_still_read(recorded):
    lines = recorded.read_text().splitlines()
    header = json.loads(lines[0])
    header.pop("rater")
    header["version"] = 1
    events = [{k: v for k, v in json.loads(line).items() if k != "seconds"} for line in lines[1:]]  # v4's
    recorded.write_text("\n".join([json.dumps(header)] + [json.dumps(e) for e in events]) + "\n")
    contents = sessions.read_session(recorded)
    assert contents.header.rater == "" and contents.header.version == 1 and len(contents.effective) == 3


# -- file-system faults: copies, non-regular files, kills during create, full disks --------------------------
def test_a_copied_session_file_is_refused_by_name(recorded):
    copy = recorded.with_name("bob.jsonl")
    copy.write_bytes(recorded.read_bytes())
    with pytest.raises(SessionError, match="bob.jsonl: the file name says session 'bob'.*header.*'alice'"):
        sessions.read_session(copy)
    with pytest.raises(SessionError, match="file name says session 'bob'"):
        Session.open(copy)


def test_a_directory_named_like_a_session_is_refused_by_name(tmp_path):
    (tmp_path / "d.jsonl").mkdir()
    with pytest.raises(SessionError, match="d.jsonl is a directory, not a regular file: refused"):
        sessions.read_session(tmp_path / "d.jsonl")
    with pytest.raises(SessionError, match="is a directory"):
        Session.open(tmp_path / "d.jsonl")


def test_a_fifo_is_refused_without_reading_it(tmp_path):
    fifo = tmp_path / "f.jsonl"
    os.mkfifo(fifo)
    code = textwrap.dedent(f"""
        from sarl_lib.rating import sessions
        for readonly in (True, False):
            try:
                sessions.Session.open({str(fifo)!r}, readonly=readonly)
            except sessions.SessionError as exc:
                print("REFUSED", exc)
    """)
    # in a subprocess with a timeout: reading a FIFO would hang
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120).stdout
    assert out.count("REFUSED") == 2 and "f.jsonl is a FIFO, not a regular file" in out


def test_a_symlink_is_refused_and_its_target_untouched(recorded, tmp_path):
    link = tmp_path / "carol.jsonl"
    link.symlink_to(recorded)
    before = recorded.read_bytes()
    for readonly in (True, False):
        with pytest.raises(SessionError, match="carol.jsonl is a symbolic link, not a regular file: refused"):
            Session.open(link, readonly=readonly)
    with pytest.raises(SessionError, match="symbolic link"):
        Session.create(link, _cfg())
    assert recorded.read_bytes() == before


def test_a_symlink_swapped_in_after_the_check_is_not_followed(recorded, tmp_path, monkeypatch):
    link = tmp_path / "dave.jsonl"
    link.symlink_to(recorded)
    monkeypatch.setattr(reader, "refuse_irregular", lambda path: None)  # as if the swap came after lstat
    with pytest.raises(SessionError, match="dave.jsonl is not a regular file: refused"):
        Session.open(link)


def test_a_kill_during_create_leaves_no_session(tmp_path):
    """SIGKILL while the header is being written (os.link stalls): no session file, the name stays free."""
    code = textwrap.dedent(f"""
        import os, sys, time
        from sarl_lib.rating import sessions
        real_link = os.link
        def slow_link(*a, **k):
            print("WRITTEN", flush=True)
            time.sleep(60)
        os.link = slow_link
        sessions.Session.create({str(tmp_path / "eve.jsonl")!r}, sessions.manual_config("viapoint_single"))
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "WRITTEN"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert not (tmp_path / "eve.jsonl").exists()
    assert [p.name.endswith(".creating") for p in tmp_path.iterdir()] == [True]  # hidden, not a session
    with Session.create(tmp_path / "eve.jsonl", _cfg()) as s:  # the name is free; the stale file is removed
        assert s.name == "eve"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["eve.jsonl"]


def test_a_full_disk_is_reported_as_such_and_the_log_stays_intact(recorded, monkeypatch):
    s = Session.open(recorded)
    before = recorded.read_bytes()
    real_write = log.os.write

    def full(fd, data):  # the kernel writes what fits, then the disk is full
        return real_write(fd, data[:7])

    monkeypatch.setattr(log.os, "write", full)
    with pytest.raises(files.DiskFullError, match="disk full while appending to .*alice.jsonl"):
        s.log_rating(_q(3), 1.0)
    assert recorded.read_bytes() == before and len(s.events) == 5

    def enospc(fd, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(log.os, "write", enospc)
    with pytest.raises(files.DiskFullError, match="disk full"):
        s.log_rating(_q(3), 1.0)
    monkeypatch.setattr(log.os, "write", real_write)
    s.log_rating(_q(3), 1.0)  # space again: the session goes on, no "changed on disk"
    s.close()
    assert [e.rating for e in sessions.read_session(recorded).effective] == [4.5, 7.0, 2.5, 1.0]


# -- which sessions count: finished, once, regular files -----------------------------------------------------
def _fake_finished(path, n=3, rater="", n_updates=2, protocol="viapoint_single"):
    """A session file with ``n`` ratings and a done event (no learner: only the log's own rules)."""
    with Session.create(path, _cfg(protocol, n_updates=n_updates), protocol=protocol, rater=rater) as s:
        for i in range(n):
            s.log_rating(_q(i), float(i))
        s.log_done(n, 0.01, 0.0)
    return path


def test_only_finished_sessions_count_and_unfinished_ones_are_named(tmp_path):
    _fake_finished(tmp_path / "alice.jsonl", rater="Alice")
    _fake_finished(tmp_path / "bob.jsonl", rater="Bob", n_updates=3)
    with Session.create(tmp_path / "carol.jsonl", _cfg(), protocol="viapoint_single", rater="Carol") as s:
        s.log_rating(_q(0), 1.0)
    _fake_finished(tmp_path / "dan.jsonl", protocol="viapoint_multi")
    found, notes = catalogue.finished_sessions("viapoint_single", _cfg(seed=0), tmp_path)
    assert [(e.path.name, e.rater) for e in found] == [("alice.jsonl", "Alice")]
    assert notes == [
        "bob.jsonl (rater Bob): not used, recorded with other settings than this run: "
        "pibb.n_updates 3 (this run: 2)",
        "carol.jsonl (rater Carol): not used, unfinished (1 rating(s) so far)",
    ]
    assert [p.name for p in catalogue.finished_paths(tmp_path)] == ["alice.jsonl", "bob.jsonl", "dan.jsonl"]


def test_a_copy_with_an_edited_name_is_counted_once_naming_both(tmp_path):
    _fake_finished(tmp_path / "alice.jsonl")
    lines = (tmp_path / "alice.jsonl").read_text().splitlines()
    header = json.loads(lines[0])
    header["session"] = "bob"
    (tmp_path / "bob.jsonl").write_text("\n".join([json.dumps(header)] + lines[1:]) + "\n")
    found, notes = catalogue.finished_sessions("viapoint_single", None, tmp_path)
    assert [e.path.name for e in found] == ["alice.jsonl"]
    assert len(notes) == 1 and notes[0].startswith("bob.jsonl") and "same session as alice.jsonl" in notes[0]
    assert [p.name for p in catalogue.finished_paths(tmp_path)] == ["alice.jsonl"]


def test_a_finished_session_whose_name_ends_in_a_newline_is_refused_by_name(tmp_path):
    """``bob\\n.jsonl`` (header session ``bob\\n``) is never counted, so ``make reproduce`` never lists it."""
    _fake_finished(tmp_path / "bob.jsonl")
    lines = (tmp_path / "bob.jsonl").read_text().splitlines()
    header = json.loads(lines[0])
    header["session"] = "bob\n"
    (tmp_path / "bob\n.jsonl").write_text("\n".join([json.dumps(header)] + lines[1:]) + "\n")
    (tmp_path / "bob.jsonl").unlink()
    with pytest.raises(SessionError, match=r"line 1 \(header\): invalid session name 'bob\\n'"):
        sessions.read_session(tmp_path / "bob\n.jsonl")
    assert catalogue.finished_paths(tmp_path) == []
    found, notes = catalogue.finished_sessions("viapoint_single", None, tmp_path)
    assert found == [] and len(notes) == 1 and "invalid session name 'bob\\n'" in notes[0]
    listed = subprocess.run(
        [sys.executable, "-m", "sarl_lib.rating.catalogue", str(tmp_path)], capture_output=True, text=True
    )
    assert listed.returncode == 0 and listed.stdout == ""


def test_entries_that_are_not_regular_files_are_refused_by_name(tmp_path):
    target = _fake_finished(tmp_path / "real" / "alice.jsonl")
    (tmp_path / "alice.jsonl").symlink_to(target)
    (tmp_path / "dir.jsonl").mkdir()
    os.mkfifo(tmp_path / "fifo.jsonl")
    found, notes = catalogue.finished_sessions("viapoint_single", None, tmp_path)
    assert found == []
    assert [n.split(":")[0] for n in notes] == ["alice.jsonl", "dir.jsonl", "fifo.jsonl"]
    assert "symbolic link" in notes[0] and "directory" in notes[1] and "FIFO" in notes[2]


def test_publish_moves_a_finished_draft_into_ratings_and_never_overwrites(tmp_path):
    draft = _fake_finished(tmp_path / "drafts" / "alice.jsonl")
    s = Session.open(draft)
    moved = catalogue.publish(draft, tmp_path)
    assert moved == tmp_path / "alice.jsonl" and not draft.exists()
    assert [e.path for e in catalogue.finished_sessions("viapoint_single", None, tmp_path)[0]] == [moved]
    s.close()
    _fake_finished(tmp_path / "drafts" / "alice.jsonl")
    with pytest.raises(SessionError, match="exists already"):
        catalogue.publish(tmp_path / "drafts" / "alice.jsonl", tmp_path)
    assert (tmp_path / "drafts" / "alice.jsonl").exists()


def test_make_reproduce_depends_on_the_finished_sessions_only(tmp_path):
    _fake_finished(tmp_path / "alice.jsonl")
    with Session.create(tmp_path / "bob.jsonl", _cfg(), protocol="viapoint_single") as s:  # unfinished
        s.log_rating(_q(0), 1.0)
    out = subprocess.run(
        [sys.executable, "-m", "sarl_lib.rating.catalogue", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    ).stdout
    assert [line.rsplit("/", 1)[-1] for line in out.split()] == ["alice.jsonl"]
