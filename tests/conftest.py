"""Fixtures shared by several test modules."""

from __future__ import annotations

import dataclasses
import errno
import json
import os
import shutil
import signal
import socket
import subprocess
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from sarl_lib import paths
from sarl_lib.experts import ExpertConfig, SimulatedHumanExpert
from sarl_lib.learner import Learner
from sarl_lib.rating import sessions
from sarl_lib.tasks import TaskConfig


@pytest.fixture
def tcp_endpoint():
    """A factory of loopback TCP ports: ``tcp_endpoint(None)`` is a port nothing listens on;
    ``tcp_endpoint(reply)`` answers every connection with the bytes ``reply`` and closes it (a server that is
    not a dask scheduler). Every socket is closed when the test ends."""
    opened: list[socket.socket] = []

    def make(reply: bytes | None) -> int:
        sock = socket.socket()
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
        if reply is None:
            sock.close()
            return port
        sock.listen()
        opened.append(sock)

        def serve():
            while True:
                try:
                    conn, _ = sock.accept()
                except OSError:
                    return
                conn.sendall(reply)
                conn.close()

        threading.Thread(target=serve, daemon=True).start()
        return port

    yield make
    for sock in opened:
        sock.close()


@dataclass(frozen=True)
class Reproduced:
    """A report built by ``make reproduce PROFILE=tiny REPORT=<report> RATINGS=<ratings>``: where, its trial
    cache, its ratings folder (:func:`hostile_ratings`) and what it printed."""

    report: Path
    cache: Path
    ratings: Path
    lines: tuple[str, ...]


def default_sigint() -> None:
    """``preexec_fn`` of a child a test interrupts with SIGINT: the default action, as under a terminal. A
    test run started in the background of a shell without job control inherits SIGINT ignored (POSIX), and
    an ignored SIGINT stays ignored across exec, so the child would never see the test's Ctrl-C."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def make_reproduce(
    report: Path, cache_dir: Path, profile: str = "tiny", ratings: Path | None = None, **popen
) -> subprocess.Popen:
    """Start ``make reproduce PROFILE=<profile> REPORT=<report> [RATINGS=<ratings>]`` of this checkout.

    With its own trial cache (and ratings folder, when given), in a new process group with SIGINT at its
    default (so a test can interrupt it as a terminal's Ctrl-C would); stdout and stderr together.
    """
    env = {**os.environ, "SARL_CACHE_DIR": str(cache_dir)}
    env.pop("SARL_REPORT_DIR", None)
    env.pop("SARL_RATINGS_DIR", None)
    folder = [f"RATINGS={ratings}"] if ratings is not None else []
    return subprocess.Popen(
        ["make", "--no-print-directory", "reproduce", f"PROFILE={profile}", f"REPORT={report}", *folder],
        cwd=paths.ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
        preexec_fn=default_sigint,
        **popen,
    )


def finished_session(path: Path, protocol: str, n_updates: int = 1, seed: int = 5, rater: str = ""):
    """Rate a real learner of manual ``protocol`` to the end with the simulated rater and log it at ``path``
    (a finished session, as the rating window leaves it); returns the learner's config."""
    cfg = sessions.manual_config(protocol, seed=seed, n_updates=n_updates)
    who = SimulatedHumanExpert(
        TaskConfig(task=cfg.task.task), ExpertConfig(kind="simulated_human", sigma=0.3)
    )
    learner, rng = Learner(cfg), np.random.default_rng(0)
    with sessions.Session.create(path, cfg, protocol=protocol, rater=rater) as s:
        while (q := learner.ask()) is not None:
            r = who.rate(q, rng=rng)
            s.log_rating(q.describe(), r)
            learner.tell(r, query_index=q.index)
        s.log_done(
            learner.n_queries,
            float(learner.history[-1].viapoint_distance),
            float(learner.history[-1].viaplane_sse),
        )
    return cfg


#: Scripts a hostile session file would run in a page; each calls alert(), so a page that runs one opens a
#: dialog. ``onerror`` fires where an ``<img src=x>`` is made an element.
HOSTILE = {
    "bytes": "<img src=x onerror=alert('bytes')>",
    "name": "<img src=x onerror=alert('name')>&\"q",
    "rater": "<img src=x onerror=alert('rater')>",
    "markdown": "![i](x)[link](javascript:alert('markdown'))",
}


def hostile_ratings(folder: Path, n_updates: int = 3) -> Path:
    """A ratings folder as an attacker leaves it, beside one good session.

    ``alice.jsonl``: finished, recorded with the tiny profile's settings of the viapoint single-GP protocol
    (so the viapoint human-expert run replays it); ``bob.jsonl`` and ``carol.jsonl``: unfinished, with
    :data:`HOSTILE` rater names (HTML, Markdown link and image); ``x.jsonl``: a foreign file whose marker is
    HTML (the attack of issue 22); a file whose name is HTML, quotes and an ampersand."""
    folder.mkdir(parents=True, exist_ok=True)
    finished_session(folder / "alice.jsonl", "viapoint_single", n_updates=n_updates, rater="alice")
    for name, protocol, rater, segment in (
        ("bob", "viapoint_single", HOSTILE["rater"], None),
        ("carol", "viapoint_multi", HOSTILE["markdown"], 0),
    ):
        cfg = sessions.manual_config(protocol, seed=5, n_updates=n_updates)
        with sessions.Session.create(folder / f"{name}.jsonl", cfg, protocol=protocol, rater=rater) as s:
            s.log_rating({"query": 0, "rollout": 0, "segment": segment, "iteration": 0}, 1.0)
    (folder / "x.jsonl").write_text(json.dumps({"format": HOSTILE["bytes"]}) + "\n")
    (folder / f"{HOSTILE['name']}.jsonl").write_text("not a session\n")
    return folder


@pytest.fixture(scope="session")
def tiny_report(tmp_path_factory) -> Reproduced:
    """One cold ``make reproduce PROFILE=tiny`` per test session (a scratch report folder, trial cache and
    the ratings folder of :func:`hostile_ratings`), shared by the report's browser test, the interrupted-run
    test and the session-change test."""
    root = tmp_path_factory.mktemp("reproduce")
    ratings = hostile_ratings(root / "ratings")
    proc = make_reproduce(root / "report", root / "cache", ratings=ratings)
    said, _ = proc.communicate(timeout=7200)
    assert proc.returncode == 0, said[-3000:]
    return Reproduced(root / "report", root / "cache", ratings, tuple(said.strip().splitlines()))


def assert_identical(a, b, where="result"):
    """``a`` and ``b`` equal bit for bit, with the same types all the way down."""
    assert type(a) is type(b), f"{where}: {type(a)} != {type(b)}"
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            assert_identical(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, dict):
        assert list(a) == list(b), where
        for k in a:
            assert_identical(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_identical(x, y, f"{where}[{i}]")
    elif isinstance(a, (np.ndarray, np.generic)):
        assert a.dtype == b.dtype and np.shape(a) == np.shape(b), where
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), where
    elif isinstance(a, float) and a != a:
        assert b != b, where
    else:
        assert a == b, where


#: Fixtures that run a whole ``make reproduce``: a test that uses one is ``slow`` (minutes of setup).
REPRODUCE_FIXTURES = frozenset({"tiny_report"})


def unmarked_reproduce_tests(items) -> list[str]:
    """Node ids of collected tests that need a whole reproduce but are not marked ``slow``."""
    return [
        item.nodeid
        for item in items
        if REPRODUCE_FIXTURES & set(getattr(item, "fixturenames", ()))
        and item.get_closest_marker("slow") is None
    ]


def pytest_collection_modifyitems(config, items):
    """Refuse a test run whose fast set would pull in a whole reproduce (make test-fast stays fast)."""
    bad = unmarked_reproduce_tests(items)
    if bad:
        raise pytest.UsageError(
            "tests that run a whole make reproduce must be marked slow: " + ", ".join(bad)
        )


# -- a full disk ---------------------------------------------------------------------------------------------
def fill_disk_under(monkeypatch, folder, room=0):
    """``os.write`` to files under ``folder`` as on a full disk: ``room`` bytes go in, then ENOSPC.

    Other writes (pytest's, the terminal's) are untouched."""
    real, left = os.write, [room]

    def write(fd, data):
        try:
            inside = Path(os.readlink(f"/proc/self/fd/{fd}")).is_relative_to(folder)
        except OSError:
            inside = False
        if not inside:
            return real(fd, data)
        if left[0] <= 0:
            raise OSError(errno.ENOSPC, "No space left on device")
        n = real(fd, bytes(data[: left[0]]))
        left[0] -= n
        return n

    monkeypatch.setattr(os, "write", write)


def on_a_full_disk(disk: Path, command: list[str], size: str = "1m", timeout: float = 600):
    """Run ``command`` with a fresh tmpfs of ``size`` mounted at ``disk`` (an empty folder), then unmounted.

    The mount lives in a private mount namespace (``unshare``, root), so it vanishes with the command and
    nothing else sees it; the command reports what it found on stdout. Skips the test where no tmpfs can be
    mounted (no ``unshare``, not root, a container without the capability). Returns the completed process
    (stdout and stderr as text)."""
    disk.mkdir(parents=True, exist_ok=True)
    unshare = ["unshare", "--mount", "--propagation", "private"]
    mount = 'mount -t tmpfs -o size="$1" tmpfs "$2" && shift 2 && exec "$@"'
    if shutil.which("unshare") is None:
        pytest.skip("no unshare to mount a small tmpfs")
    probe = subprocess.run([*unshare, "sh", "-c", mount, "sh", "64k", str(disk), "true"], capture_output=True)
    if probe.returncode:
        pytest.skip(f"cannot mount a small tmpfs: {probe.stderr.decode(errors='replace').strip()}")
    return subprocess.run(
        [*unshare, "sh", "-c", mount, "sh", size, str(disk), *command],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


#: Python source of ``fill(folder, room)``: fill the disk of ``folder`` but for ``room`` bytes.
FILL = """
import os
from pathlib import Path
def fill(folder, room=0):
    Path(folder, "filler").unlink(missing_ok=True)
    st = os.statvfs(folder)
    Path(folder, "filler").write_bytes(b"x" * max(st.f_bavail * st.f_frsize - room, 0))
"""
