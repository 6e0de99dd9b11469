"""One ``make reproduce`` at a time per report folder: an ``flock`` on ``<report>/.reproduce.lock``.

``python -m sarl_lib.runs.lock REPORT [--what TEXT] -- COMMAND [ARG ...]`` takes the lock without waiting,
runs COMMAND while holding it and exits with COMMAND's code; ``make reproduce`` runs its whole recipe so
(``mk/reproduce.mk``). Two runs into one folder would collide on its files: the second is refused at once,
with a message naming the holder (pid, start time, command) and exit code :data:`BUSY`.

The lock is the kernel's (``fcntl.flock``), so it goes with the last process that holds the open file: a run
killed with SIGKILL releases it, and since COMMAND and what it starts (Make, the notebook executors) inherit
the file, it stays held while any of them runs. The file records its holder and a clean release empties it,
so a record found under a free lock is that of a run that died: its lock is taken over with a line saying so.
The new holder removes the temporary files that killed writers left in the folder
(:func:`sarl_lib.files.remove_temporaries`).
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as _dt
import fcntl
import json
import os
import shlex
import signal
import socket
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

from sarl_lib import files, paths

#: The lock file, in the report folder.
LOCK_NAME = ".reproduce.lock"
#: Exit code of a run refused because another holds the lock (``EX_TEMPFAIL``: try again later).
BUSY = 75
#: Seconds a refused run waits for a holder that has just taken the lock to record itself.
RECORD_WAIT = 2.0


class Busy(RuntimeError):
    """Another run holds the report folder's lock; the message names it."""


@dataclass(frozen=True)
class Holder:
    """Who holds a lock: process id, host, start time (ISO, local) and the command it runs."""

    pid: int
    host: str
    started: str
    command: str

    def describe(self) -> str:
        """``pid 4242, started 2025-06-01T10:02:03+02:00: make reproduce PROFILE=tiny``."""
        where = "" if self.host == socket.gethostname() else f" on {self.host}"
        return f"pid {self.pid}{where}, started {self.started}: {self.command}"

    def alive(self) -> bool | None:
        """Whether the process still runs (None when it runs on another host)."""
        if self.host != socket.gethostname():
            return None
        try:
            os.kill(self.pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True


@dataclass
class Lock:
    """A held lock: its open file, the record of a run that died holding it, the temporaries removed."""

    fd: int
    path: Path
    stale: Holder | None
    removed: list[Path]

    def notes(self) -> list[str]:
        """One line per thing the taking over did (nothing when the last run released the lock)."""
        folder = paths.relative(self.path.parent)
        out = []
        if self.stale is not None:
            out.append(
                f"note: taking over the lock of {folder}/ from {self.stale.describe()}; that run ended "
                "without releasing it"
            )
        if self.removed:
            names = ", ".join(paths.relative(p) for p in self.removed[:3])
            more = f" and {len(self.removed) - 3} more" if len(self.removed) > 3 else ""
            out.append(f"note: removed {len(self.removed)} temporary files killed runs left: {names}{more}")
        return out

    def release(self) -> None:
        """Empty the record (a clean end) and close the file, which frees the lock."""
        if self.fd < 0:
            return
        with contextlib.suppress(OSError):
            os.ftruncate(self.fd, 0)
        os.close(self.fd)
        self.fd = -1

    def __enter__(self) -> Lock:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def lock_path(report: Path | str) -> Path:
    """``<report>/.reproduce.lock``."""
    return Path(report) / LOCK_NAME


def acquire(report: Path | str, command: str) -> Lock:
    """Take the lock of ``report`` (created if needed) for ``command``, or raise :class:`Busy` at once.

    The returned :class:`Lock` is released by :meth:`Lock.release` (or ``with``); its file descriptor is
    not inherited unless the caller passes it on (:func:`main` passes it to its command)."""
    report = Path(report)
    report.mkdir(parents=True, exist_ok=True)
    path = lock_path(report)
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = _holder(fd, wait=RECORD_WAIT)
        os.close(fd)
        raise Busy(_busy_message(report, holder)) from None
    except BaseException:
        os.close(fd)
        raise
    try:
        stale = _holder(fd, wait=0.0)
        record = Holder(
            os.getpid(),
            socket.gethostname(),
            _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
            command,
        )
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(asdict(record)) + "\n").encode("utf-8"), 0)
        os.fsync(fd)
        removed = files.remove_temporaries(report)
    except BaseException:
        os.close(fd)
        raise
    return Lock(fd, path, stale, removed)


def _holder(fd: int, wait: float) -> Holder | None:
    """The record in the lock file, waiting up to ``wait`` s for one being written; None if empty."""
    deadline = time.monotonic() + wait
    while True:
        raw = os.pread(fd, 4096, 0)
        try:
            if not raw.strip():
                return None
            rec = json.loads(raw)
            return Holder(int(rec["pid"]), str(rec["host"]), str(rec["started"]), str(rec["command"]))
        except (ValueError, TypeError, KeyError):
            pass  # being written, or damaged
        if time.monotonic() >= deadline:
            return None
        time.sleep(0.05)


def _busy_message(report: Path, holder: Holder | None) -> str:
    folder, stop = paths.relative(report), ""
    if holder is None:
        who = "another run (it has not recorded itself yet)"
    else:
        who, pids = holder.describe(), [holder.pid]
        if holder.alive() is False:
            pids = _openers(lock_path(report))
            still = (
                f"pid {pids[0]} of its run still holds"
                if len(pids) == 1
                else f"pids {', '.join(map(str, pids))} of its run still hold"
                if pids
                else "processes of its run still hold"
            )
            who += f" (that process is gone; {still} the lock)"
        stop = f", stop it (kill {' '.join(map(str, pids))})" if pids else ""
    return (
        f"{folder}/ is in use by {who}. One run at a time per report folder: wait for it to finish{stop}, "
        f"or build into another folder (REPORT=...)"
    )


def _openers(path: Path) -> list[int]:
    """The processes of this host that have ``path`` open (from ``/proc``; empty where there is none)."""
    target, found = str(path.resolve()), []
    for fd_dir in Path("/proc").glob("[0-9]*/fd"):
        with contextlib.suppress(OSError):
            if any(os.readlink(fd) == target for fd in fd_dir.iterdir()):
                found.append(int(fd_dir.parent.name))
    return sorted(set(found) - {os.getpid()})


def run_locked(command: Sequence[str], lock: Lock) -> int:
    """Run ``command`` with the lock's file passed on; its exit code (128 + N when killed by signal N).

    The command inherits every file this process inherited too (a Make jobserver's pipe). SIGTERM and
    SIGHUP are passed on to it; SIGINT is not (a terminal's Ctrl-C reaches the whole process group), and
    this process waits for the command to end either way, so the lock outlives the run."""
    os.set_inheritable(lock.fd, True)
    proc = subprocess.Popen(list(command), close_fds=False)

    def forward(signum: int, frame: object) -> None:
        with contextlib.suppress(ProcessLookupError):
            proc.send_signal(signum)

    handlers = {signal.SIGTERM: forward, signal.SIGHUP: forward, signal.SIGINT: lambda *a: None}
    previous = {sig: signal.signal(sig, handler) for sig, handler in handlers.items()}
    try:
        code = proc.wait()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code if code >= 0 else 128 - code


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    own, command = (argv[: argv.index("--")], argv[argv.index("--") + 1 :]) if "--" in argv else (argv, [])
    parser = argparse.ArgumentParser(
        prog="python -m sarl_lib.runs.lock",
        usage="%(prog)s REPORT [--what TEXT] -- COMMAND [ARG ...]",
        description="run COMMAND holding the lock of a report folder; refused at once if another holds it",
    )
    parser.add_argument("report", help="the report folder")
    parser.add_argument("--what", help="the command to name to a refused run (default: COMMAND)")
    args = parser.parse_args(own)
    if not command:
        parser.error("no command given after --")
    try:
        lock = acquire(args.report, args.what or shlex.join(command))
    except Busy as exc:
        print(f"error: {exc}", file=sys.stderr)
        return BUSY
    except OSError as exc:
        print(f"error: cannot lock {lock_path(args.report)}: {exc}", file=sys.stderr)
        return 1
    with lock:
        for line in lock.notes():
            print(line, file=sys.stderr, flush=True)
        try:
            return run_locked(command, lock)
        except OSError as exc:
            print(f"error: cannot run {shlex.join(command)}: {exc}", file=sys.stderr)
            return 127


if __name__ == "__main__":
    sys.exit(main())
