"""Fault injection on a rating session: a process rating flat out is killed (SIGKILL) at random moments --
during creation, between ratings, inside an append -- and the session is resumed each time.

Every rating (or undo) the child acknowledged (its append returned, so it was fsynced) must be in the log
after the kill, at its event number, and the resumed session must go on from there. The test prints
``N kills, M ratings acknowledged, M recovered``. ``SARL_FAULT_KILLS`` sets N (default 12).
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from sarl_lib.rating import sessions

CHILD = textwrap.dedent("""
    import os, random, sys
    from sarl_lib.rating import sessions
    path, seed = sys.argv[1], int(sys.argv[2])
    rng = random.Random(seed)
    if os.path.lexists(path):
        s = sessions.Session.open(path)
    else:
        s = sessions.Session.create(path, sessions.manual_config("viapoint_single", n_updates=49),
                                    protocol="viapoint_single", rater="fault test")
    print("OPEN", len(s.events), flush=True)
    while True:
        if s.effective and rng.random() < 0.15:
            e = s.log_undo()
            print("ACK", e.n, "undo", e.undoes, flush=True)
        else:
            i = len(s.effective)
            query = {"query": i, "rollout": i, "segment": None, "iteration": 0}
            e = s.log_rating(query, round(rng.uniform(0, 10), 1))
            print("ACK", e.n, "rate", e.rating, flush=True)
""")


def _acknowledged(out: str) -> dict[int, tuple[str, float]]:
    acks = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[0] == "ACK":  # a line cut by the kill has fewer parts: not acknowledged
            acks[int(parts[1])] = (parts[2], float(parts[3]))
    return acks


@pytest.mark.slow
def test_kills_at_random_moments_lose_no_acknowledged_rating(tmp_path, capsys):
    n_kills = int(os.environ.get("SARL_FAULT_KILLS", "12"))
    rng = random.Random(20240601)
    path = tmp_path / "flat-out.jsonl"
    acknowledged: dict[int, tuple[str, float]] = {}
    repaired = 0
    for k in range(n_kills):
        proc = subprocess.Popen(
            [sys.executable, "-c", CHILD, str(path), str(k)], stdout=subprocess.PIPE, text=True
        )
        # the first kills land during start-up or creation, the later ones while it rates flat out
        first = ""
        if k < 2:
            time.sleep(rng.uniform(0.0, 3.0))
        else:
            first = proc.stdout.readline()  # "OPEN ...": it rates from now on
            time.sleep(rng.uniform(0.05, 1.5))
        proc.send_signal(signal.SIGKILL)
        out, _ = proc.communicate(timeout=120)
        out = first + out
        acknowledged.update(_acknowledged(out))
        if not path.exists():
            assert not acknowledged, "acknowledged ratings but no session file"
            continue
        try:
            contents = sessions.read_session(path)
        except sessions.DamagedSessionError as exc:  # a write cut short: the explicit repair, then resume
            assert exc.trailing, exc
            sessions.repair_tail(path)
            repaired += 1
            contents = sessions.read_session(path)
        logged = {e.n: e for e in contents.events}
        for n, (kind, value) in acknowledged.items():
            assert n in logged, f"acknowledged event {n} lost after kill {k + 1}"
            e = logged[n]
            assert (e.event, e.rating if kind == "rate" else e.undoes) == (kind, value), (n, e)
    final = {e.n for e in sessions.read_session(path).events}  # read once: the log holds thousands of events
    recovered = sum(1 for n in acknowledged if n in final)
    ratings = sum(1 for kind, _ in acknowledged.values() if kind == "rate")
    with capsys.disabled():
        print(
            f"\n{n_kills} kills, {len(acknowledged)} events acknowledged ({ratings} ratings), {recovered} "
            f"recovered; {repaired} damaged tails repaired"
        )
    assert recovered == len(acknowledged) and ratings > 0
    with sessions.Session.open(path) as s:  # and the session goes on after the last kill
        i = len(s.effective)
        s.log_rating({"query": i, "rollout": i, "segment": None, "iteration": 0}, 5.0)
