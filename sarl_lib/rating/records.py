"""The records of a rating session file.

Its header, its events, the rating scale, the errors (thesis 6-1-2).

The file format is described in :mod:`sarl_lib.rating.sessions`; this module holds the values one line of it
becomes, and the pure functions over them (the ratings in effect, the final done event, session names).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import os
import re
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any, Iterable

from sarl_lib import paths
from sarl_lib.learner import LearnerConfig

FORMAT = "sarl-rating-session"
#: The format version this module writes (4: ``compare`` events and the ``seconds`` of every answer; 3:
#: volunteered ratings, ``volunteer`` events). A session keeps the version it was created with: events
#: appended to an older file are written in its version (no ``seconds``).
VERSION = 4
#: Allowed session names (they become file names): letters, digits, ``_ . -``; no leading dot.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")

#: Header keys of format version 1 (no rater) and of the current version (2: the header names its rater).
_HEADER_KEYS_V1 = (
    "format",
    "version",
    "session",
    "protocol",
    "seed",
    "scale",
    "config",
    "created",
    "sarl_version",
)
_HEADER_KEYS = _HEADER_KEYS_V1 + ("rater",)
#: The format versions this module reads.
READS = (1, 2, 3, 4)
#: The first format version whose answers carry ``seconds`` and which has ``compare`` events.
TIMED = 4
_EVENT_KEYS = {
    "rate": ("n", "event", "query", "rollout", "segment", "iteration", "rating", "time"),
    "compare": (
        "n",
        "event",
        "query",
        "rollout",
        "other",
        "segment",
        "iteration",
        "answer",
        "seconds",
        "time",
    ),
    "volunteer": ("n", "event", "query", "rollout", "segment", "rating", "time"),
    "undo": ("n", "event", "undoes", "query", "reason", "time"),
    "done": ("n", "event", "n_queries", "viapoint_distance", "viaplane_sse", "time"),
}
#: The rate event's keys from format version :data:`TIMED` on.
_RATE_KEYS_TIMED = _EVENT_KEYS["rate"] + ("seconds",)
#: The answers of a comparison query (:data:`sarl_lib.experts.ANSWERS`): A better, B better, about equal.
COMPARISON_ANSWERS = ("a", "b", "tie")


def event_keys(event: str, version: int) -> tuple[str, ...]:
    """The keys of an ``event`` line in a file of format ``version``."""
    return _RATE_KEYS_TIMED if event == "rate" and version >= TIMED else _EVENT_KEYS[event]


def check_seconds(seconds: Any) -> float | None:
    """``seconds`` (the time from the query fully drawn to the answer) as a float, or None (not measured).

    A :class:`SessionError` naming it unless None or a finite number >= 0."""
    if seconds is None:
        return None
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) and not _is_numpy_number(seconds):
        raise SessionError(f"seconds must be a number or null; got {seconds!r}")
    value = float(seconds)
    if not math.isfinite(value) or value < 0:
        raise SessionError(f"seconds must be a finite number >= 0; got {value!r}")
    return value


# -- errors -------------------------------------------------------------------------------------------
class SessionError(ValueError):
    """A rating session file or a request to it is refused.

    The message says why and what to do.
    """


class ForeignFileError(SessionError):
    """The file is not a sarl rating session.

    Wrong marker, not JSON, not a header.
    """


class DamagedSessionError(SessionError):
    """The file is a session but a line is damaged.

    Nothing was changed.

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
    """The session's ratings end before the learner has finished.

    It is still being recorded.
    """


class ReplayMismatchError(SessionError):
    """Replaying the session asks other queries than the recorded ones.

    The config or the code changed.
    """


class ReplayResultWarning(UserWarning):
    """A replay finished, but its results differ from the recorded ones.

    Beyond a relative 1e-6.
    """


# -- the records -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RatingScale:
    """The rating scale the expert uses.

    The thesis's human scale: about 0 = bad ... 10 = good, one decimal.
    """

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
        """``rating`` as a float, if finite and within the scale.

        Otherwise a :class:`SessionError` naming it.
        """
        if isinstance(rating, bool) or not isinstance(rating, (int, float)) and not _is_numpy_number(rating):
            raise SessionError(f"a rating must be a number; got {rating!r}")
        value = float(rating)
        if not math.isfinite(value):
            raise SessionError(f"a rating must be a finite number; got {value!r}")
        if not self.low <= value <= self.high:
            raise SessionError(f"rating {value!r} is outside the scale {self.low:g} ... {self.high:g}")
        return value


#: The thesis's human scale, the default of every new session.
DEFAULT_SCALE = RatingScale()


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
    rater: str = ""
    format: str = FORMAT
    version: int = VERSION

    def learner_config(self):
        """The session's :class:`~sarl_lib.learner.LearnerConfig` (validated)."""
        return LearnerConfig.from_dict(self.config)

    def to_json(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in (_HEADER_KEYS if self.version >= 2 else _HEADER_KEYS_V1)}
        d["scale"] = dataclasses.asdict(self.scale)
        return d


@dataclass(frozen=True)
class RateEvent:
    """The expert rated query ``query`` with ``rating``.

    Rollout ``rollout``, ``segment`` or None = whole.
    """

    n: int
    query: int
    rollout: int
    segment: int | None
    iteration: int
    rating: float
    time: str
    event: str = "rate"
    #: seconds from the query fully drawn to the answer (None: not measured, format version < 4)
    seconds: float | None = None

    @property
    def kind(self) -> str:
        return "rating"

    @property
    def value(self) -> float:
        """What :meth:`Learner.replay` takes for this answer: the rating."""
        return self.rating

    def same_query(self, q: dict[str, Any]) -> bool:
        """True when ``q`` (a :meth:`Query.describe` dict) is the query this rating answered."""
        return q.get("kind", "rating") == "rating" and (
            q.get("query"),
            q.get("rollout"),
            q.get("segment"),
            q.get("iteration"),
        ) == (
            self.query,
            self.rollout,
            self.segment,
            self.iteration,
        )

    def describe(self) -> str:
        what = "whole trajectory" if self.segment is None else f"segment {self.segment + 1}"
        return f"query {self.query} (rollout {self.rollout}, {what}, iteration {self.iteration})"


@dataclass(frozen=True)
class CompareEvent:
    """The expert answered comparison query ``query``: ``answer`` "a" (A better), "b" or "tie" (about equal).

    A is rollout ``rollout``, B rollout ``other`` (never the same), ``segment`` or None = whole trajectory;
    ``seconds`` from the query fully drawn to the answer (None: not measured). Format version 4.
    """

    n: int
    query: int
    rollout: int
    other: int
    segment: int | None
    iteration: int
    answer: str
    seconds: float | None
    time: str
    event: str = "compare"

    @property
    def kind(self) -> str:
        return "comparison"

    @property
    def value(self) -> str:
        """What :meth:`Learner.replay` takes for this answer: "a", "b" or "tie"."""
        return self.answer

    @property
    def rating(self) -> float:
        """NaN: a comparison has no rating (as :attr:`sarl_lib.records.RatedQuery.rating`)."""
        return math.nan

    def same_query(self, q: dict[str, Any]) -> bool:
        """True when ``q`` (a :meth:`Query.describe` dict) is the comparison this event answered."""
        return q.get("kind") == "comparison" and (
            q.get("query"),
            q.get("rollout"),
            q.get("other"),
            q.get("segment"),
            q.get("iteration"),
        ) == (self.query, self.rollout, self.other, self.segment, self.iteration)

    def describe(self) -> str:
        what = "whole trajectories" if self.segment is None else f"segment {self.segment + 1}"
        return (
            f"query {self.query} (comparison of rollouts {self.rollout} and {self.other}, {what}, "
            f"iteration {self.iteration})"
        )


@dataclass(frozen=True)
class VolunteerEvent:
    """The expert volunteered a rating while query ``query`` was pending.

    ``rating`` for ``segment`` of rollout ``rollout`` (:meth:`~sarl_lib.learner.Learner.volunteer`; the query
    stays pending).
    """

    n: int
    query: int
    rollout: int
    segment: int | None
    rating: float
    time: str
    event: str = "volunteer"

    def learner_event(self) -> dict[str, Any]:
        """The learner's ``volunteer`` event of this rating (what :meth:`Learner.replay` takes)."""
        return {
            "event": "volunteer",
            "query": self.query,
            "rollout": self.rollout,
            "segment": self.segment,
            "rating": self.rating,
        }

    def describe(self) -> str:
        what = "whole trajectory" if self.segment is None else f"segment {self.segment + 1}"
        return f"volunteered rating of rollout {self.rollout} ({what}) at query {self.query}"


@dataclass(frozen=True)
class UndoEvent:
    """Rating event ``undoes`` is taken back.

    A rate or a volunteer event, made at query ``query``.
    """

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


Event = RateEvent | CompareEvent | VolunteerEvent | UndoEvent | DoneEvent
#: An answer to a query: a rating or a comparison.
Answer = RateEvent | CompareEvent


def in_effect(events: Iterable[Event]) -> list[RateEvent | CompareEvent | VolunteerEvent]:
    """The rate, compare and volunteer events still in effect.

    Every undo takes back the latest one (pure; events in file order).
    """
    stack: list[RateEvent | CompareEvent | VolunteerEvent] = []
    for e in events:
        if isinstance(e, (RateEvent, CompareEvent, VolunteerEvent)):
            stack.append(e)
        elif isinstance(e, UndoEvent):
            stack.pop()
    return stack


def effective_ratings(events: Iterable[Event]) -> list[Answer]:
    """The answers (rate and compare events) still in effect, one per query answered.

    In order (:func:`in_effect`).
    """
    return [e for e in in_effect(events) if isinstance(e, (RateEvent, CompareEvent))]


def effective_volunteered(events: Iterable[Event]) -> list[VolunteerEvent]:
    """The volunteer events still in effect (:func:`in_effect`), in order."""
    return [e for e in in_effect(events) if isinstance(e, VolunteerEvent)]


def final_done(events: Iterable[Event]) -> DoneEvent | None:
    """The done event that still holds, or None.

    No rating or undo after it.
    """
    last = None
    for e in events:
        last = e if isinstance(e, DoneEvent) else None
    return last


# -- paths ---------------------------------------------------------------------------------------------------
def display_path(path: Path) -> str:
    """``path`` for messages, relative to the repository when inside it.

    The last component is never resolved (a symbolic link is named, not its target).
    """
    path = Path(path)
    parent = paths.relative(path.parent)
    return path.name if parent == "." else f"{parent}/{path.name}"


def check_rater(rater: Any) -> str:
    """``rater`` if it names a rater.

    A string of at most 100 printable characters; "" = not named.
    """
    if not isinstance(rater, str) or len(rater) > 100 or not rater.isprintable():
        raise SessionError(f"a rater must be a name of at most 100 printable characters; got {rater!r}")
    return rater.strip()


def check_name(name: str) -> str:
    """``name`` if it is a valid session name.

    It becomes ``<name>.jsonl``; otherwise a :class:`SessionError`.
    """
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name) or name.endswith(".jsonl"):
        raise SessionError(
            f"invalid session name {name!r}: use 1-100 letters, digits, '_', '.', '-', starting with a "
            "letter or digit, without the .jsonl extension"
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
