"""The interactive rating window for human-expert sessions.

An ipywidgets window (thesis 6-1-2, Figs. 6-1 / 6-2).

The third driver of the one learning loop (docs/design.md): the Rate callback logs the rating
(:mod:`sarl_lib.rating.sessions`, fsynced), says at once that it is saved and what the learner computes next,
calls :meth:`Learner.tell` and then shows :meth:`Learner.ask`. Nothing waits for a click -- a waiting loop
would deadlock the kernel, which holds widget messages back while code runs -- so every step is a callback.

Keyboard first: the rating field is a number field (:mod:`sarl_lib.rating.field` reads its text): digits
and a point type a rating, Enter rates it or refuses it saying why ("11 is outside 0\u201310", "one
decimal: 7.25"), and the keys of :data:`field.KEYS` -- ``z`` rates 0 ("no objective in this segment"), ``u``
undoes -- act only when typed into the empty field. The field has the focus whenever a query appears, and
keeps it while the learner works: it is never disabled then (the focus would fall to the page and the keys
be lost) but shown in a wait state. The slider is the mouse's way to the same choice. Nothing is preset: Rate
stays disabled until the rater chose a value for this query (a rating is never one the rater did not give),
and the readout shows the rating as it will be logged.

Repeated input: a second click (or Enter) sent while the kernel still ran the first one waits in its queue
and would act on the *next* query. The field's input is told apart by its text, not by the clock: the field
sends its whole text and the window empties it when the next query appears, so a text that extends the one
acted on was typed before that (while the learner worked) -- it is not used, and the window says so; a rating
typed the moment the next query's field is back is always taken. Clicks carry no text: a click within
``double_click_guard`` seconds of the query appearing is ignored (as is a key action after a click made with
the field empty).

Fast: the query figure is a :class:`~sarl_lib.rating.canvas.QueryFigure` kept between queries (only its
changing artists are redrawn), so a query that does not depend on the rating (the initial demonstrations)
appears after one blit and one PNG encoding (``make bench``: ``rating_next_ms_initial``); and the learner's
pure steps go through a :class:`~sarl_lib.rating.memo.Memo`, so Undo -- a replay of the log, which stays the
source of truth -- only recomputes what it has not computed before.

Below the figure: the question, the controls, the key hint, in a segment protocol the "rate a segment now"
row (:mod:`sarl_lib.rating.volunteer`: a volunteered rating of a rollout of the current batch, logged and
replayed like any other), messages, and the learning progress (current noiseless rollout, learning curve)
redrawn after each policy update. At the end the session's results as in
chapter 6; a session rated in the drafts folder is then moved to ``ratings/`` (only finished sessions count).
"""

from __future__ import annotations

import html
import json
import math
import time
import traceback
from functools import partial
from pathlib import Path
from typing import Any, Callable

import ipywidgets as widgets
from IPython.display import display

from sarl_lib import paths
from sarl_lib.rating import catalogue, field, pair_view, panels, volunteer, why_panel
from sarl_lib.rating.memo import Memo
from sarl_lib.rating.plots import figure_png, final_figure, progress_figure
from sarl_lib.rating.records import RatingScale, SessionError, UndoEvent, VolunteerEvent, in_effect
from sarl_lib.rating.replay import answered_queries, replay, results_summary
from sarl_lib.rating.results import final_title, results_table_html, save_results
from sarl_lib.records import TrialResult
from sarl_lib.threads import one_blas_thread

#: Width (px) at which the figures are shown: the window fits 1366 x 768 inside JupyterLab.
PLOT_WIDTH, PROGRESS_WIDTH = 1160, 560


class RatingWindow:
    """The rating window of one session (see the module docstring).

    Parameters
    ----------
    session : a writable :class:`~sarl_lib.rating.log.Session`.
    learner : the session's learner; by default rebuilt from the log (:func:`~sarl_lib.rating.replay.replay`),
        so a reopened session resumes at the query where it stopped.
    double_click_guard : seconds after a new query appears during which a click of Rate/0/Undo is ignored (a
        second click waits in the kernel's queue while the first one runs); the rating field's keys are
        guarded by their text instead (module docstring).
    clock : time source for the guard (tests pass a fake).
    results_folder : where :func:`~sarl_lib.rating.results.save_results` writes at the end.
    publish_to : when given, the finished session file is moved there (:func:`catalogue.publish`).
    publish_check : when given, asked with the session's header before the move: a text (why the session
        would not count, e.g. recorded with other settings than every chapter-6 run) keeps the file where it
        is and the window says so (:func:`sarl_lib.runs.session_fit.publish_check`).

    Attributes
    ----------
    widget : the :class:`ipywidgets.VBox` to display.  query : the query shown (None when finished).
    chosen : the rating chosen for the shown query, or None.  message_text : the last message (plain text).
    memo : the :class:`~sarl_lib.rating.memo.Memo` of the learner's pure steps.
    key_actions : the field's key actions (the names of :data:`field.KEYS`) -> the method each calls.
    """

    def __init__(
        self,
        session,
        learner=None,
        *,
        double_click_guard: float = 0.4,
        clock: Callable[[], float] = time.monotonic,
        results_folder: str | Path | None = None,
        publish_to: str | Path | None = None,
        publish_check: Callable[[Any], str | None] | None = None,
    ) -> None:
        if session.readonly:
            raise SessionError(f"session {session.name!r} is open read-only; open it writable to rate")
        self.session = session
        self.cfg = session.learner_config()
        self.task = self.cfg.task.task
        self.scale: RatingScale = session.header.scale
        self.double_click_guard = float(double_click_guard)
        self.clock, self.results_folder, self.publish_to = clock, results_folder, publish_to
        self.publish_check = publish_check
        self.memo = Memo()
        self.learner = learner if learner is not None else replay(session, self.memo)
        self.query = self.result = self.chosen = None
        self.message_text = ""
        self.canvas: pair_view.PairFigure | None = None
        self._broken: str | None = None
        self._shown_at = self._drawn_at = -math.inf
        self._history_shown = -1
        self._progress_cache: dict[int, bytes] = {}
        self._syncing = False
        #: the field's text the last action was taken on ("" after a click with the field empty; None: none)
        self._acted_keys: str | None = None
        #: what the field's keys do: action name of field.KEYS -> method
        self.key_actions: dict[str, Callable[[], None]] = {"zero": self.rate_zero, "undo": self.undo}
        self.key_actions |= {a: partial(pair_view.answer, self, a) for a in ("a", "b", "tie")}
        self._build_widgets()
        self._show_current()
        if session.effective:
            self._say("info", panels.resumed_text(session))

    # -- widgets ------------------------------------------------------------------------------------------
    def _build_widgets(self) -> None:
        c = panels.make_controls(self.scale)
        self.slider, self.keys, self.chosen_label = c["slider"], c["keys"], c["chosen"]
        self.rate_button, self.zero_button, self.undo_button = c["rate"], c["zero"], c["undo"]
        self.title = widgets.HTML(self._title_html()).add_class("sarl-title")
        self.counters = widgets.HTML().add_class("sarl-counters")
        self.plot = widgets.Output().add_class("sarl-plot")
        self.why = why_panel.WhyPanel(self.cfg)
        self.plots = widgets.HBox([self.plot, self.why.widget])
        self.question = widgets.HTML().add_class("sarl-question")
        self.message = widgets.HTML().add_class("sarl-message")
        self.progress = widgets.Output().add_class("sarl-progress")
        self.results = widgets.Output().add_class("sarl-results")
        self.volunteer_row = volunteer.VolunteerRow() if self.cfg.reward == "multi" else None
        self.pair_row = pair_view.PairRow((self.slider, self.rate_button, self.zero_button))
        for answer, button in self.pair_row.buttons.items():
            button.on_click(lambda _b, a=answer: self._clicked(partial(pair_view.answer, self, a)))
        self.rate_button.on_click(self._on_rate)
        self.zero_button.on_click(self._on_zero)
        self.undo_button.on_click(self._on_undo)
        if self.volunteer_row is not None:
            self.volunteer_row.button.on_click(self._on_volunteer)
        self.slider.observe(self._on_slider, "value")
        self.keys.observe(self._on_keys, "value")
        sc = self.scale
        ends = widgets.HTML(
            f"<span style='color:#666;font-size:12px;white-space:nowrap'>{sc.low:g} = bad &hellip; "
            f"{sc.high:g} = good</span>"
        )
        row = widgets.Layout(align_items="center")
        left = widgets.VBox(
            [
                self.question,
                widgets.HBox([self.slider, ends, self.chosen_label], layout=row),
                widgets.HBox([self.keys, self.rate_button, self.zero_button, self.undo_button], layout=row),
                self.pair_row.widget,
                widgets.HTML(panels.key_hint(sc)),
                *([self.volunteer_row.widget] if self.volunteer_row else []),
                self.message,
            ],
            layout=widgets.Layout(width="600px", margin="0 8px 0 0"),
        )
        self.widget = widgets.VBox(
            [self.title, self.counters, self.plots, widgets.HBox([left, self.progress]), self.results],
            layout=widgets.Layout(border="1px solid #ddd", padding="4px 6px"),
        ).add_class("sarl-window")

    def _ipython_display_(self) -> None:  # pragma: no cover - exercised in the browser test
        display(self.widget)

    def _title_html(self) -> str:
        return panels.title_html(self.session, self.cfg, self.task)

    # -- choosing a rating -----------------------------------------------------------------------------------
    def choose(self, value: Any, problem: str | None = None) -> float | None:
        """Make ``value`` the chosen rating of the shown query.

        None, or a value off the scale or between its steps (:func:`field.check_rating`): none chosen, and
        the readout says why (``problem``: the field's reason, when its text is no rating). Rate is enabled
        exactly when a rating is chosen. Returns the chosen rating.
        """
        try:
            self.chosen = None if value is None else field.check_rating(value, self.scale)
        except SessionError as exc:
            self.chosen, problem = None, str(exc)
        self.chosen_label.value = panels.chosen_html(self.chosen, problem)
        self.rate_button.disabled = self.chosen is None or self.query is None or self._broken is not None
        return self.chosen

    def _reset_choice(self) -> None:
        self._syncing = True
        try:
            self.slider.value = self.slider.min
            self.keys.value = ""
        finally:
            self._syncing = False
        self.choose(None)

    def _on_slider(self, change) -> None:
        if self._syncing:
            return
        value = round(float(change["new"]), 6)
        self._syncing = True
        try:
            self.keys.value = "" if value < self.scale.low else f"{value:g}"
        finally:
            self._syncing = False
        self.choose(value if value >= self.scale.low else None)

    def _on_keys(self, change) -> None:
        """The rating field's text changed: act on it as :func:`field.read` reads it.

        A key of the table acts at once (:attr:`key_actions`), Enter rates the number typed (or refuses it
        with the reason), typing shows the number chosen so far; a text typed before this query appeared is
        not used, and the window says so.
        """
        if self._syncing:
            return
        raw = str(change["new"]).lower()
        got = field.read(raw, self._acted_keys, pair_view.keys_for(self.query), scale=self.scale)
        if got.kind == "stale":
            self._reset_choice()
            self._say(
                "warn",
                f"Ignored: {got.text!r} was {field.TYPED_EARLY} (keys typed while the learner worked). "
                "Type the rating again to rate this query.",
            )
            return
        clocked = self._acted_keys == ""  # after a click made with the field empty only the clock can tell
        if self._acted_keys:  # new typing for the shown query: from here on nothing is stale
            self._acted_keys = None
        if got.kind == "key" or (pair_view.is_pair(self.query) and got.text):  # a pair takes keys only
            action = (
                self.key_actions[got.action] if got.kind == "key" else partial(pair_view.not_an_answer, got)
            )
            self._act_on_keys(action, raw, clocked)
            return
        if self.choose(got.value, problem=got.problem) is not None:
            self._syncing = True
            try:
                self.slider.value = self.chosen
            finally:
                self._syncing = False
        if got.kind == "enter":  # rate what was typed (refused with the parser's reason, and cleared)
            action = self.rate if got.problem is None else partial(field.refuse, got)  # rate: None chosen
            self._act_on_keys(action, raw, clocked)
            if got.late:
                self._say("warn", f"{self.message_text} Ignored: {got.late!r} was {field.TYPED_EARLY}.")

    def _act_on_keys(self, action: Callable[[], None], raw: str, clocked: bool) -> None:
        """Run a key's action on the field's text ``raw``; the field is emptied if the action left it."""
        self._guarded(action, clocked=clocked, keys=raw, from_keys=True)
        if str(self.keys.value).lower() == raw:
            self._reset_choice()

    # -- public actions --------------------------------------------------------------------------------------
    def rate_zero(self) -> None:
        """Rate the shown query 0, no objective in this segment.

        The scale's low end if 0 is off it.
        """
        self.rate(0.0 if self.scale.low <= 0.0 <= self.scale.high else self.scale.low)

    def rate(self, value: Any = None) -> None:
        """Rate the shown query with ``value``, then show the next query.

        ``value`` defaults to the chosen rating. The rating is logged and fsynced first, then told to the
        learner (which computes up to its next query). Raises :class:`SessionError` naming the problem -- no
        rating chosen, NaN, infinity, a value outside the scale or between its steps, a shown query that is
        not the pending one; nothing is logged then.
        """
        if value is None and self.chosen is None:
            raise SessionError(
                "choose a rating first: type it in the rating field (Enter rates) or move the "
                "slider; nothing was logged"
            )
        value = self.chosen if value is None else value
        q = self.query
        if self._broken:
            raise SessionError(
                f"the learner failed on the last rating ({self._broken}); press Undo to take "
                f"that rating back (it is in the log)"
            )
        if q is None:
            raise SessionError(
                "the session is finished: there is nothing left to rate (Undo reopens the last query)"
            )
        rating = field.check_rating(value, self.scale)
        pending = self.learner.ask()
        if pending is None or pending.index != q.index:
            waits = "nothing" if pending is None else f"query index {pending.index}"
            raise SessionError(
                f"query index {q.index} is not pending (the learner waits for {waits}); nothing was logged"
            )
        self.session.log_rating(q.describe(), rating, seconds=self.seconds_shown())
        self._set_enabled(False)
        self._say(
            "busy",
            f"Saved: query {q.index + 1} rated {field.logged(rating)}. {panels.waiting_for(q, self.cfg)}",
        )
        self._tell(rating, q)
        self._show_current()
        self._say(
            "ok",
            f"Saved: query {q.index + 1} rated {field.logged(rating)}."
            + (f" Now query {self.query.index + 1}." if self.query is not None else ""),
        )

    def volunteer(self, rollout: Any, segment: Any, rating: Any) -> None:
        """Volunteer ``rating`` for a segment of a rollout of the current batch.

        For ``segment`` (0-based) of rollout ``rollout``, outside the acquisition
        (:func:`sarl_lib.rating.volunteer.volunteer`: checked, logged and fsynced, then told to the learner);
        the query shown stays pending. Raises :class:`SessionError` naming the problem (nothing is logged
        then).
        """
        event = volunteer.volunteer(self, rollout, segment, rating)
        self._draw_query(self.query)  # the segment's earlier ratings may have one more
        self._show_counters()
        self._say(
            "ok",
            f"Saved: {event.describe()}, rated {event.rating:g}. Query {self.query.index + 1} is still "
            f"pending.",
        )

    def _on_volunteer(self, _button=None) -> None:
        def act() -> None:
            self.volunteer(*self.volunteer_row.values(self.scale))
            self.volunteer_row.rating.value = ""

        self._clicked(act)

    def _tell(self, rating: float, q) -> None:
        try:
            with one_blas_thread(), self.memo.active():
                self.learner.tell(rating, query_index=q.index)
        except ValueError as exc:  # refused by the learner: take the logged rating back, visibly
            self.session.log_undo(reason=f"refused by the learner: {exc}")
            self.learner = replay(self.session, self.memo)
            self._show_current()
            raise SessionError(
                f"the learner refused rating {rating!r}: {exc}; it was taken back (undo event)"
            ) from None
        except Exception as exc:
            self._broken = f"{type(exc).__name__}: {exc}"
            self._set_enabled(True)
            raise

    def undo(self) -> None:
        """Take back the last rating in effect and show that query again.

        Logs an undo event and rebuilds the learner by replaying the log (memoised: nothing computed before is
        computed again).
        """
        effective = in_effect(self.session.events)
        if not effective:
            raise SessionError("nothing to undo: no rating is in effect")
        last = effective[-1]
        what = f"the {last.describe()}" if isinstance(last, VolunteerEvent) else f"query {last.query + 1}"
        self.session.log_undo()
        self._set_enabled(False)
        self._say(
            "busy",
            f"Undo of {what} ({panels.answer_text(last)}) saved; replaying {len(effective) - 1} "
            "answer(s)\u2026",
        )
        self.learner = replay(self.session, self.memo)
        self._broken = None
        self._show_current()
        self._say(
            "ok",
            f"Undone: {what} (was {panels.answer_text(last)})"
            + ("; the same query is pending." if isinstance(last, VolunteerEvent) else " is shown again."),
        )

    # -- callbacks (never raise into the kernel: show the message) -------------------------------------------
    def _on_rate(self, _button=None) -> None:
        self._clicked(self.rate)

    def _on_zero(self, _button=None) -> None:
        self._clicked(self.rate_zero)

    def _on_undo(self, _button=None) -> None:
        self._clicked(self.undo)

    def _clicked(self, action: Callable[[], None]) -> None:
        """A button's action, guarded by the clock.

        Keys that extend the field's text now are stale after it.
        """
        self._guarded(action, keys=str(self.keys.value).lower())

    def _guarded(
        self, action: Callable[[], None], *, clocked: bool = True, keys: str, from_keys: bool = False
    ) -> None:
        """Run ``action`` unless the query appeared less than the guard ago.

        The guard applies when ``clocked``; the action is taken on the field's text ``keys``. Shows what it
        refused or what failed (never raises into the kernel).
        """
        since = self.clock() - self._shown_at
        if clocked and since < self.double_click_guard:
            self._say(
                "warn",
                f"Ignored: this query appeared only {since:.2f} s ago (a double click or a repeated "
                f"key?). Act again to act on it."
                if not from_keys
                else f"Ignored: {keys.strip()!r} was {field.TYPED_EARLY} (it reached the window {since:.2f} "
                "s after the query). Type it again to act on this query.",
            )
            self._shown_at = -math.inf
            return
        self._acted_keys = keys
        try:
            action()
        except (SessionError, ValueError) as exc:
            self._say("error", f"Refused: {exc}")
        except Exception as exc:  # a failure in the learner or on disk: show it, keep the log as it is
            hint = (
                " Your last rating is saved in the log; press Undo to take it back and go on."
                if self._broken
                else ""
            )
            self._say(
                "error",
                f"Error: {type(exc).__name__}: {exc}. The log keeps every rating saved so far."
                f"{hint}\nDetails: {traceback.format_exc(limit=3)}",
            )
        finally:
            self._set_enabled(True)

    # -- display ---------------------------------------------------------------------------------------------
    def _set_enabled(self, on: bool) -> None:
        open_query = on and self.query is not None and self._broken is None
        self.rate_button.disabled = not open_query or self.chosen is None
        self.zero_button.disabled = not open_query
        self.undo_button.disabled = not on or not in_effect(self.session.events)
        self.slider.disabled = not open_query
        # While the learner works (not on) the field keeps the focus in a visible wait state: a disabled field
        # would drop the focus to the page, where the keys are lost (or taken by JupyterLab's shortcuts).
        # What is typed then extends the text acted on, so field.read finds it stale and the window says so.
        self.keys.disabled = on and not open_query
        panels.field_wait(self.keys, not on)
        if self.volunteer_row is not None:
            self.volunteer_row.refresh(self.learner, open_query)
        self.pair_row.refresh(self.query, open_query)

    def _say(self, kind: str, text: str) -> None:
        self.message_text = text
        self.message.value = panels.say_html(kind, text)

    def _show_current(self) -> None:
        """Show the pending query or the results, counters and progress.

        The progress after a policy update.
        """
        L = self.learner
        self.query = q = L.ask()
        self._reset_choice()
        self._show_counters()
        if q is None:
            self._show_results()
        else:
            self.results.outputs = ()
            self._draw_query(q)
        self.why.show(L, q)
        self._show_progress()
        self._set_enabled(True)
        self._shown_at = self._drawn_at = self.clock()
        self.keys.focus()

    def seconds_shown(self) -> float | None:
        """Seconds (``clock``) since the shown query was fully drawn: an answer's ``seconds`` in the log.

        The clock restarts whenever a query is drawn again (after an undo, in a reopened window), so the
        time a session was closed never counts; None before any query was drawn."""
        since = self.clock() - self._drawn_at
        return round(since, 3) if math.isfinite(since) else None

    def _show_counters(self) -> None:
        s = self.session
        self.counters.value = panels.counters_html(
            self.query,
            n_effective=len(s.effective),
            n_rollouts=self.learner.n_rollouts,
            n_initial=self.cfg.n_initial,
            n_undone=sum(isinstance(e, UndoEvent) for e in s.events),
            n_updates=self.cfg.pibb.n_updates,
            n_volunteered=len(s.volunteered),
        )

    def _show_progress(self) -> None:
        """The progress at the start of the current policy update.

        Its ``k`` records and the ratings given before it (iteration < k). A pure function of k and those
        ratings, so it is kept per k; an undo drops the entries of later updates (their ratings may change).
        """
        L = self.learner
        k = len(L.history)
        for later in [key for key in self._progress_cache if key > k]:
            del self._progress_cache[later]
        if k == self._history_shown:
            return
        self._history_shown = k
        if not k:
            self.progress.outputs = ()
            return
        if k not in self._progress_cache:
            queries = [q for q in L.queries if q.iteration < k]
            fig = progress_figure(
                L.history, queries, task=self.task, n_updates=self.cfg.pibb.n_updates, compact=True
            )
            self._progress_cache[k] = figure_png(fig, scale=1.25)
        panels.show_png(
            self.progress, self._progress_cache[k], f"learning progress after {k} record(s)", PROGRESS_WIDTH
        )

    def _draw_query(self, q) -> None:
        if self.canvas is None:
            self.canvas = pair_view.PairFigure(
                self.task, self.cfg.variance_features, self.scale.low, self.scale.high
            )
        if pair_view.is_pair(q):
            return pair_view.draw(self, q)
        background = panels.rated_background(self.learner, q.segment)
        self.question.value = panels.question_html(panels.question(self.task, q.segment))
        self.canvas.update(q.traj, q.segment, background, panels.query_title(q))
        panels.show_png(self.plot, self.canvas.png(), f"rating window, query {q.index}", PLOT_WIDTH)
        self.shown = {
            "query": q.index,
            "rollout": q.rollout_id,
            "segment": q.segment,
            "n_background": len(background),
        }

    def _show_results(self) -> None:
        self.result = result = TrialResult.from_learner(self.learner)
        summary = results_summary(result)
        if self.session.done is None:
            self.session.log_done(answered_queries(result), result.viapoint_distance, result.viaplane_sse)
        where = self._publish()
        self.written = save_results(self.session.name, result, folder=self.results_folder)
        panels.show_html(
            self.results,
            "<h4 style='margin:4px 0'>Session results (thesis chapter 6)</h4>"
            + results_table_html(summary, self.task)
            + f"<div style='font-size:11px;color:#777'>{html.escape(where)}; results written to "
            f"{html.escape(paths.relative(self.written['json']))}</div>",
            json.dumps(summary),
        )
        fig = final_figure(
            result.final_traj, task=self.task, title=final_title(self.session.name, result, self.task)
        )
        panels.show_png(self.plot, figure_png(fig), "final noiseless rollout", PLOT_WIDTH)
        self.question.value = (
            "<div style='font-size:14px'>The session is finished: every policy update is done.</div>"
        )
        self.shown = {"query": None}

    def _publish(self) -> str:
        """Move a finished draft to the ratings folder, once.

        Returns where the session is.
        """
        if self.publish_to is None or Path(self.session.path).parent == Path(self.publish_to):
            return f"session log {paths.relative(self.session.path)}"
        why = self.publish_check(self.session.header) if self.publish_check else None
        if why:
            return (
                f"kept in {paths.relative(self.session.path)}, not moved to "
                f"{paths.relative(self.publish_to)}: {why}; it does not count in make reproduce"
            )
        try:
            target = catalogue.publish(self.session.path, self.publish_to)
        except SessionError as exc:
            return f"not moved to the ratings folder: {exc}"
        self.session.moved(target)
        return f"finished session saved to {paths.relative(target)} (it counts in make reproduce)"
