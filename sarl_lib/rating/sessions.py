"""Human rating sessions: an append-only, fsynced JSON-lines log per session (thesis 6-1-2).

A session is its configuration, its seed and the sequence of ratings an expert gave. It lives in
``ratings/<session>.jsonl`` (:data:`sarl_lib.paths.RATINGS`; committed data, never regenerated):

* **line 1, the header** -- ``{"format": "sarl-rating-session", "version": 1, "session": <name>,
  "protocol": <one of MANUAL_PROTOCOLS or "custom">, "seed": <int>, "scale": {"low", "high", "step"},
  "config": LearnerConfig.to_dict(), "created": <UTC ISO time>, "sarl_version": <package version>}``;
* **then one event per line**, numbered ``n = 1, 2, ...`` in file order:

  - ``{"n", "event": "rate", "query", "rollout", "segment", "iteration", "rating", "time"}`` -- the expert
    rated query ``query`` (0-based index, see :class:`sarl_lib.learner.Query`);
  - ``{"n", "event": "undo", "undoes": <n of a rate event>, "query", "reason", "time"}`` -- the last
    effective rating is taken back. The log is never edited: an undo is a new line;
  - ``{"n", "event": "done", "n_queries", "viapoint_distance", "viaplane_sse", "time"}`` -- the learner
    finished; the results the expert saw, for checking a later replay against.

The *effective* ratings are the rate events minus the undone ones (a stack: each undo takes back the
latest rating still in effect). Replaying them (:meth:`sarl_lib.learner.Learner.replay`) rebuilds the
learner query for query; :func:`replay` also checks that the replayed queries are the recorded ones.

Every line is written with one ``write`` and ``fsync``-ed before the caller goes on (so before the next
query is shown). Damaged or foreign files are refused with a message that names the file, the line and the
bad value, and nothing is ever rewritten: a damaged trailing line (a write cut short) blocks appending until
the user decides, e.g. with :func:`repair_tail`, which first copies the damaged bytes to a side file.
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import fcntl
import json
import math
import os
import re
import warnings
import weakref
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any, Iterable, Literal

from sarl_lib import paths

#: The marker in the header's ``format`` field that identifies a sarl rating session.
FORMAT = "sarl-rating-session"
#: The format version this module writes and reads.
VERSION = 1
#: Allowed session names (they become file names): letters, digits, ``_ . -``; no leading dot.
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$")

_HEADER_KEYS = ("format", "version", "session", "protocol", "seed", "scale", "config", "created",
                "sarl_version")
_EVENT_KEYS = {
    "rate": ("n", "event", "query", "rollout", "segment", "iteration", "rating", "time"),
    "undo": ("n", "event", "undoes", "query", "reason", "time"),
    "done": ("n", "event", "n_queries", "viapoint_distance", "viaplane_sse", "time"),
}


# -- errors -------------------------------------------------------------------------------------------
class SessionError(ValueError):
    """A rating session file or a request to it is refused (the message says why and what to do)."""


class ForeignFileError(SessionError):
    """The file is not a sarl rating session (wrong marker, not JSON, not a header)."""


class DamagedSessionError(SessionError):
    """The file is a session but a line is damaged. Nothing was changed.

    Attributes
    ----------
    path : the session file.
    line_no : 1-based number of the damaged line.
    trailing : True when the damaged line is the last one (a write cut short); :func:`repair_tail` can
        then move it to a side file, after which the session can be resumed.
    """

    def __init__(self, message: str, *, path: Path, line_no: int, trailing: bool) -> None:
        super().__init__(message)
        self.path, self.line_no, self.trailing = path, line_no, trailing


class IncompleteSessionError(SessionError):
    """The session's ratings end before the learner has finished (it is still being recorded)."""


class ReplayMismatchError(SessionError):
    """Replaying the session asks different queries than the ones recorded (config or code changed)."""


class ReplayResultWarning(UserWarning):
    """A replay finished, but its results differ (beyond a relative 1e-6) from the ones recorded."""


# -- protocols -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ManualProtocol:
    """One of the six human-expert protocols of the thesis (facts §0, "manual variants").

    Attributes
    ----------
    name : key in :data:`MANUAL_PROTOCOLS`.
    original : the original MATLAB protocol file it mirrors.
    task : "viapoint" (thesis 6-3) or "viapoint_viaplane" (6-4, 6-5).
    reward : "single" (whole trajectories are rated) or "multi" (single segments are rated).
    variance_features : segment variances as extra features (thesis 6-5).
    tol : the EPD threshold lambda_a of the manual variant (raised for human rating noise, thesis 6-3-2).
    title : a one-line description for menus.
    """

    name: str
    original: str
    task: Literal["viapoint", "viapoint_viaplane"]
    reward: Literal["single", "multi"]
    variance_features: bool
    tol: float
    title: str


MANUAL_PROTOCOLS: dict[str, ManualProtocol] = {p.name: p for p in (
    ManualProtocol("viapoint_single", "viapoint_single_manual.m", "viapoint", "single", False, 1e-1,
                   "viapoint, single GP (rate whole trajectories) - thesis 6-3-2"),
    ManualProtocol("viapoint_multi", "viapoint_multi_manual.m", "viapoint", "multi", False, 1e-1,
                   "viapoint, multi GP (rate segments) - thesis 6-3-2"),
    ManualProtocol("advancedx_single", "viapoint_advancedx_single_manual.m", "viapoint_viaplane", "single",
                   False, 1e-1, "viapoint + viaplane, single GP (rate whole trajectories) - thesis 6-4-2"),
    ManualProtocol("advancedx_multi", "viapoint_advancedx_multi_manual.m", "viapoint_viaplane", "multi",
                   False, 3e-2, "viapoint + viaplane, multi GP (rate segments) - thesis 6-4-2"),
    ManualProtocol("advancedx_var_single", "viapoint_advancedx_var_single_manual.m", "viapoint_viaplane",
                   "single", True, 1e-1,
                   "viapoint + viaplane, variance features, single GP (rate whole trajectories) - thesis 6-5-2"),
    ManualProtocol("advancedx_var_multi", "viapoint_advancedx_var_multi_manual.m", "viapoint_viaplane",
                   "multi", True, 5e-2,
                   "viapoint + viaplane, variance features, multi GP (rate segments) - thesis 6-5-2"),
)}


def manual_config(protocol: str, *, seed: int = 0, n_updates: int | None = None):
    """The :class:`~sarl_lib.learner.LearnerConfig` of manual protocol ``protocol``.

    ``n_updates`` (default: PI^BB's 49) shortens a session, e.g. for a first look or a test; it is part of
    the stored config, so a short session replays as short.
    """
    from sarl_lib import learner, pibb, tasks

    if protocol not in MANUAL_PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; the manual protocols are: {', '.join(MANUAL_PROTOCOLS)}")
    p = MANUAL_PROTOCOLS[protocol]
    pibb_cfg = pibb.PIBBConfig() if n_updates is None else pibb.PIBBConfig(n_updates=int(n_updates))
    return learner.LearnerConfig(task=tasks.TaskConfig(task=p.task), reward=p.reward,
                                 variance_features=p.variance_features, tol=p.tol, pibb=pibb_cfg, seed=int(seed))


# -- the records -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RatingScale:
    """The rating scale the expert uses (the thesis's human scale: about 0 = bad ... 10 = good, one decimal)."""

    low: float = 0.0
    high: float = 10.0
    step: float = 0.1

    def __post_init__(self) -> None:
        for name in ("low", "high", "step"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise SessionError(f"rating scale {name} must be a finite number; got {value!r}")
        if not self.low < self.high:
            raise SessionError(f"rating scale needs low < high; got low={self.low!r}, high={self.high!r}")
        if not 0 < self.step <= self.high - self.low:
            raise SessionError(f"rating scale step must be in (0, high - low]; got {self.step!r}")

    def check(self, rating: Any) -> float:
        """``rating`` as a float, or a :class:`SessionError` naming it unless it is finite and within the scale."""
        if isinstance(rating, bool) or not isinstance(rating, (int, float)) and not _is_numpy_number(rating):
            raise SessionError(f"a rating must be a number; got {rating!r}")
        value = float(rating)
        if not math.isfinite(value):
            raise SessionError(f"a rating must be a finite number; got {value!r}")
        if not self.low <= value <= self.high:
            raise SessionError(f"rating {value!r} is outside the scale {self.low:g} ... {self.high:g}")
        return value


def _is_numpy_number(x: Any) -> bool:
    return type(x).__module__ == "numpy" and hasattr(x, "dtype") and x.dtype.kind in "iuf" and x.ndim == 0


@dataclass(frozen=True)
class Header:
    """The first line of a session file (see the module docstring)."""

    session: str
    protocol: str
    seed: int
    scale: RatingScale
    config: dict[str, Any]
    created: str
    sarl_version: str
    format: str = FORMAT
    version: int = VERSION

    def learner_config(self):
        """The session's :class:`~sarl_lib.learner.LearnerConfig` (validated)."""
        from sarl_lib.learner import LearnerConfig

        return LearnerConfig.from_dict(self.config)

    def to_json(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in _HEADER_KEYS}
        d["scale"] = dataclasses.asdict(self.scale)
        return d


@dataclass(frozen=True)
class RateEvent:
    """The expert rated query ``query`` (rollout ``rollout``, ``segment`` or None = whole) with ``rating``."""

    n: int
    query: int
    rollout: int
    segment: int | None
    iteration: int
    rating: float
    time: str
    event: str = "rate"

    def same_query(self, q: dict[str, Any]) -> bool:
        """True when ``q`` (a :meth:`Query.describe` dict) is the query this rating answered."""
        return (q.get("query"), q.get("rollout"), q.get("segment"), q.get("iteration")) == (
            self.query, self.rollout, self.segment, self.iteration)

    def describe(self) -> str:
        what = "whole trajectory" if self.segment is None else f"segment {self.segment + 1}"
        return f"query {self.query} (rollout {self.rollout}, {what}, iteration {self.iteration})"


@dataclass(frozen=True)
class UndoEvent:
    """Rating event ``undoes`` (answering query ``query``) is taken back."""

    n: int
    undoes: int
    query: int
    reason: str
    time: str
    event: str = "undo"


@dataclass(frozen=True)
class DoneEvent:
    """The learner finished; the results shown to the expert at that moment."""

    n: int
    n_queries: int
    viapoint_distance: float
    viaplane_sse: float
    time: str
    event: str = "done"


Event = RateEvent | UndoEvent | DoneEvent


def effective_ratings(events: Iterable[Event]) -> list[RateEvent]:
    """The rate events still in effect: every undo takes back the latest one (pure; events in file order)."""
    stack: list[RateEvent] = []
    for e in events:
        if isinstance(e, RateEvent):
            stack.append(e)
        elif isinstance(e, UndoEvent):
            stack.pop()
    return stack


def final_done(events: Iterable[Event]) -> DoneEvent | None:
    """The done event that still holds (no rating or undo after it), or None."""
    last = None
    for e in events:
        last = e if isinstance(e, DoneEvent) else None
    return last


# -- paths ---------------------------------------------------------------------------------------------------
def check_name(name: str) -> str:
    """``name`` if it is a valid session name (it becomes ``<name>.jsonl``), else a :class:`SessionError`."""
    if not isinstance(name, str) or not NAME_PATTERN.match(name) or name.endswith(".jsonl"):
        raise SessionError(
            f"invalid session name {name!r}: use 1-100 letters, digits, '_', '.', '-', starting with a letter "
            f"or digit, without the .jsonl extension"
        )
    return name


def session_path(name: str, ratings_dir: str | os.PathLike | None = None) -> Path:
    """``<ratings_dir>/<name>.jsonl``; ``ratings_dir`` defaults to the repository's ``ratings/``."""
    return Path(ratings_dir or paths.RATINGS) / f"{check_name(name)}.jsonl"


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _sarl_version() -> str:
    try:
        return metadata.version("sarl_lib")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "unknown"


# -- reading and validation ----------------------------------------------------------------------------------
def _reject_constant(token: str) -> float:
    raise ValueError(f"{token} is not allowed (JSON has no NaN or infinity)")


def _loads(text: str) -> Any:
    return json.loads(text, parse_constant=_reject_constant)


def _dumps(obj: dict[str, Any]) -> bytes:
    return (json.dumps(obj, allow_nan=False, separators=(", ", ": ")) + "\n").encode("utf-8")


@dataclass(frozen=True)
class Contents:
    """What :func:`read_session` found in a session file.

    Attributes
    ----------
    header, events : the validated header and events (file order).
    size : bytes of the intact part (the whole file unless ``damaged_tail``).
    damaged_tail : None, or (line number, the damaged bytes) of a damaged last line (only with
        ``allow_damaged_tail=True``).
    """

    header: Header
    events: tuple[Event, ...]
    size: int
    damaged_tail: tuple[int, bytes] | None = None

    @property
    def effective(self) -> list[RateEvent]:
        return effective_ratings(self.events)


def read_session(path: str | os.PathLike, *, allow_damaged_tail: bool = False) -> Contents:
    """Read and validate the session file at ``path``; never modifies it.

    Raises
    ------
    ForeignFileError
        when the file is not a sarl rating session (first line not a JSON header with the marker).
    DamagedSessionError
        when a line is cut short or not valid JSON (``trailing`` says whether it is the last line); with
        ``allow_damaged_tail=True`` a damaged *last* line is returned in :attr:`Contents.damaged_tail`
        instead.
    SessionError
        for a wrong format version, a header or event that fails validation (the message names the line,
        the key and the bad value).
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise SessionError(f"no rating session at {paths.relative(path)}") from None
    where = paths.relative(path)
    if not data:
        raise ForeignFileError(f"{where} is empty: not a sarl rating session (no header line)")
    lines = data.split(b"\n")
    complete = lines[:-1]  # the text after the last newline is an unfinished line (normally empty)
    tail = lines[-1]
    damaged: tuple[int, bytes] | None = None
    intact = len(data)
    if tail:
        damaged, intact = (len(lines), tail), len(data) - len(tail)
    records: list[tuple[int, Any]] = []
    for i, raw in enumerate(complete, start=1):
        try:
            records.append((i, _loads(raw.decode("utf-8"))))
        except (ValueError, UnicodeDecodeError) as exc:
            if i == 1:
                raise ForeignFileError(f"{where} is not a sarl rating session: line 1 is not a JSON header "
                                       f"({exc})") from None
            if i == len(complete) and not tail:
                damaged, intact = (i, raw), len(data) - len(raw) - 1
                break
            raise DamagedSessionError(
                f"{where} line {i} is not valid JSON ({exc}): {_preview(raw)}. The file was not changed; "
                f"a damaged line inside the log must be repaired by hand (the lines after it are intact)",
                path=path, line_no=i, trailing=False) from None
    if damaged is not None and not allow_damaged_tail:
        line_no, raw = damaged
        if line_no == 1:
            raise ForeignFileError(f"{where} is not a complete sarl rating session: its header line is cut "
                                   f"short: {_preview(raw)}")
        raise DamagedSessionError(
            f"{where} line {line_no} (the last line) is damaged -- a write cut short?: {_preview(raw)}. "
            f"Nothing was changed and nothing more will be appended until you decide: keep the file as it is "
            f"(read-only), or call sarl_lib.sessions.repair_tail({str(where)!r}) to move the damaged line into "
            f"a side file and resume after the last intact rating",
            path=path, line_no=line_no, trailing=True)
    if not records:
        raise ForeignFileError(f"{where} is not a complete sarl rating session: its header line is cut short")
    header = _parse_header(records[0][1], where)
    events = _parse_events(records[1:], header, where)
    return Contents(header, tuple(events), intact, damaged)


def _preview(raw: bytes, n: int = 80) -> str:
    text = raw.decode("utf-8", errors="replace")
    return repr(text if len(text) <= n else text[:n] + "...")


def _parse_header(obj: Any, where: str) -> Header:
    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        marker = obj.get("format") if isinstance(obj, dict) else type(obj).__name__
        raise ForeignFileError(f"{where} is not a sarl rating session: line 1 has format={marker!r}, "
                               f"expected {FORMAT!r}")
    if obj.get("version") != VERSION:
        raise SessionError(f"{where} is a sarl rating session of format version {obj.get('version')!r}; "
                           f"this sarl reads version {VERSION} only")
    missing = [k for k in _HEADER_KEYS if k not in obj]
    unknown = sorted(set(obj) - set(_HEADER_KEYS))
    if missing or unknown:
        raise SessionError(f"{where} line 1 (header): " + "; ".join(
            ([f"missing key(s) {', '.join(missing)}"] if missing else [])
            + ([f"unknown key(s) {', '.join(unknown)}"] if unknown else [])))
    if not isinstance(obj["session"], str) or not NAME_PATTERN.match(obj["session"]):
        raise SessionError(f"{where} line 1 (header): invalid session name {obj['session']!r}")
    if obj["protocol"] not in MANUAL_PROTOCOLS and obj["protocol"] != "custom":
        raise SessionError(f"{where} line 1 (header): unknown protocol {obj['protocol']!r}; expected one of "
                           f"{', '.join(MANUAL_PROTOCOLS)} or 'custom'")
    scale = obj["scale"]
    if not isinstance(scale, dict) or set(scale) != {"low", "high", "step"}:
        raise SessionError(f"{where} line 1 (header): scale must have keys low, high, step; got {scale!r}")
    try:
        scale = RatingScale(**scale)
    except SessionError as exc:
        raise SessionError(f"{where} line 1 (header): {exc}") from None
    header = Header(session=obj["session"], protocol=obj["protocol"], seed=obj["seed"], scale=scale,
                    config=obj["config"], created=obj["created"], sarl_version=obj["sarl_version"])
    try:
        cfg = header.learner_config()
    except (ValueError, TypeError) as exc:
        raise SessionError(f"{where} line 1 (header): the session's config fails validation: {exc}") from None
    # A session must spell out its whole config: a key left to a default would change meaning if the
    # default changed, and the replay would silently diverge.
    stored, complete = flatten(obj["config"]), flatten(cfg.to_dict())
    missing = sorted(set(complete) - set(stored))
    if missing:
        raise SessionError(f"{where} line 1 (header): the session's config fails validation: missing key(s) "
                           f"{', '.join(missing)}")
    if isinstance(obj["seed"], bool) or not isinstance(obj["seed"], int) or obj["seed"] != cfg.seed:
        raise SessionError(f"{where} line 1 (header): seed {obj['seed']!r} does not match the config's seed "
                           f"{cfg.seed!r}")
    if cfg.reward == "true":
        raise SessionError(f"{where} line 1 (header): reward 'true' asks no queries; it is not a rating session")
    return header


def _parse_events(records: list[tuple[int, Any]], header: Header, where: str) -> list[Event]:
    events: list[Event] = []
    stack: list[RateEvent] = []
    for line_no, obj in records:
        bad = f"{where} line {line_no}"
        if not isinstance(obj, dict) or obj.get("event") not in _EVENT_KEYS:
            kind = obj.get("event") if isinstance(obj, dict) else type(obj).__name__
            raise SessionError(f"{bad}: unknown event {kind!r}; expected one of {', '.join(_EVENT_KEYS)}")
        keys = _EVENT_KEYS[obj["event"]]
        if set(obj) != set(keys):
            missing, unknown = sorted(set(keys) - set(obj)), sorted(set(obj) - set(keys))
            raise SessionError(f"{bad} ({obj['event']} event): missing key(s) {missing}, unknown key(s) {unknown}")
        if obj["n"] != len(events) + 1:
            raise SessionError(f"{bad}: event number n={obj['n']!r}, expected {len(events) + 1} "
                               f"(events must be numbered 1, 2, ... in file order)")
        if obj["event"] == "rate":
            e = _parse_rate(obj, header, len(stack), bad)
            stack.append(e)
        elif obj["event"] == "undo":
            if not stack:
                raise SessionError(f"{bad}: undo event but no rating is in effect")
            if obj["undoes"] != stack[-1].n or obj["query"] != stack[-1].query:
                raise SessionError(f"{bad}: undo of event {obj['undoes']!r} (query {obj['query']!r}), but the "
                                   f"latest rating in effect is event {stack[-1].n} (query {stack[-1].query})")
            e = UndoEvent(n=obj["n"], undoes=obj["undoes"], query=obj["query"], reason=str(obj["reason"]),
                          time=obj["time"])
            stack.pop()
        else:
            e = _parse_done(obj, len(stack), bad)
        events.append(e)
    return events


def _parse_rate(obj: dict[str, Any], header: Header, n_effective: int, bad: str) -> RateEvent:
    for key in ("query", "rollout", "iteration"):
        if isinstance(obj[key], bool) or not isinstance(obj[key], int) or obj[key] < 0:
            raise SessionError(f"{bad}: {key} must be an integer >= 0; got {obj[key]!r}")
    if obj["segment"] is not None and (isinstance(obj["segment"], bool) or obj["segment"] not in (0, 1, 2, 3)):
        raise SessionError(f"{bad}: segment must be null or 0..3; got {obj['segment']!r}")
    if obj["query"] != n_effective:
        raise SessionError(f"{bad}: rating for query {obj['query']}, but {n_effective} rating(s) are in effect, "
                           f"so the pending query was {n_effective}")
    try:
        rating = header.scale.check(obj["rating"])
    except SessionError as exc:
        raise SessionError(f"{bad}: {exc}") from None
    return RateEvent(n=obj["n"], query=obj["query"], rollout=obj["rollout"], segment=obj["segment"],
                     iteration=obj["iteration"], rating=rating, time=obj["time"])


def _parse_done(obj: dict[str, Any], n_effective: int, bad: str) -> DoneEvent:
    if obj["n_queries"] != n_effective:
        raise SessionError(f"{bad}: done event with n_queries={obj['n_queries']!r}, but {n_effective} rating(s) "
                           f"are in effect")
    for key in ("viapoint_distance", "viaplane_sse"):
        if isinstance(obj[key], bool) or not isinstance(obj[key], (int, float)):
            raise SessionError(f"{bad}: {key} must be a number; got {obj[key]!r}")
    return DoneEvent(n=obj["n"], n_queries=obj["n_queries"], viapoint_distance=float(obj["viapoint_distance"]),
                     viaplane_sse=float(obj["viaplane_sse"]), time=obj["time"])


# -- writing ---------------------------------------------------------------------------------------------------
_OPEN: "weakref.WeakValueDictionary[Path, Session]" = weakref.WeakValueDictionary()


class Session:
    """An open rating session: its validated contents, and (unless read-only) the right to append.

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
    def create(cls, path: str | os.PathLike, config, *, protocol: str = "custom",
               scale: RatingScale = RatingScale()) -> "Session":
        """Start a new session file at ``path`` for ``config`` (a LearnerConfig); refuses to overwrite."""
        from sarl_lib.learner import LearnerConfig

        path = Path(path)
        name = check_name(path.name[:-len(".jsonl")] if path.name.endswith(".jsonl") else path.name)
        if not isinstance(config, LearnerConfig):
            raise SessionError(f"config must be a LearnerConfig; got {type(config).__name__}")
        if config.reward == "true":
            raise SessionError("reward 'true' asks no queries: there is nothing to rate")
        if protocol not in MANUAL_PROTOCOLS and protocol != "custom":
            raise SessionError(f"unknown protocol {protocol!r}; use one of {', '.join(MANUAL_PROTOCOLS)} or 'custom'")
        header = Header(session=name, protocol=protocol, seed=config.seed, scale=scale, config=config.to_dict(),
                        created=_now(), sarl_version=_sarl_version())
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND, 0o644)
        except FileExistsError:
            raise SessionError(f"a session already exists at {paths.relative(path)}; open it to resume, or "
                               f"choose another name") from None
        try:
            _lock(fd, path)
            _write_all(fd, _dumps(header.to_json()))
            _fsync_dir(path.parent)
        except BaseException:
            os.close(fd)
            raise
        contents = read_session(path)
        return cls._register(cls(path, contents, fd))

    @classmethod
    def open(cls, path: str | os.PathLike, *, readonly: bool = False) -> "Session":
        """Open an existing session to resume it (or, ``readonly``, only to read it).

        A read-only session may have a damaged last line (shown in :attr:`damaged_tail`); a writable one
        may not (:class:`DamagedSessionError`).
        """
        path = Path(path)
        if readonly:
            return cls(path, read_session(path, allow_damaged_tail=True), None)
        if not path.exists():
            raise SessionError(f"no rating session at {paths.relative(path)}")
        previous = _OPEN.get(path.resolve())
        if previous is not None:
            previous._supersede()
        fd = os.open(path, os.O_WRONLY | os.O_APPEND)
        try:
            _lock(fd, path)
            contents = read_session(path)  # read under the lock
        except BaseException:
            os.close(fd)
            raise
        return cls._register(cls(path, contents, fd))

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
    def effective(self) -> list[RateEvent]:
        """The ratings in effect (rate events minus the undone ones), in order."""
        return effective_ratings(self.events)

    @property
    def ratings(self) -> list[float]:
        """The effective ratings' values, in query order (what :meth:`Learner.replay` takes)."""
        return [e.rating for e in self.effective]

    @property
    def done(self) -> DoneEvent | None:
        """The done event, if the session finished and nothing was undone since."""
        return final_done(self.events)

    def learner_config(self):
        return self.header.learner_config()

    # -- appending -----------------------------------------------------------------------------------------
    def log_rating(self, query: dict[str, Any], rating: Any) -> RateEvent:
        """Append (and fsync) the rating of ``query`` (a :meth:`Query.describe` dict) before returning.

        Refuses a rating that is not a finite number within the session's scale, or a query that is not
        the pending one (its index must equal the number of ratings in effect).
        """
        value = self.header.scale.check(rating)
        expected = len(self.effective)
        if query.get("query") != expected:
            raise SessionError(f"the rating answers query {query.get('query')!r}, but the pending query is "
                               f"{expected}")
        event = RateEvent(n=len(self.events) + 1, query=query["query"], rollout=int(query["rollout"]),
                          segment=query["segment"], iteration=int(query["iteration"]), rating=value, time=_now())
        self._append(event, {k: getattr(event, k) for k in _EVENT_KEYS["rate"]})
        return event

    def log_undo(self, reason: str = "expert") -> UndoEvent:
        """Append (and fsync) an undo of the latest rating in effect; refuses when there is none."""
        effective = self.effective
        if not effective:
            raise SessionError("nothing to undo: no rating is in effect")
        last = effective[-1]
        event = UndoEvent(n=len(self.events) + 1, undoes=last.n, query=last.query, reason=str(reason), time=_now())
        self._append(event, {k: getattr(event, k) for k in _EVENT_KEYS["undo"]})
        return event

    def log_done(self, n_queries: int, viapoint_distance: float, viaplane_sse: float) -> DoneEvent:
        """Append (and fsync) that the learner finished, with the results shown to the expert."""
        if n_queries != len(self.effective):
            raise SessionError(f"done with {n_queries} queries, but {len(self.effective)} rating(s) are in effect")
        event = DoneEvent(n=len(self.events) + 1, n_queries=int(n_queries),
                          viapoint_distance=float(viapoint_distance), viaplane_sse=float(viaplane_sse), time=_now())
        self._append(event, {k: getattr(event, k) for k in _EVENT_KEYS["done"]})
        return event

    def _append(self, event: Event, record: dict[str, Any]) -> None:
        if self._superseded:
            raise SessionError(f"this window's session {self.name!r} was reopened elsewhere in this kernel; "
                               f"use the newest rating window (nothing was written)")
        if self._fd is None:
            raise SessionError(f"session {self.name!r} is open read-only (nothing was written)")
        size = os.fstat(self._fd).st_size
        if size != self._size:
            raise SessionError(f"{paths.relative(self.path)} changed on disk since it was read ({self._size} -> "
                               f"{size} bytes); nothing was written. Reopen the session")
        line = _dumps(record)
        _write_all(self._fd, line)
        self._size += len(line)
        self.events.append(event)

    def close(self) -> None:
        """Release the file and its lock (idempotent). The log on disk is complete after every append."""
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
        return (f"Session({self.name!r}, protocol={self.header.protocol!r}, {len(self.effective)} rating(s) in "
                f"effect, {len(self.events)} event(s), {mode})")


def _lock(fd: int, path: Path) -> None:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise SessionError(f"{paths.relative(path)} is open for rating in another process (another kernel or "
                           f"notebook); close that one first") from None


def _write_all(fd: int, data: bytes) -> None:
    """Write ``data`` with one ``write`` call (a short write is an error) and fsync it."""
    written = os.write(fd, data)
    if written != len(data):  # pragma: no cover - disk full or similar
        raise OSError(f"short write to the rating log ({written} of {len(data)} bytes)")
    os.fsync(fd)


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def repair_tail(path: str | os.PathLike) -> Path:
    """Move a damaged last line of session ``path`` into a side file; return the side file's path.

    This is the explicit decision the refusal asks for: the damaged bytes are first written (and fsynced)
    to ``<path>.damaged-<UTC time>``, then the log is cut back to the end of its last intact line. The
    intact lines are not touched. Refuses when the last line is not damaged or an earlier line is.
    """
    path = Path(path)
    contents = read_session(path, allow_damaged_tail=True)
    if contents.damaged_tail is None:
        raise SessionError(f"{paths.relative(path)} has no damaged last line; nothing to repair")
    line_no, raw = contents.damaged_tail
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")
    side = path.with_name(f"{path.name}.damaged-{stamp}")
    fd = os.open(side, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    try:
        _write_all(fd, raw)
    finally:
        os.close(fd)
    fd = os.open(path, os.O_WRONLY)
    try:
        _lock(fd, path)
        os.ftruncate(fd, contents.size)
        os.fsync(fd)
    finally:
        os.close(fd)
    _fsync_dir(path.parent)
    return side


# -- replay and results --------------------------------------------------------------------------------------
def one_blas_thread():
    """Context in which BLAS runs one thread, whatever the environment says.

    The learner's numbers depend (at the last bits, amplified by the hyperparameter search to about 1e-5)
    on the number of BLAS threads, so a session rated in a kernel with two threads would replay differently
    in a process with one. Everything that runs a session's learner -- the rating window, :func:`replay`,
    :func:`session_results` -- runs it inside this context (as the trial workers of
    :mod:`sarl_lib.experiments` do).
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1)


def _check_queries(asked: list[dict[str, Any]], effective: list[RateEvent], where: str) -> None:
    for event, q in zip(effective, asked):
        if not event.same_query(q):
            raise ReplayMismatchError(
                f"{where}: replay diverged at query {event.query}: the log rated {event.describe()}, but the "
                f"learner now asks rollout {q.get('rollout')}, segment {q.get('segment')}, iteration "
                f"{q.get('iteration')}. The session was recorded with a different configuration or code version")


def replay(session: Session):
    """The learner of ``session`` after its effective ratings (:meth:`Learner.replay`), queries checked.

    Raises :class:`ReplayMismatchError` if a replayed query is not the recorded one (or the learner refuses
    the ratings). An unfinished session is fine: the returned learner has its next query pending.
    """
    from sarl_lib.learner import Learner

    where = paths.relative(session.path)
    effective = session.effective
    try:
        with one_blas_thread():
            learner = Learner.replay(session.learner_config(), [e.rating for e in effective])
    except ValueError as exc:
        raise ReplayMismatchError(f"{where}: the recorded ratings do not fit this learner: {exc}") from None
    asked = [e for e in learner.events if e.get("event") == "ask"]
    _check_queries(asked, effective, where)
    return learner


def session_results(path: str | os.PathLike):
    """Replay the recorded session at ``path`` headless and return its :class:`~sarl_lib.learner.TrialResult`.

    The replay drives :func:`~sarl_lib.learner.run_trial` with a :class:`~sarl_lib.experts.ReplayExpert`
    of the effective ratings (thesis 6-1-2 human-expert runs, Tables 6-3, 6-5, 6-7). Refuses a damaged or
    foreign file, an unfinished session (:class:`IncompleteSessionError`), and a replay whose queries differ
    from the recorded ones (:class:`ReplayMismatchError`); warns (:class:`ReplayResultWarning`) if the
    results differ from those recorded in the done event.
    """
    from sarl_lib.experts import ReplayExpert
    from sarl_lib.learner import run_trial

    path = Path(path)
    where = paths.relative(path)
    contents = read_session(path)
    effective = contents.effective
    done = final_done(contents.events)
    expert = _CheckingReplayExpert(effective, where)
    try:
        with one_blas_thread():
            result = run_trial(contents.header.learner_config(), expert)
    except _OutOfRatings as exc:
        raise IncompleteSessionError(
            f"{where} is unfinished: it has {len(effective)} rating(s) in effect and the learner then asks "
            f"query {exc.query_index} (iteration {exc.iteration}); finish it in the rating notebook") from None
    if expert.position != len(effective):
        raise ReplayMismatchError(f"{where}: the learner finished after {expert.position} queries but the log has "
                                  f"{len(effective)} ratings in effect")
    if done is not None:
        _compare_done(done, result, where)
    return result


class _OutOfRatings(Exception):
    def __init__(self, query) -> None:
        super().__init__(query.index)
        self.query_index, self.iteration = query.index, query.iteration


class _CheckingReplayExpert:
    """A :class:`~sarl_lib.experts.ReplayExpert` that also checks each query is the recorded one."""

    def __init__(self, effective: list[RateEvent], where: str) -> None:
        from sarl_lib.experts import ReplayExpert

        self.inner = ReplayExpert([e.rating for e in effective])
        self.effective, self.where = effective, where

    @property
    def position(self) -> int:
        return self.inner.position

    def rate(self, query, *, rng=None) -> float:
        if self.inner.position >= len(self.effective):
            raise _OutOfRatings(query)
        _check_queries([query.describe()], [self.effective[self.inner.position]], self.where)
        return self.inner.rate(query, rng=rng)


def _compare_done(done: DoneEvent, result, where: str) -> None:
    pairs = {"n_queries": (done.n_queries, result.n_queries),
             "viapoint_distance": (done.viapoint_distance, result.viapoint_distance),
             "viaplane_sse": (done.viaplane_sse, result.viaplane_sse)}
    off = {k: v for k, v in pairs.items() if not math.isclose(v[0], v[1], rel_tol=1e-6, abs_tol=1e-12)}
    if off:
        warnings.warn(f"{where}: the replay's results differ from the recorded ones: " + ", ".join(
            f"{k} recorded {a!r}, replayed {b!r}" for k, (a, b) in off.items()), ReplayResultWarning, stacklevel=3)


def results_summary(result) -> dict[str, Any]:
    """The chapter-6 measures of one session as plain JSON types (thesis Tables 6-3, 6-5, 6-7)."""
    per_segment: dict[str, int] = {}
    for q in result.queries:
        key = "whole" if q["segment"] is None else f"segment {q['segment'] + 1}"
        per_segment[key] = per_segment.get(key, 0) + 1
    return {
        "viapoint_distance": float(result.viapoint_distance),
        "viaplane_sse": float(result.viaplane_sse),
        "n_initial_queries": int(result.n_initial_queries),
        "n_queries": int(result.n_queries),
        "n_queries_after_initial": int(result.n_queries - result.n_initial_queries),
        "n_rollouts": int(result.n_rollouts),
        "queries_per_segment": per_segment,
    }


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a.b": value}`` for nested dicts (config comparisons name the dotted key)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out
