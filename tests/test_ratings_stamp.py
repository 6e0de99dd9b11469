"""The stamp of ``ratings/``: every file by name, hash and status; rewritten only when one changes.

:mod:`sarl_lib.runs.ratings_stamp` names every file not used and why (one terminal line each, a list on the
index page, the file name shown as text); ``tests/test_faults.py`` reruns ``make reproduce`` after a
session changed.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from conftest import HOSTILE
from test_hostile_sessions import Parsed

from sarl_lib.rating import sessions
from sarl_lib.report import index
from sarl_lib.runs import ratings_stamp


def _finished(path: Path, protocol: str = "viapoint_single") -> Path:
    cfg = sessions.manual_config(protocol, seed=3, n_updates=2)
    with sessions.Session.create(path, cfg, protocol=protocol, rater="Alice") as s:
        s.log_rating({"query": 0, "rollout": 0, "segment": None, "iteration": 0}, 1.0)
        s.log_done(1, 0.01, 0.0)
    return path


def test_the_stamp_lists_every_file_with_its_hash_status_and_reason(tmp_path):
    ratings = tmp_path / "ratings"
    _finished(ratings / "alice.jsonl")
    (ratings / "x.jsonl").write_text(json.dumps({"format": HOSTILE["bytes"]}) + "\n")
    (ratings / f"{HOSTILE['name']}.jsonl").write_text("junk\n")
    (ratings / "dir.jsonl").mkdir()
    os.mkfifo(ratings / "fifo.jsonl")  # refused without being read (no hang)
    (ratings / "\x1b[31mred.jsonl").write_text("")
    made = ratings_stamp.stamp(ratings)
    by_file = {e["file"]: e for e in made["sessions"]}
    assert made["sessions"] == sorted(made["sessions"], key=lambda e: e["file"])
    assert by_file["alice.jsonl"]["status"] == "finished" and by_file["alice.jsonl"]["reason"] is None
    assert len(by_file["alice.jsonl"]["sha256"]) == 64
    assert by_file["x.jsonl"]["status"] == "refused" and HOSTILE["bytes"] in by_file["x.jsonl"]["reason"]
    assert by_file["dir.jsonl"]["sha256"] is None and "a directory" in by_file["dir.jsonl"]["reason"]
    assert by_file["fifo.jsonl"]["sha256"] is None and "a FIFO" in by_file["fifo.jsonl"]["reason"]
    lines = ratings_stamp.lines(made)
    assert len(lines) == 5 and all(" is not used: " in line for line in lines)
    assert any(line.startswith(f"{made['folder']}/{HOSTILE['name']}.jsonl is not used: ") for line in lines)
    assert all("\x1b" not in line for line in lines) and any("\\x1b[31mred.jsonl" in line for line in lines)


def test_the_stamp_is_rewritten_only_when_a_file_changes(tmp_path):
    ratings, out = tmp_path / "ratings", tmp_path / "report" / "logs" / "ratings.json"
    alice = _finished(ratings / "alice.jsonl")
    assert ratings_stamp.write(out, ratings)[1]
    before = out.stat().st_mtime_ns
    assert not ratings_stamp.write(out, ratings)[1] and out.stat().st_mtime_ns == before
    kept = alice.read_bytes()
    alice.write_bytes(kept + b'{"event": "ra')  # damaged: refused, still named
    made, written = ratings_stamp.write(out, ratings)
    assert written and made["sessions"][0]["status"] == "refused"
    alice.unlink()
    made, written = ratings_stamp.write(out, ratings)
    assert written and made["sessions"] == []
    alice.write_bytes(kept)
    assert ratings_stamp.write(out, ratings)[0]["sessions"][0]["status"] == "finished"


def test_the_index_lists_the_sessions_not_used_as_text(tmp_path):
    ratings, report = tmp_path / "ratings", tmp_path / "report"
    _finished(ratings / "alice.jsonl")
    (ratings / f"{HOSTILE['name']}.jsonl").write_text(HOSTILE["bytes"] + "\n")
    ratings_stamp.write(report / "logs" / ratings_stamp.NAME, ratings)
    html = str(index.render_sessions(report))
    parsed = Parsed(html)
    assert {t for t, _ in parsed.tags} <= {"h3", "p", "code", "table", "thead", "tbody", "tr", "th", "td"}
    assert f"{HOSTILE['name']}.jsonl" in parsed.text and "1 not used" in parsed.text
    assert "alice.jsonl" in parsed.text and "finished" in parsed.text
    assert str(index.render_sessions(tmp_path / "no-report")) == ""
