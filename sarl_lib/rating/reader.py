"""Reading and validating a session file; never modifies it.

Damaged or foreign files are refused by name.
"""

from __future__ import annotations

import errno
import json
import math
import os
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sarl_lib import files
from sarl_lib.rating.records import (
    _EVENT_KEYS,
    _HEADER_KEYS,
    _HEADER_KEYS_V1,
    COMPARISON_ANSWERS,
    FORMAT,
    NAME_PATTERN,
    READS,
    TIMED,
    CompareEvent,
    DamagedSessionError,
    DoneEvent,
    Event,
    ForeignFileError,
    Header,
    RateEvent,
    RatingScale,
    SessionError,
    UndoEvent,
    VolunteerEvent,
    check_rater,
    check_seconds,
    display_path,
    effective_ratings,
    effective_volunteered,
    event_keys,
)
from sarl_lib.thesis import MANUAL_PROTOCOLS


def _reject_constant(token: str) -> float:
    raise ValueError(f"{token} is not allowed (JSON has no NaN or infinity)")


def _loads(text: str) -> Any:
    return json.loads(text, parse_constant=_reject_constant)


def _dumps(obj: dict[str, Any]) -> bytes:
    """One log line: strict JSON (the library's one converter), one line, newline-terminated."""
    return files.dumps(obj, indent=None).encode("utf-8")


#: Flags every session file is opened with: never follow a symlink, never block on a FIFO.
OPEN_FLAGS = os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)


def refuse_irregular(path: Path) -> None:
    """A :class:`SessionError` naming ``path`` unless it is a regular file.

    ``lstat``: a symlink is refused, not followed; a directory or FIFO is refused, not read. A missing file is
    reported as such.
    """
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        raise SessionError(f"no rating session at {display_path(path)}") from None
    if not stat.S_ISREG(mode):
        raise SessionError(
            f"{display_path(path)} is {_kind(mode)}, not a regular file: refused (a session "
            f"file is never followed or read through anything but a regular file)"
        )


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISLNK, "a symbolic link"),
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def open_regular(path: Path, flags: int) -> int:
    """``os.open(path, flags)`` of a regular file only.

    Refused by name (:func:`refuse_irregular`) before it is opened, and checked again on the open descriptor
    (``fstat``), so a file swapped in between is refused.
    """
    refuse_irregular(path)
    try:
        fd = os.open(path, flags | OPEN_FLAGS)
    except OSError as exc:
        if exc.errno in (errno.ELOOP, errno.ENXIO, errno.EISDIR):
            raise SessionError(
                f"{display_path(path)} is not a regular file: refused ({exc.strerror})"
            ) from None
        raise
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise SessionError(f"{display_path(path)} is not a regular file: refused")
    return fd


def read_regular(path: Path) -> bytes:
    """The bytes of the regular file ``path``.

    Via :func:`open_regular`; never follows a symlink or reads a FIFO.
    """
    fd = open_regular(path, os.O_RDONLY)
    try:
        chunks = []
        while chunk := os.read(fd, 1 << 20):
            chunks.append(chunk)
        return b"".join(chunks)
    finally:
        os.close(fd)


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
    def effective(self) -> list[RateEvent | CompareEvent]:
        return effective_ratings(self.events)

    @property
    def volunteered(self) -> list[VolunteerEvent]:
        return effective_volunteered(self.events)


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
    data = read_regular(path)
    where = display_path(path)
    if not data:
        raise ForeignFileError(
            f"{where} is empty: not a sarl rating session (no header line). Sessions are "
            f"created atomically now; an empty file is left by an older version killed while "
            f"creating it: delete it to use the name"
        )
    records, damaged, intact = _split_lines(data, where, path)
    if damaged is not None and not allow_damaged_tail:
        _refuse_damaged_tail(damaged, where, path)
    if not records:
        raise ForeignFileError(f"{where} is not a complete sarl rating session: its header line is cut short")
    header = _parse_header(records[0][1], where)
    if path.name != f"{header.session}.jsonl":
        raise SessionError(
            f"{where}: the file name says session {path.name.removesuffix('.jsonl')!r}, but its "
            f"header (line 1) says {header.session!r}; a session file is named after its session "
            f"(a copied or renamed file is refused)"
        )
    events = _parse_events(records[1:], header, where)
    return Contents(header, tuple(events), intact, damaged)


def _split_lines(
    data: bytes, where: str, path: Path
) -> tuple[list[tuple[int, Any]], tuple[int, bytes] | None, int]:
    """The complete lines' JSON records, the damaged last line, the intact size.

    Records are ``(line number, object)``; the damaged last line is None when there is none. A damaged line
    before the last one is refused.
    """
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
                raise ForeignFileError(
                    f"{where} is not a sarl rating session: line 1 is not a JSON header ({exc})"
                ) from None
            if i == len(complete) and not tail:
                damaged, intact = (i, raw), len(data) - len(raw) - 1
                break
            raise DamagedSessionError(
                f"{where} line {i} is not valid JSON ({exc}): {_preview(raw)}. The file was not changed; "
                f"a damaged line inside the log must be repaired by hand (the lines after it are intact)",
                path=path,
                line_no=i,
                trailing=False,
            ) from None
    return records, damaged, intact


def _refuse_damaged_tail(damaged: tuple[int, bytes], where: str, path: Path) -> None:
    line_no, raw = damaged
    if line_no == 1:
        raise ForeignFileError(
            f"{where} is not a complete sarl rating session: its header line is cut short: {_preview(raw)}"
        )
    raise DamagedSessionError(
        f"{where} line {line_no} (the last line) is damaged -- a write cut short?: {_preview(raw)}. "
        f"Nothing was changed and nothing more will be appended until you decide: keep the file as it is "
        f"(read-only), or call sarl_lib.rating.sessions.repair_tail({str(where)!r}) to move the damaged line "
        f"into a side file and resume after the last intact rating",
        path=path,
        line_no=line_no,
        trailing=True,
    )


def _preview(raw: bytes, n: int = 80) -> str:
    text = raw.decode("utf-8", errors="replace")
    return repr(text if len(text) <= n else text[:n] + "...")


def _check_header_keys(obj: dict[str, Any], where: str) -> None:
    version = obj.get("version")
    if type(version) is not int or version not in READS:
        raise SessionError(
            f"{where} is a sarl rating session of format version {version!r}; this sarl reads "
            f"versions {', '.join(map(str, READS))}"
        )
    keys = _HEADER_KEYS if version >= 2 else _HEADER_KEYS_V1
    missing = [k for k in keys if k not in obj]
    unknown = sorted(set(obj) - set(keys))
    if missing or unknown:
        raise SessionError(
            f"{where} line 1 (header): "
            + "; ".join(
                ([f"missing key(s) {', '.join(missing)}"] if missing else [])
                + ([f"unknown key(s) {', '.join(unknown)}"] if unknown else [])
            )
        )


def _parse_header(obj: Any, where: str) -> Header:
    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        marker = obj.get("format") if isinstance(obj, dict) else type(obj).__name__
        raise ForeignFileError(
            f"{where} is not a sarl rating session: line 1 has format={marker!r}, expected {FORMAT!r}"
        )
    _check_header_keys(obj, where)
    if not isinstance(obj["session"], str) or not NAME_PATTERN.fullmatch(obj["session"]):
        raise SessionError(f"{where} line 1 (header): invalid session name {obj['session']!r}")
    if obj["protocol"] not in MANUAL_PROTOCOLS and obj["protocol"] != "custom":
        raise SessionError(
            f"{where} line 1 (header): unknown protocol {obj['protocol']!r}; expected one of "
            f"{', '.join(MANUAL_PROTOCOLS)} or 'custom'"
        )
    scale = obj["scale"]
    if not isinstance(scale, dict) or set(scale) != {"low", "high", "step"}:
        raise SessionError(f"{where} line 1 (header): scale must have keys low, high, step; got {scale!r}")
    try:
        scale = RatingScale(**scale)
    except SessionError as exc:
        raise SessionError(f"{where} line 1 (header): {exc}") from None
    for key in ("created", "sarl_version"):
        if type(obj[key]) is not str:
            raise SessionError(f"{where} line 1 (header): {key} must be a string; got {obj[key]!r}")
    try:
        rater = check_rater(obj.get("rater", ""))
    except SessionError as exc:
        raise SessionError(f"{where} line 1 (header): {exc}") from None
    header = Header(
        session=obj["session"],
        protocol=obj["protocol"],
        seed=obj["seed"],
        scale=scale,
        config=obj["config"],
        created=obj["created"],
        sarl_version=obj["sarl_version"],
        rater=rater,
        version=obj["version"],
    )
    try:
        cfg = header.learner_config()
    except (ValueError, TypeError) as exc:
        raise SessionError(f"{where} line 1 (header): the session's config fails validation: {exc}") from None
    # A session must spell out its whole config: a key left to a default would change meaning if the
    # default changed, and the replay would silently diverge.
    stored, complete = flatten(obj["config"]), flatten(cfg.to_dict())
    missing = sorted(set(complete) - set(stored))
    if missing:
        raise SessionError(
            f"{where} line 1 (header): the session's config fails validation: missing key(s) "
            f"{', '.join(missing)}"
        )
    if isinstance(obj["seed"], bool) or not isinstance(obj["seed"], int) or obj["seed"] != cfg.seed:
        raise SessionError(
            f"{where} line 1 (header): seed {obj['seed']!r} does not match the config's seed {cfg.seed!r}"
        )
    if cfg.reward == "true":
        raise SessionError(
            f"{where} line 1 (header): reward 'true' asks no queries; it is not a rating session"
        )
    return header


def _parse_events(records: list[tuple[int, Any]], header: Header, where: str) -> list[Event]:
    events: list[Event] = []
    stack: list[RateEvent | CompareEvent | VolunteerEvent] = []  # in effect
    for line_no, obj in records:
        bad = f"{where} line {line_no}"
        if not isinstance(obj, dict) or obj.get("event") not in _EVENT_KEYS:
            kind = obj.get("event") if isinstance(obj, dict) else type(obj).__name__
            raise SessionError(f"{bad}: unknown event {kind!r}; expected one of {', '.join(_EVENT_KEYS)}")
        if obj["event"] == "compare" and header.version < TIMED:
            raise SessionError(
                f"{bad}: a compare event in a file of format version {header.version} (comparisons came "
                f"with version {TIMED})"
            )
        keys = event_keys(obj["event"], header.version)
        if set(obj) != set(keys):
            missing, unknown = sorted(set(keys) - set(obj)), sorted(set(obj) - set(keys))
            raise SessionError(
                f"{bad} ({obj['event']} event): missing key(s) {missing}, unknown key(s) {unknown}"
            )
        _check_types(obj, bad)
        if obj["n"] != len(events) + 1:
            raise SessionError(
                f"{bad}: event number n={obj['n']!r}, expected {len(events) + 1} "
                f"(events must be numbered 1, 2, ... in file order)"
            )
        n_rated = sum(isinstance(s, (RateEvent, CompareEvent)) for s in stack)
        if obj["event"] in ("rate", "volunteer"):
            e = (_parse_rate if obj["event"] == "rate" else _parse_volunteer)(obj, header, n_rated, bad)
            stack.append(e)
        elif obj["event"] == "compare":
            e = _parse_compare(obj, header, n_rated, bad)
            stack.append(e)
        elif obj["event"] == "undo":
            if not stack:
                raise SessionError(f"{bad}: undo event but no rating is in effect")
            if obj["undoes"] != stack[-1].n or obj["query"] != stack[-1].query:
                raise SessionError(
                    f"{bad}: undo of event {obj['undoes']!r} (query {obj['query']!r}), but the "
                    f"latest rating in effect is event {stack[-1].n} (query {stack[-1].query})"
                )
            e = UndoEvent(
                n=obj["n"], undoes=obj["undoes"], query=obj["query"], reason=obj["reason"], time=obj["time"]
            )
            stack.pop()
        else:
            e = _parse_done(obj, n_rated, bad)
        events.append(e)
    return events


#: The JSON type of every event field: int (not bool, not 1.0), str, or a number (int or float, not bool).
_TYPES = {
    "n": int,
    "query": int,
    "rollout": int,
    "iteration": int,
    "undoes": int,
    "n_queries": int,
    "other": int,
    "answer": str,
    "seconds": "seconds",
    "time": str,
    "reason": str,
    "event": str,
    "rating": "number",
    "viapoint_distance": "number",
    "viaplane_sse": "number",
    "segment": "segment",
}


def _check_types(obj: dict[str, Any], bad: str) -> None:
    """Refuse a field of the wrong JSON type, strictly.

    ``true`` or ``1.0`` is not an integer.
    """
    for key, value in obj.items():
        kind = _TYPES[key]
        if kind == "number":
            ok = type(value) in (int, float)
        elif kind == "segment":
            ok = value is None or type(value) is int
        elif kind == "seconds":
            ok = value is None or type(value) in (int, float)
        else:
            ok = type(value) is kind
        if not ok:
            want = {
                "number": "a number",
                "segment": "null or an integer 0..3",
                "seconds": "null or a number",
                int: "an integer",
                str: "a string",
            }[kind]
            raise SessionError(f"{bad}: {key} must be {want}; got {value!r}")


def _check_rating_fields(obj: dict[str, Any], header: Header, n_effective: int, bad: str) -> float:
    """The checks a rate and a volunteer event share.

    Returns the rating (on the session's scale).
    """
    for key in ("query", "rollout", "other", "iteration"):
        if key in obj and (isinstance(obj[key], bool) or not isinstance(obj[key], int) or obj[key] < 0):
            raise SessionError(f"{bad}: {key} must be an integer >= 0; got {obj[key]!r}")
    if obj["segment"] is not None and (
        isinstance(obj["segment"], bool) or obj["segment"] not in (0, 1, 2, 3)
    ):
        raise SessionError(f"{bad}: segment must be null or 0..3; got {obj['segment']!r}")
    if obj["query"] != n_effective:
        what = {"rate": "rating for", "compare": "comparison answering"}.get(
            obj["event"], "volunteered rating while"
        )
        raise SessionError(
            f"{bad}: {what} query {obj['query']}, but {n_effective} rating(s) are in effect, so the "
            f"pending query was {n_effective}"
        )
    try:
        check_seconds(obj.get("seconds"))
        return header.scale.check(obj["rating"]) if "rating" in obj else math.nan
    except SessionError as exc:
        raise SessionError(f"{bad}: {exc}") from None


def _parse_rate(obj: dict[str, Any], header: Header, n_effective: int, bad: str) -> RateEvent:
    rating = _check_rating_fields(obj, header, n_effective, bad)
    return RateEvent(
        seconds=check_seconds(obj.get("seconds")),
        n=obj["n"],
        query=obj["query"],
        rollout=obj["rollout"],
        segment=obj["segment"],
        iteration=obj["iteration"],
        rating=rating,
        time=obj["time"],
    )


def _parse_compare(obj: dict[str, Any], header: Header, n_effective: int, bad: str) -> CompareEvent:
    """A compare event (format version 4), checked: a comparison of two different rollouts, one answer."""
    _check_rating_fields(obj, header, n_effective, bad)
    if obj["rollout"] == obj["other"]:
        raise SessionError(
            f"{bad}: a comparison of rollout {obj['rollout']} with itself (rollout = other); a comparison "
            f"needs two different rollouts"
        )
    if obj["answer"] not in COMPARISON_ANSWERS:
        raise SessionError(
            f"{bad}: answer must be one of {', '.join(map(repr, COMPARISON_ANSWERS))}; got {obj['answer']!r}"
        )
    if header.learner_config().feedback == "ratings":
        raise SessionError(f"{bad}: a compare event in a session whose config asks ratings only (feedback)")
    return CompareEvent(
        n=obj["n"],
        query=obj["query"],
        rollout=obj["rollout"],
        other=obj["other"],
        segment=obj["segment"],
        iteration=obj["iteration"],
        answer=obj["answer"],
        seconds=check_seconds(obj["seconds"]),
        time=obj["time"],
    )


def _parse_volunteer(obj: dict[str, Any], header: Header, n_effective: int, bad: str) -> VolunteerEvent:
    if header.version < 3:
        raise SessionError(
            f"{bad}: a volunteer event in a file of format version {header.version} (volunteered "
            f"ratings came with version 3)"
        )
    rating = _check_rating_fields(obj, header, n_effective, bad)
    return VolunteerEvent(
        n=obj["n"],
        query=obj["query"],
        rollout=obj["rollout"],
        segment=obj["segment"],
        rating=rating,
        time=obj["time"],
    )


def _parse_done(obj: dict[str, Any], n_effective: int, bad: str) -> DoneEvent:
    if obj["n_queries"] != n_effective:
        raise SessionError(
            f"{bad}: done event with n_queries={obj['n_queries']!r}, but {n_effective} rating(s) "
            f"are in effect"
        )
    for key in ("viapoint_distance", "viaplane_sse"):
        if isinstance(obj[key], bool) or not isinstance(obj[key], (int, float)):
            raise SessionError(f"{bad}: {key} must be a number; got {obj[key]!r}")
    return DoneEvent(
        n=obj["n"],
        n_queries=obj["n_queries"],
        viapoint_distance=float(obj["viapoint_distance"]),
        viaplane_sse=float(obj["viaplane_sse"]),
        time=obj["time"],
    )


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a.b": value}`` for nested dicts (config comparisons name the dotted key)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out
