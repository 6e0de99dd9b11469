"""The writable session: an append-only, fsynced, locked log.

One ``write`` per line; and its repair.
"""

from __future__ import annotations

import datetime as _dt
import errno
import fcntl
import os
import secrets
import weakref
from pathlib import Path
from typing import Any

from sarl_lib import files, paths
from sarl_lib.learner import LearnerConfig
from sarl_lib.rating.reader import OPEN_FLAGS, Contents, _dumps, open_regular, read_session, refuse_irregular
from sarl_lib.rating.records import (
    _EVENT_KEYS,
    COMPARISON_ANSWERS,
    DEFAULT_SCALE,
    TIMED,
    Answer,
    CompareEvent,
    DoneEvent,
    Event,
    Header,
    RateEvent,
    RatingScale,
    SessionError,
    UndoEvent,
    VolunteerEvent,
    _now,
    _sarl_version,
    check_name,
    check_rater,
    check_seconds,
    display_path,
    effective_ratings,
    effective_volunteered,
    event_keys,
    final_done,
    in_effect,
)
from sarl_lib.thesis import MANUAL_PROTOCOLS

_OPEN: "weakref.WeakValueDictionary[Path, Session]" = weakref.WeakValueDictionary()


def _read_locked(fd: int, path: Path):
    """Lock the open session file ``fd`` and read ``path`` under it.

    ``fd`` is closed on failure.
    """
    try:
        _lock(fd, path)
        return read_session(path)
    except BaseException:
        os.close(fd)
        raise


class Session:
    """An open rating session: its contents and the right to append.

    The contents are validated; a read-only session cannot append.

    Use :meth:`create` for a new session and :meth:`open` to resume one. A writable session holds an
    exclusive lock on its file (released when it is closed or its process ends), so two kernels cannot
    write to one log; opening the same file again in the same process supersedes the older object.
    """

    def __init__(self, path: Path, contents: Contents, fd: int | None) -> None:
        self.path = path
        self.header = contents.header
        self.events: list[Event] = list(contents.events)
        self.damaged_tail = contents.damaged_tail
        self._size = contents.size
        self._fd = fd
        self._superseded = False

    # -- construction --------------------------------------------------------------------------------
    @classmethod
    def create(
        cls,
        path: str | os.PathLike,
        config,
        *,
        protocol: str = "custom",
        scale: RatingScale = DEFAULT_SCALE,
        rater: str = "",
    ) -> "Session":
        """Start a new session file at ``path`` for ``config``.

        ``config`` is a LearnerConfig, rated by ``rater``; refuses to overwrite. Atomic: a kill at any moment
        leaves no session or a complete header.
        """
        path = Path(path)
        name = check_name(path.name[: -len(".jsonl")] if path.name.endswith(".jsonl") else path.name)
        if not isinstance(config, LearnerConfig):
            raise SessionError(f"config must be a LearnerConfig; got {type(config).__name__}")
        if config.reward == "true":
            raise SessionError("reward 'true' asks no queries: there is nothing to rate")
        if protocol not in MANUAL_PROTOCOLS and protocol != "custom":
            raise SessionError(
                f"unknown protocol {protocol!r}; use one of {', '.join(MANUAL_PROTOCOLS)} or 'custom'"
            )
        header = Header(
            session=name,
            protocol=protocol,
            seed=config.seed,
            scale=scale,
            config=config.to_dict(),
            created=_now(),
            sarl_version=_sarl_version(),
            rater=check_rater(rater),
        )
        _create_exclusive(path, _dumps(header.to_json()))
        fd = open_regular(path, os.O_WRONLY | os.O_APPEND)
        return cls._register(cls(path, _read_locked(fd, path), fd))

    @classmethod
    def open(cls, path: str | os.PathLike, *, readonly: bool = False) -> "Session":
        """Open an existing session to resume it, or only to read it.

        ``readonly`` opens it only to read. A read-only session may have a damaged last line (shown in
        :attr:`damaged_tail`); a writable one may not (:class:`DamagedSessionError`).
        """
        path = Path(path)
        if readonly:
            return cls(path, read_session(path, allow_damaged_tail=True), None)
        fd = open_regular(path, os.O_WRONLY | os.O_APPEND)
        previous = _OPEN.get(path.resolve())
        if previous is not None:
            previous._supersede()
        return cls._register(cls(path, _read_locked(fd, path), fd))

    @classmethod
    def _register(cls, session: "Session") -> "Session":
        _OPEN[session.path.resolve()] = session
        return session

    # -- state ------------------------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.header.session

    @property
    def readonly(self) -> bool:
        return self._fd is None

    @property
    def effective(self) -> list[Answer]:
        """The answers in effect (rate and compare events minus the undone ones), in order."""
        return effective_ratings(self.events)

    @property
    def volunteered(self) -> list[VolunteerEvent]:
        """The volunteered ratings in effect, in order (:meth:`Learner.replay`'s ``volunteered``)."""
        return effective_volunteered(self.events)

    @property
    def ratings(self) -> list[float | str]:
        """The effective answers' values (ratings, "a" / "b" / "tie"), in query order.

        What :meth:`Learner.replay` takes."""
        return [e.value for e in self.effective]

    @property
    def timed(self) -> bool:
        """True when the session's answers record their seconds (format version >= 4)."""
        return self.header.version >= TIMED

    @property
    def done(self) -> DoneEvent | None:
        """The done event, if the session finished and nothing was undone since."""
        return final_done(self.events)

    def learner_config(self):
        return self.header.learner_config()

    # -- appending -----------------------------------------------------------------------------------------
    def _check_pending(self, query: dict[str, Any], kind: str) -> None:
        expected = len(self.effective)
        if query.get("query") != expected:
            raise SessionError(
                f"the {kind} answers query {query.get('query')!r}, but the pending query is {expected}; "
                f"nothing was logged"
            )
        asked = query.get("kind", "rating")
        if asked != kind:
            raise SessionError(f"query {expected} asks for a {asked}, not a {kind}; nothing was logged")

    def log_rating(self, query: dict[str, Any], rating: Any, seconds: Any = None) -> RateEvent:
        """Append (and fsync) the rating of ``query`` (a :meth:`Query.describe` dict) before returning.

        ``seconds``: from the query fully drawn to the answer (None: not measured); logged only in a session
        of format version >= 4 (an older one keeps its format). Refuses a rating that is not a finite number
        within the session's scale, a comparison query, bad seconds, or a query that is not the pending one
        (its index must equal the number of answers in effect).
        """
        value = self.header.scale.check(rating)
        seconds = check_seconds(seconds)
        self._check_pending(query, "rating")
        event = RateEvent(
            n=len(self.events) + 1,
            query=query["query"],
            rollout=int(query["rollout"]),
            segment=query["segment"],
            iteration=int(query["iteration"]),
            rating=value,
            time=_now(),
            seconds=seconds if self.timed else None,
        )
        self._append(event, {k: getattr(event, k) for k in event_keys("rate", self.header.version)})
        return event

    def log_comparison(self, query: dict[str, Any], answer: Any, seconds: Any = None) -> CompareEvent:
        """Append (and fsync) the answer to comparison ``query`` (a :meth:`Query.describe` dict).

        ``answer`` "a" (A better), "b" (B better) or "tie" (about equal); ``seconds`` as in
        :meth:`log_rating`. Refuses another answer, a rating query, a comparison of a rollout with itself, a
        session of format version < 4 (its format has no comparisons), or a query that is not the pending
        one; nothing is logged then.
        """
        if not isinstance(answer, str) or answer not in COMPARISON_ANSWERS:
            raise SessionError(
                f"a comparison's answer must be one of {', '.join(map(repr, COMPARISON_ANSWERS))}; "
                f"got {answer!r}; nothing was logged"
            )
        seconds = check_seconds(seconds)
        if not self.timed:
            raise SessionError(
                f"session {self.name!r} is of format version {self.header.version}, which has no "
                f"comparisons (version {TIMED} does); nothing was logged"
            )
        self._check_pending(query, "comparison")
        if query.get("rollout") == query.get("other"):
            raise SessionError(
                f"a comparison of rollout {query.get('rollout')!r} with itself; nothing was logged"
            )
        event = CompareEvent(
            n=len(self.events) + 1,
            query=query["query"],
            rollout=int(query["rollout"]),
            other=int(query["other"]),
            segment=query["segment"],
            iteration=int(query["iteration"]),
            answer=answer,
            seconds=seconds,
            time=_now(),
        )
        self._append(event, {k: getattr(event, k) for k in _EVENT_KEYS["compare"]})
        return event

    def log_volunteer(self, pending: int, rollout: int, segment: int | None, rating: Any) -> VolunteerEvent:
        """Append (and fsync) a volunteered rating while a query is pending.

        A rating for ``segment`` of rollout ``rollout`` while query index ``pending`` is pending; refuses a
        rating off the session's scale or a query that is not the pending one (whether the learner takes it is
        :meth:`Learner.volunteer`'s to say).
        """
        value = self.header.scale.check(rating)
        if pending != len(self.effective):
            raise SessionError(
                f"volunteered while query {pending!r} is pending, but the pending query is "
                f"{len(self.effective)}"
            )
        if segment is not None and (isinstance(segment, bool) or segment not in range(4)):
            raise SessionError(f"segment must be None or 0..3; got {segment!r}")
        event = VolunteerEvent(
            n=len(self.events) + 1,
            query=pending,
            rollout=int(rollout),
            segment=segment,
            rating=value,
            time=_now(),
        )
        self._append(event, {k: getattr(event, k) for k in _EVENT_KEYS["volunteer"]})
        return event

    def log_undo(self, reason: str = "expert") -> UndoEvent:
        """Append (and fsync) an undo of the latest rating in effect.

        Answered or volunteered; refuses when there is none.
        """
        effective = in_effect(self.events)
        if not effective:
            raise SessionError("nothing to undo: no rating is in effect")
        last = effective[-1]
        event = UndoEvent(
            n=len(self.events) + 1, undoes=last.n, query=last.query, reason=str(reason), time=_now()
        )
        self._append(event, {k: getattr(event, k) for k in _EVENT_KEYS["undo"]})
        return event

    def log_done(self, n_queries: int, viapoint_distance: float, viaplane_sse: float) -> DoneEvent:
        """Append (and fsync) that the learner finished, with its results.

        The results shown to the expert.
        """
        if n_queries != len(self.effective):
            raise SessionError(
                f"done with {n_queries} queries, but {len(self.effective)} rating(s) are in effect"
            )
        event = DoneEvent(
            n=len(self.events) + 1,
            n_queries=int(n_queries),
            viapoint_distance=float(viapoint_distance),
            viaplane_sse=float(viaplane_sse),
            time=_now(),
        )
        self._append(event, {k: getattr(event, k) for k in _EVENT_KEYS["done"]})
        return event

    def _append(self, event: Event, record: dict[str, Any]) -> None:
        if self._superseded:
            raise SessionError(
                f"this window's session {self.name!r} was reopened elsewhere in this kernel; "
                f"use the newest rating window (nothing was written)"
            )
        if self._fd is None:
            raise SessionError(f"session {self.name!r} is open read-only (nothing was written)")
        size = os.fstat(self._fd).st_size
        if size != self._size:
            raise SessionError(
                f"{display_path(self.path)} changed on disk since it was read ({self._size} -> "
                f"{size} bytes); nothing was written. Reopen the session"
            )
        line = _dumps(record)
        try:
            _write_all(self._fd, line)
        except OSError as exc:
            self._cut_back(exc)
        self._size += len(line)
        self.events.append(event)

    def _cut_back(self, exc: OSError) -> None:
        """After a failed append, cut the log back to its last line.

        We hold the lock; a full disk is reported as :class:`~sarl_lib.files.DiskFullError` naming the file.
        """
        where = display_path(self.path)
        os.ftruncate(self._fd, self._size)
        os.fsync(self._fd)
        if isinstance(exc, files.DiskFullError) or exc.errno in (errno.ENOSPC, errno.EDQUOT):
            raise files.DiskFullError(
                errno.ENOSPC,
                f"disk full while appending to {where}: this rating was not "
                f"saved and the log is as it was; free some space and rate "
                f"again",
            ) from None
        raise exc

    def moved(self, path: Path) -> None:
        """The session's file was moved: same file, new name.

        E.g. published from the drafts folder.
        """
        if _OPEN.get(self.path.resolve()) is self:
            del _OPEN[self.path.resolve()]
        self.path = Path(path)
        _OPEN[self.path.resolve()] = self

    def close(self) -> None:
        """Release the file and its lock (idempotent).

        The log on disk is complete after every append.
        """
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if _OPEN.get(self.path.resolve()) is self:
            del _OPEN[self.path.resolve()]

    def _supersede(self) -> None:
        self.close()
        self._superseded = True

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        if getattr(self, "_fd", None) is not None:
            try:
                os.close(self._fd)
            except OSError:  # pragma: no cover
                pass

    def __repr__(self) -> str:
        mode = "read-only" if self.readonly else "writable"
        return (
            f"Session({self.name!r}, protocol={self.header.protocol!r}, {len(self.effective)} rating(s) in "
            f"effect, {len(self.events)} event(s), {mode})"
        )


def _lock(fd: int, path: Path) -> None:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise SessionError(
            f"{display_path(path)} is open for rating in another process (another kernel or "
            f"notebook); close that one first"
        ) from None


def _write_all(fd: int, data: bytes) -> None:
    """Write ``data`` with one ``write`` call and fsync it.

    A short write is a full disk (the kernel writes what fits, the next write would fail with ``ENOSPC``).
    """
    written = os.write(fd, data)
    if written != len(data):
        raise files.DiskFullError(errno.ENOSPC, f"short write ({written} of {len(data)} bytes)")
    os.fsync(fd)


def _create_exclusive(path: Path, data: bytes) -> None:
    """Create ``path`` holding ``data``, atomically, never overwriting.

    The bytes are written and fsynced to a hidden temporary file beside it, which is then hard-linked to
    ``path`` (fails if ``path`` exists) and removed. A kill at any moment leaves either no session or a
    complete header; at most a hidden ``.<name>.<pid>.<token>.creating`` file of a dead process, which the
    next create of that name removes.
    """
    folder = paths.ensure(path.parent)
    if os.path.lexists(path):
        refuse_irregular(path)  # names a symlink, directory or FIFO as such
    _remove_stale_temporaries(path)
    tmp = folder / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.creating"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | OPEN_FLAGS, 0o644)
    try:
        try:
            _write_all(fd, data)
        finally:
            os.close(fd)
        os.link(tmp, path, follow_symlinks=False)
    except FileExistsError:
        raise SessionError(
            f"a session already exists at {display_path(path)}; open it to resume, or choose another name"
        ) from None
    except OSError as exc:
        if isinstance(exc, files.DiskFullError) or exc.errno in (errno.ENOSPC, errno.EDQUOT):
            raise files.DiskFullError(
                errno.ENOSPC, f"disk full while creating {display_path(path)}; no session was created"
            ) from None
        raise
    finally:
        tmp.unlink(missing_ok=True)
    files.fsync_dir(folder)


def _remove_stale_temporaries(path: Path) -> None:
    """Remove the create temporaries of ``path`` whose process is gone.

    ``.<name>.<pid>.*.creating`` files left by a kill during create.
    """
    for tmp in path.parent.glob(f".{path.name}.*.creating"):
        pid = tmp.name[len(path.name) + 2 :].split(".")[0]
        if pid.isdigit() and not _alive(int(pid)):
            tmp.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def repair_tail(path: str | os.PathLike) -> Path:
    """Move a damaged last line of session ``path`` into a side file.

    Returns the side file's path. This is the explicit decision the refusal asks for: the damaged bytes are
    first written (and fsynced) to ``<path>.damaged-<UTC time>``, then the log is cut back to the end of its
    last intact line. The intact lines are not touched. Refuses when the last line is not damaged or an
    earlier line is.
    """
    path = Path(path)
    contents = read_session(path, allow_damaged_tail=True)
    if contents.damaged_tail is None:
        raise SessionError(f"{display_path(path)} has no damaged last line; nothing to repair")
    line_no, raw = contents.damaged_tail
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")
    side = path.with_name(f"{path.name}.damaged-{stamp}")
    fd = os.open(side, os.O_WRONLY | os.O_CREAT | os.O_EXCL | OPEN_FLAGS, 0o644)
    try:
        _write_all(fd, raw)
    finally:
        os.close(fd)
    fd = open_regular(path, os.O_WRONLY)
    try:
        _lock(fd, path)
        os.ftruncate(fd, contents.size)
        os.fsync(fd)
    finally:
        os.close(fd)
    files.fsync_dir(path.parent)
    return side
