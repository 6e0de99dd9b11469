"""Rate a segment now: a volunteered rating outside the acquisition.

A rating the rater volunteers for a rollout of the current batch (thesis 7-3, "expert interrupts";
:meth:`sarl_lib.learner.Learner.volunteer`).

The rating window of a segment protocol shows one row for it: the rollout (of the batch of the policy update
in progress), the segment, the rating and a button. Like an answered query, the rating is checked, logged and
fsynced (a ``volunteer`` event, :meth:`~sarl_lib.rating.log.Session.log_volunteer`) and only then told to the
learner; Undo takes it back like any rating, and the replay volunteers it again at the same query. The query
on display stays pending. Bad input -- no batch current, a rollout not in it, a segment that does not exist,
a rated segment, NaN or a value off the scale -- is refused with the reason, and nothing is logged.
"""

from __future__ import annotations

from typing import Any

import ipywidgets as widgets

from sarl_lib import tasks
from sarl_lib.rating import field
from sarl_lib.rating.records import RatingScale, SessionError, VolunteerEvent
from sarl_lib.rating.replay import replay
from sarl_lib.threads import one_blas_thread


def check(window, rollout: Any, segment: Any, rating: Any) -> float:
    """The rating a volunteer ``window`` may log now, on the session's scale.

    For ``segment`` (0-based) of ``rollout``; a :class:`SessionError` naming the problem otherwise (nothing is
    logged).
    """
    learner, q = window.learner, window.query
    if window.cfg.reward != "multi":
        raise SessionError(
            "rating a segment now needs a segment protocol (one GP per segment); nothing was logged"
        )
    if window._broken:
        raise SessionError(f"the learner failed on the last rating ({window._broken}); press Undo first")
    if q is None or q.iteration == 0 or not learner.current_batch:
        raise SessionError(
            "no batch is current: a segment can be rated now only while a query of a policy "
            "update is shown (not during the initial demonstrations, not after the end); nothing "
            "was logged"
        )
    if isinstance(rollout, bool) or rollout not in learner.current_batch:
        raise SessionError(
            f"rollout {rollout!r} is not in the current batch (rollout ids "
            f"{', '.join(map(str, learner.current_batch))}); nothing was logged"
        )
    if isinstance(segment, bool) or segment not in range(tasks.N_SEGMENTS):
        raise SessionError(
            f"segment {segment!r} does not exist: the segments are 0..{tasks.N_SEGMENTS - 1} "
            f"(shown as 1..{tasks.N_SEGMENTS}); nothing was logged"
        )
    if any(r.rollout == rollout and r.segment == segment for r in learner.queries):
        raise SessionError(f"rollout {rollout}, segment {segment + 1} is rated already; nothing was logged")
    try:
        return field.check_rating(rating, window.scale)
    except SessionError as exc:
        raise SessionError(f"{exc}; nothing was logged") from None


def volunteer(window, rollout: Any, segment: Any, rating: Any) -> VolunteerEvent:
    """Check, log and fsync, then tell the learner a volunteered rating.

    Checked by :func:`check`; returns the event. If the learner refuses it after all, the logged rating is
    taken back (an undo event) and the reason raised.
    """
    value = check(window, rollout, segment, rating)
    q = window.query
    event = window.session.log_volunteer(q.index, rollout, segment, value)
    try:
        with one_blas_thread(), window.memo.active():
            window.learner.volunteer(rollout, segment, value)
    except ValueError as exc:
        window.session.log_undo(reason=f"refused by the learner: {exc}")
        window.learner = replay(window.session, window.memo)
        raise SessionError(
            f"the learner refused the volunteered rating: {exc}; it was taken back (undo event)"
        ) from None
    except Exception as exc:
        window._broken = f"{type(exc).__name__}: {exc}"
        raise
    return event


def parse_rating(text: str, scale: RatingScale) -> float:
    """The rating typed in the row's field, read as the rating field reads it (:func:`field.parse_rating`).

    A :class:`SessionError` naming what is wrong when it is no rating on ``scale``.
    """
    text = str(text).strip()
    if not text:
        raise SessionError("type the rating of the segment first; nothing was logged")
    try:
        return field.parse_rating(text, scale)
    except field.FieldError as exc:
        raise SessionError(f"{exc}; nothing was logged") from None


class VolunteerRow:
    """The row's widgets (``widget``: an HBox); :meth:`refresh` offers the current batch's rollouts."""

    def __init__(self) -> None:
        small = {"description_width": "initial"}
        self.rollout = widgets.Dropdown(
            options=[], description="Rate now: rollout", style=small, layout=widgets.Layout(width="190px")
        ).add_class("sarl-vol-rollout")
        self.segment = widgets.Dropdown(
            options=[(f"segment {s + 1}", s) for s in range(tasks.N_SEGMENTS)],
            layout=widgets.Layout(width="110px"),
        ).add_class("sarl-vol-segment")
        self.rating = widgets.Text(placeholder="rating", layout=widgets.Layout(width="70px")).add_class(
            "sarl-vol-rating"
        )
        self.button = widgets.Button(
            description="Rate segment now",
            tooltip="Volunteer this rating now, outside the queries (logged; Undo takes it back)",
            layout=widgets.Layout(width="150px"),
        ).add_class("sarl-volunteer")
        self.widget = widgets.HBox(
            [self.rollout, self.segment, self.rating, self.button],
            layout=widgets.Layout(align_items="center"),
        )

    def refresh(self, learner, enabled: bool) -> None:
        """Offer the rollouts of ``learner``'s current batch.

        Disabled unless ``enabled`` and one is current.
        """
        q = learner.ask()
        batch = learner.current_batch if q is not None and q.iteration > 0 else ()
        options = [(f"id {i}" + (" (asked)" if i == q.rollout_id else ""), i) for i in batch]
        if list(self.rollout.options) != options:
            self.rollout.options = options
        on = enabled and bool(batch)
        for w in (self.rollout, self.segment, self.rating, self.button):
            w.disabled = not on

    def values(self, scale: RatingScale) -> tuple[Any, int, float]:
        """(rollout, segment, rating) as chosen in the row, the rating on ``scale``."""
        return self.rollout.value, self.segment.value, parse_rating(self.rating.value, scale)
