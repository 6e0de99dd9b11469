"""The interactive rating window (ipywidgets) for human-expert sessions (thesis 6-1-2, Figs. 6-1 / 6-2).

The third driver of the one learning loop (docs/design.md): the Rate button's callback logs the rating
(:mod:`sarl_lib.sessions`, fsynced), calls :meth:`Learner.tell` and then shows :meth:`Learner.ask`. Nothing
waits for a click -- a waiting loop would deadlock the kernel, which holds widget messages back while code
runs -- so every step is a callback that returns.

What the window shows for each query (facts §8, improved):

* three panels, tool x-t, y-t and x-y (axis equal), segment borders at 2, 4, 6 s;
* the rollout to rate as a thick red line -- or, when one segment is to be rated, the whole rollout in
  black with that segment thick red on a shaded time band;
* the rollouts rated earlier (for a segment query: rated for that segment) in grey, darker for higher
  ratings, each labelled with its rating;
* the segment means (the reward model's features) as blue lines with a diamond at the segment centre, and
  in the x-y panel as diamonds (cross-hairs for a segment query); the segment's spread (mean +- one
  standard deviation: a band, an ellipse in x-y) when the variance features are on;
* the viapoint as a black '+' in all three panels, the viaplane x = 0.5 m (6.01-8 s) as a cyan line.

Below it: a rating slider (the session's scale, default 0 ... 10 in steps of 0.1, ``continuous_update=False``),
a Rate button, an Undo button, the counters (query n, iteration k of 49, rollouts used), messages, and the
learning progress (current noiseless rollout, learning curve) redrawn after each policy update. At the end
the session's results as in chapter 6 (viapoint distance, viaplane SSE, number of queries).

Figures are drawn with :class:`matplotlib.figure.Figure` (no pyplot state) and shown as PNG in
:class:`ipywidgets.Output` widgets, replaced in one assignment of ``Output.outputs`` -- the effect of
``clear_output(wait=True)`` followed by ``display`` (no flicker), and it behaves the same in a kernel, in a
callback and in plain Python (the tests).
"""
from __future__ import annotations

import base64
import html
import json
import math
import time
import traceback
from pathlib import Path
from typing import Any, Callable

import ipywidgets as widgets

from sarl_lib import paths, tasks
from sarl_lib.rating import sessions
from sarl_lib.rating.plots import DT, RED, _segment_span, figure_png, final_figure, progress_figure, rating_figure
from sarl_lib.rating.results import final_title, results_table_html, save_results
from sarl_lib.rating.sessions import RatingScale, Session, SessionError

def _show_png(out: widgets.Output, png: bytes, alt: str, width: int = 1100) -> None:
    """Replace what ``out`` shows by one PNG, atomically (clear_output(wait=True) + display, no flicker),
    displayed ``width`` px wide (the figures are 11 in at 100 dpi, rendered at :data:`SCALE`)."""
    out.outputs = ({"output_type": "display_data", "metadata": {"image/png": {"width": width}},
                    "data": {"image/png": base64.b64encode(png).decode("ascii"), "text/plain": alt}},)


def _show_html(out: widgets.Output, text: str, plain: str) -> None:
    out.outputs = ({"output_type": "display_data", "metadata": {}, "data": {"text/html": text, "text/plain": plain}},)


def question(task: str, segment: int | None) -> str:
    """What the expert is asked (HTML), for a whole trajectory or one segment of the ``task``."""
    point = "pass the viapoint <b>+</b> at t = 3 s"
    plane = "stay on the viaplane x = 0.5 m (<span style='color:#00a0b4'><b>cyan</b></span>) from 6 to 8 s"
    if segment is None:
        goal = point if task == "viapoint" else f"{point} and {plane}"
        return f"How well does the <span style='color:{RED}'><b>red rollout</b></span> {goal}?"
    red = f"<span style='color:{RED}'><b>segment {segment + 1}</b></span>"
    if segment == tasks.segment_of(tasks.VIAPOINT_SAMPLE):
        return f"How well does the red {red} {point}?"
    if task == "viapoint_viaplane" and segment == tasks.segment_of(tasks.PLANE_SAMPLES[0]):
        return f"How well does the red {red} {plane}?"
    return (f"The red {red} holds no objective of this task (the thesis's expert rated such segments 0); "
            f"rate it as you judge.")



class RatingWindow:
    """The rating window of one session (see the module docstring).

    Parameters
    ----------
    session : a writable :class:`~sarl_lib.sessions.Session`.
    learner : the session's learner; by default rebuilt from the log (:func:`sarl_lib.sessions.replay`), so
        a reopened session resumes at the query where it stopped.
    double_click_guard : seconds after a new query appears during which a Rate/Undo click is ignored (a
        double click would otherwise rate the next query unseen: the second click waits in the kernel's
        queue while the first one runs).
    clock : time source for the guard (tests pass a fake).
    results_folder : where :func:`save_results` writes at the end (default ``report/sessions``).

    Attributes
    ----------
    widget : the :class:`ipywidgets.VBox` to display.
    query : the query shown (None when the session is finished).
    message_text : the last message shown (plain text), for tests and logs.
    """

    def __init__(self, session: Session, learner=None, *, double_click_guard: float = 0.4,
                 clock: Callable[[], float] = time.monotonic, results_folder: str | Path | None = None) -> None:
        if session.readonly:
            raise SessionError(f"session {session.name!r} is open read-only; open it writable to rate")
        self.session = session
        self.cfg = session.learner_config()
        self.task = self.cfg.task.task
        self.scale: RatingScale = session.header.scale
        self.double_click_guard = float(double_click_guard)
        self.clock = clock
        self.results_folder = results_folder
        self.learner = learner if learner is not None else sessions.replay(session)
        self.query = None
        self.result = None
        self.message_text = ""
        self._broken: str | None = None
        self._shown_at = -math.inf
        self._history_shown = -1
        self._build_widgets()
        self._show_current()
        n = len(session.effective)
        if n:
            self._say("info", f"Resumed session {session.name!r}: {n} rating(s) replayed from "
                              f"{paths.relative(session.path)}.")

    # -- widgets ------------------------------------------------------------------------------------------------
    def _build_widgets(self) -> None:
        sc = self.scale
        self.title = widgets.HTML(self._title_html()).add_class("sarl-title")
        self.counters = widgets.HTML().add_class("sarl-counters")
        self.plot = widgets.Output().add_class("sarl-plot")
        self.slider = widgets.FloatSlider(
            value=round((sc.low + sc.high) / 2 / sc.step) * sc.step, min=sc.low, max=sc.high, step=sc.step,
            continuous_update=False, readout=True, readout_format=".1f", description="Rating",
            layout=widgets.Layout(width="520px"), style={"description_width": "55px"}).add_class("sarl-slider")
        self.rate_button = widgets.Button(description="Rate", button_style="primary", icon="check",
                                          tooltip="Record the slider's rating for this query",
                                          layout=widgets.Layout(width="110px")).add_class("sarl-rate")
        self.undo_button = widgets.Button(description="Undo last rating", button_style="warning", icon="undo",
                                          tooltip="Take back the last rating (logged as an undo event)",
                                          layout=widgets.Layout(width="160px")).add_class("sarl-undo")
        scale_hint = widgets.HTML(f"<span style='color:#666;font-size:12px'>{sc.low:g} = bad &hellip; "
                                  f"{sc.high:g} = good</span>")
        self.question = widgets.HTML().add_class("sarl-question")
        self.message = widgets.HTML().add_class("sarl-message")
        self.progress = widgets.Output().add_class("sarl-progress")
        self.results = widgets.Output().add_class("sarl-results")
        self.rate_button.on_click(self._on_rate)
        self.undo_button.on_click(self._on_undo)
        controls = widgets.HBox([self.slider, scale_hint, self.rate_button, self.undo_button],
                                layout=widgets.Layout(align_items="center"))
        self.widget = widgets.VBox(
            [self.title, self.counters, self.plot, self.question, controls, self.message, self.results,
             self.progress],
            layout=widgets.Layout(border="1px solid #ddd", padding="8px")).add_class("sarl-window")

    def _ipython_display_(self) -> None:  # pragma: no cover - exercised in the browser test
        from IPython.display import display

        display(self.widget)

    def _title_html(self) -> str:
        h, cfg = self.session.header, self.cfg
        proto = sessions.MANUAL_PROTOCOLS.get(h.protocol)
        what = proto.title if proto else f"{self.task}, {cfg.reward} GP"
        return (f"<div style='font-size:15px'><b>Rating session <code>{html.escape(h.session)}</code></b> "
                f"&middot; {html.escape(what)} &middot; &lambda;<sub>a</sub> = {cfg.tol:g} &middot; seed {h.seed}"
                f"</div><div style='font-size:11px;color:#777'>log: {html.escape(paths.relative(self.session.path))}"
                f"</div>")

    # -- public actions ---------------------------------------------------------------------------------------
    def rate(self, value: Any = None) -> None:
        """Rate the shown query with ``value`` (default: the slider's value), then show the next query.

        The rating is logged and fsynced first, then told to the learner (which simulates up to its next
        query). Raises :class:`SessionError` / ``ValueError`` naming the bad value for NaN, infinity, a value
        outside the scale, or when the shown query is not the pending one; nothing is logged then.
        """
        value = self.slider.value if value is None else value
        q = self.query
        if self._broken:
            raise SessionError(f"the learner failed on the last rating ({self._broken}); press Undo to take "
                               f"that rating back (it is in the log)")
        if q is None:
            raise SessionError("the session is finished: there is nothing left to rate (Undo reopens the last query)")
        rating = self.scale.check(value)
        pending = self.learner.ask()
        if pending is None or pending.index != q.index:
            raise SessionError(f"query index {q.index} is not pending (the learner waits for "
                               f"{'nothing' if pending is None else f'query index {pending.index}'}); nothing was logged")
        event = self.session.log_rating(q.describe(), rating)
        self._say("busy", f"Rating {rating:g} for query {q.index + 1} saved (log event {event.n}). Simulating\u2026")
        self._set_enabled(False)
        try:
            with sessions.one_blas_thread():
                self.learner.tell(rating, query_index=q.index)
        except ValueError as exc:  # refused by the learner: take the logged rating back, visibly
            self.session.log_undo(reason=f"refused by the learner: {exc}")
            self.learner = sessions.replay(self.session)
            self._show_current()
            raise SessionError(f"the learner refused rating {rating!r}: {exc}; it was taken back (undo event)") from None
        except Exception as exc:
            self._broken = f"{type(exc).__name__}: {exc}"
            self._set_enabled(True)
            self.rate_button.disabled = True
            raise
        self._show_current()
        self._say("ok", f"Saved: query {q.index + 1} rated {rating:g} (log event {event.n}).")

    def undo(self) -> None:
        """Take back the last rating in effect: log an undo event, rebuild the learner, show that query again."""
        effective = self.session.effective
        if not effective:
            raise SessionError("nothing to undo: no rating is in effect")
        last = effective[-1]
        self.session.log_undo()
        self._set_enabled(False)
        self._say("busy", f"Undo of query {last.query + 1} (rating {last.rating:g}) saved; replaying "
                          f"{len(effective) - 1} rating(s)\u2026")
        self.learner = sessions.replay(self.session)
        self._broken = None
        self.slider.value = last.rating
        self._show_current()
        self._say("ok", f"Undone: query {last.query + 1} (was rated {last.rating:g}) is shown again.")

    # -- callbacks (never raise into the kernel: show the message) ---------------------------------------------
    def _on_rate(self, _button=None) -> None:
        self._guarded(self.rate)

    def _on_undo(self, _button=None) -> None:
        self._guarded(self.undo)

    def _guarded(self, action: Callable[[], None]) -> None:
        since = self.clock() - self._shown_at
        if since < self.double_click_guard:
            self._say("warn", f"Click ignored: this query appeared only {since:.2f} s ago (a double click?). "
                              f"Click again to act on it.")
            self._shown_at = -math.inf
            return
        try:
            action()
        except (SessionError, ValueError) as exc:
            self._say("error", f"Refused: {exc}")
        except Exception as exc:  # a failure in the learner or on disk: show it, keep the log as it is
            hint = (" Your last rating is saved in the log; press Undo to take it back and go on." if self._broken
                    else "")
            self._say("error", f"Error: {type(exc).__name__}: {exc}. The log keeps every rating saved so far."
                               f"{hint}\nDetails: {traceback.format_exc(limit=3)}")
        finally:
            if self._broken is None:
                self._set_enabled(True)

    # -- display ------------------------------------------------------------------------------------------
    def _set_enabled(self, on: bool) -> None:
        self.rate_button.disabled = not on or self.query is None
        self.undo_button.disabled = not on or not self.session.effective
        self.slider.disabled = not on or self.query is None

    def _say(self, kind: str, text: str) -> None:
        colour = {"ok": "#1b7f3b", "info": "#333", "busy": "#8a6d00", "warn": "#b35c00", "error": "#b00020"}[kind]
        self.message_text = text
        body = html.escape(text).replace("\n", "<br>")
        self.message.value = f"<div style='color:{colour};font-size:13px;white-space:pre-wrap'>{body}</div>"

    def _show_current(self) -> None:
        """Show the pending query (or the results), the counters and, after a policy update, the progress."""
        L = self.learner
        self.query = q = L.ask()
        self.counters.value = self._counters_html(q)
        if len(L.history) != self._history_shown:
            self._history_shown = len(L.history)
            if L.history:
                fig = progress_figure(L.history, L.rated, task=self.task, n_updates=self.cfg.pibb.n_updates)
                _show_png(self.progress, figure_png(fig), f"learning progress after {len(L.history)} record(s)")
            else:
                self.progress.outputs = ()
        if q is None:
            self._show_results()
        else:
            self.results.outputs = ()
            self._draw_query(q)
        self._set_enabled(True)
        self._shown_at = self.clock()

    def _draw_query(self, q) -> None:
        if q.segment is None:
            background = [(r["traj"], r["rating"]) for r in self.learner.rated if r["segment"] is None]
            what = f"rate the whole trajectory (rollout id {q.rollout_id})"
        else:
            background = [(r["traj"], r["rating"]) for r in self.learner.rated if r["segment"] == q.segment]
            t0, t1, _ = _segment_span(q.segment)
            what = f"rate segment {q.segment + 1} (t = {t0 - DT:.0f}\u2013{t1:.0f} s) (rollout id {q.rollout_id})"
        title = f"Query {q.index + 1}: {what}"
        self.question.value = f"<div style='font-size:14px;margin:2px 0 4px 0'>{question(self.task, q.segment)}</div>"
        fig = rating_figure(q.traj, q.segment, background, task=self.task, variance=self.cfg.variance_features,
                            title=title)
        _show_png(self.plot, figure_png(fig), f"rating window, query {q.index}")
        self.shown = {"query": q.index, "rollout": q.rollout_id, "segment": q.segment, "n_background": len(background)}

    def _counters_html(self, q) -> str:
        L, cfg = self.learner, self.cfg
        n_updates = cfg.pibb.n_updates
        n_eff = len(self.session.effective)
        n_undone = sum(isinstance(e, sessions.UndoEvent) for e in self.session.events)
        if q is None:
            head = f"<b>Finished</b> after {n_eff} queries"
            where = f"{n_updates} of {n_updates} policy updates done"
        else:
            head = f"<b>Query {q.index + 1}</b> <span style='color:#777'>(index {q.index})</span>"
            if q.iteration == 0:
                per = 1 if q.segment is None else len(tasks.SEGMENTS)
                where = (f"initial demonstrations ({q.index // per + 1} of {cfg.n_initial}"
                         + (")" if q.segment is None else f", segment {q.segment + 1} of 4)")
                         + f" &middot; iteration 0 of {n_updates}")
            else:
                where = f"iteration {q.iteration} of {n_updates}"
        undone = f" ({n_undone} undone)" if n_undone else ""
        return (f"<div style='font-size:14px'>{head} &middot; {where} &middot; rollouts used {L.n_rollouts} "
                f"&middot; ratings in the log {n_eff}{undone}</div>")

    def _show_results(self) -> None:
        from sarl_lib.learner import TrialResult

        self.result = result = TrialResult.from_learner(self.learner)
        summary = sessions.results_summary(result)
        if self.session.done is None:
            self.session.log_done(result.n_queries, result.viapoint_distance, result.viaplane_sse)
        written = save_results(self.session.name, result, folder=self.results_folder)
        self.written = written
        _show_html(self.results, "<h4 style='margin:6px 0'>Session results (thesis chapter 6)</h4>"
                   + results_table_html(summary, self.task)
                   + f"<div style='font-size:11px;color:#777'>written to "
                     f"{html.escape(paths.relative(written['json']))}</div>", json.dumps(summary))
        fig = final_figure(result.final_traj, task=self.task, title=final_title(self.session.name, result, self.task))
        _show_png(self.plot, figure_png(fig), "final noiseless rollout")
        self.question.value = "<div style='font-size:14px'>The session is finished: every policy update is done.</div>"
        self.shown = {"query": None}


