"""Human rating sessions: an append-only, fsynced JSON-lines log per session (thesis 6-1-2).

A session is its configuration, its seed and the sequence of ratings an expert gave. It lives in
``ratings/<session>.jsonl`` (:data:`sarl_lib.paths.RATINGS`; committed data, never regenerated):

* **line 1, the header** -- ``{"format": "sarl-rating-session", "version": 4, "session": <name>,
  "protocol": <one of MANUAL_PROTOCOLS or "custom">, "seed": <int>, "scale": {"low", "high", "step"},
  "config": LearnerConfig.to_dict(), "created": <UTC ISO time>, "sarl_version": <package version>,
  "rater": <name or "">}`` (version 1 had no rater, versions 1 and 2 no volunteer events, versions 1-3 no
  compare events and no ``seconds``; all four are read, and a session keeps its version when resumed);
* **then one event per line**, numbered ``n = 1, 2, ...`` in file order:

  - ``{"n", "event": "rate", "query", "rollout", "segment", "iteration", "rating", "seconds", "time"}`` --
    the expert rated query ``query`` (0-based index, see :class:`sarl_lib.learner.Query`); ``seconds``
    (version 4; null = not measured) from the query fully drawn to the answer (the window's monotonic clock,
    restarted whenever the query is drawn again: after an undo, in a reopened window);
  - ``{"n", "event": "compare", "query", "rollout", "other", "segment", "iteration", "answer", "seconds",
    "time"}`` (version 4) -- the expert answered comparison query ``query``: A = rollout ``rollout``, B =
    ``other`` (never the same), ``answer`` "a" (A better), "b" or "tie" (about equal);
  - ``{"n", "event": "volunteer", "query", "rollout", "segment", "rating", "time"}`` (format version 3) --
    the expert volunteered a rating of ``segment`` of rollout ``rollout`` while query ``query`` was pending
    (:meth:`sarl_lib.learner.Learner.volunteer`); that query stays pending;
  - ``{"n", "event": "undo", "undoes": <n of a rate, compare or volunteer event>, "query", "reason",
    "time"}`` -- the last answer in effect (rated, compared or volunteered) is taken back. The log is never
    edited: an undo is a new line;
  - ``{"n", "event": "done", "n_queries", "viapoint_distance", "viaplane_sse", "time"}`` -- the learner
    finished; the results the expert saw, for checking a later replay against.

The *effective* answers are the rate and compare events minus the undone ones (a stack of rate, compare and
volunteer events: each undo takes back the latest one still in effect). Replaying them with the volunteer
events in effect (:meth:`sarl_lib.learner.Learner.replay`) rebuilds the learner query for query;
:func:`replay` also checks that the replayed queries are the recorded ones.

Every line is written with one ``write`` and ``fsync``-ed before the caller goes on (so before the next
query is shown). Damaged or foreign files are refused with a message that names the file, the line and the
bad value, and nothing is ever rewritten: a damaged trailing line (a write cut short) blocks appending until
the user decides, e.g. with :func:`repair_tail`, which first copies the damaged bytes to a side file.

This module is the public face of the session log; the code lives in :mod:`~sarl_lib.rating.records` (the
values), :mod:`~sarl_lib.rating.reader` (reading and validation), :mod:`~sarl_lib.rating.log` (the writable
session), :mod:`~sarl_lib.rating.replay` (replay and results) and :mod:`~sarl_lib.rating.protocols`.
"""

from __future__ import annotations

from sarl_lib.rating.log import Session, repair_tail
from sarl_lib.rating.protocols import manual_config
from sarl_lib.rating.reader import Contents, flatten, read_session
from sarl_lib.rating.records import (
    FORMAT,
    NAME_PATTERN,
    VERSION,
    CompareEvent,
    DamagedSessionError,
    DoneEvent,
    Event,
    ForeignFileError,
    Header,
    IncompleteSessionError,
    RateEvent,
    RatingScale,
    ReplayMismatchError,
    ReplayResultWarning,
    SessionError,
    UndoEvent,
    VolunteerEvent,
    check_name,
    effective_ratings,
    effective_volunteered,
    final_done,
    in_effect,
    session_path,
)
from sarl_lib.rating.replay import replay, results_summary, session_results
from sarl_lib.thesis import MANUAL_PROTOCOLS, ManualProtocol
from sarl_lib.threads import one_blas_thread

__all__ = [
    "CompareEvent",
    "Contents",
    "DamagedSessionError",
    "DoneEvent",
    "Event",
    "FORMAT",
    "ForeignFileError",
    "Header",
    "IncompleteSessionError",
    "MANUAL_PROTOCOLS",
    "ManualProtocol",
    "NAME_PATTERN",
    "RateEvent",
    "RatingScale",
    "ReplayMismatchError",
    "ReplayResultWarning",
    "Session",
    "SessionError",
    "UndoEvent",
    "VERSION",
    "VolunteerEvent",
    "check_name",
    "effective_ratings",
    "effective_volunteered",
    "final_done",
    "flatten",
    "in_effect",
    "manual_config",
    "one_blas_thread",
    "read_session",
    "repair_tail",
    "replay",
    "results_summary",
    "session_path",
    "session_results",
]
