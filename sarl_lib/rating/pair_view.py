"""The rating window's pair view: a comparison query, A beside B (issue 20, chapter 9's comparisons).

A comparison query (:class:`~sarl_lib.queries.Query` of kind "comparison") asks which of two rollouts is
better -- the whole trajectories, or segment s. The pair view draws both in the thesis's three panels (x-t,
y-t, x-y; Figs. 6-1 / 6-2), A in the rating window's orange and B in sky blue, named A and B in the legend,
the title and the question; for a segment query the segment's time band is shaded and both rollouts are
thick only there; the rollouts rated earlier (for that segment) stay in the background on the grey scale of
their ratings, as for a rating query.

Answers, from the keyboard (the rating field's key table :data:`KEYS`, read by :func:`field.read`: a key acts
only typed alone into the empty field, so a repeated key is stale and refused by the field's rule) or the
buttons of :class:`PairRow`: ``a`` (or ``←``) A is better, ``b`` (or ``→``) B is better, ``=`` about equal
("tie"), ``u`` undo. An arrow key types nothing into a text field, so :data:`ARROW_KEYS_JS` (shown once, in
the pair row, run by JupyterLab's trusted output) turns ``←`` / ``→`` pressed in the *empty* field of a window
showing a comparison into the keys ``a`` / ``b``: the kernel sees the same text as for the letter, so the
field's rules (alone in an empty field, stale when typed early) hold for both, and elsewhere the arrows move
the cursor as usual.
Anything else typed while a comparison is shown is refused by name and nothing is logged. An answer is logged
(:meth:`~sarl_lib.rating.log.Session.log_comparison`, fsynced, with its seconds) *before* the learner is told,
as a rating is.

Fast: :class:`PairFigure` is the window's :class:`~sarl_lib.rating.canvas.QueryFigure` with B's artists
added; only the changing artists are redrawn (blitting), so the next comparison of the initial chain appears
after one blit and one PNG encoding (``make bench``: ``compare_next_ms_initial``).
"""

from __future__ import annotations

from typing import Any, Mapping

import ipywidgets as widgets
import numpy as np
from IPython.display import Javascript
from matplotlib.lines import Line2D

from sarl_lib.figures.segments import segment_bounds
from sarl_lib.figures.trajectories import time_axis
from sarl_lib.rating import field, panels
from sarl_lib.rating.canvas import SLICES, TO_RATE, QueryFigure
from sarl_lib.rating.records import COMPARISON_ANSWERS, SessionError

#: The pair view's keys (typed alone into the empty field): key -> action name ("a", "b", "tie", "undo").
KEYS: Mapping[str, str] = {"a": "a", "b": "b", "=": "tie", "u": "undo"}
#: Rollout A in the window's colour of the rollout to rate, B in sky blue (Okabe-Ito; no method colour).
COLOUR_A, COLOUR_B = TO_RATE, "#56B4E9"
#: ``←`` / ``→`` in the empty rating field of a window showing a comparison (its pair row displayed) type
#: ``a`` / ``b`` there (an ``input`` event, as typing does); installed once per page.
ARROW_KEYS_JS = """
(() => {
  if (window.sarlArrowKeys) { return; }
  window.sarlArrowKeys = true;
  document.addEventListener('keydown', (e) => {
    const key = {ArrowLeft: 'a', ArrowRight: 'b'}[e.key];
    const field = e.target;
    if (!key || e.altKey || e.ctrlKey || e.metaKey || !field.matches || !field.matches('.sarl-keys textarea')
        || field.value !== '') { return; }
    const win = field.closest('.sarl-window');
    const row = win && win.querySelector('.sarl-pair');
    if (!row || row.offsetParent === null) { return; }
    e.preventDefault();
    e.stopPropagation();
    field.value = key;
    field.dispatchEvent(new Event('input', {bubbles: true}));
  }, true);
})();
"""
#: What each answer says, for the buttons and the messages.
SAYS = {"a": "A is better", "b": "B is better", "tie": "about equal"}


def is_pair(query) -> bool:
    """True when ``query`` (a Query or None) asks for a comparison."""
    return query is not None and getattr(query, "kind", "rating") == "comparison"


def keys_for(query) -> Mapping[str, str]:
    """The key table of the field while ``query`` is shown: :data:`KEYS` for a comparison, else the rating
    window's :data:`field.KEYS`."""
    return KEYS if is_pair(query) else field.KEYS


def not_an_answer(got: field.FieldInput) -> None:
    """Refuse a text typed while a comparison is shown that is none of its keys: nothing is logged."""
    raise field.FieldError(
        f"{got.text!r} is not an answer to a comparison: type a (A is better), b (B is better) or = (about "
        f"equal) alone in the empty field, or u to undo; nothing was logged"
    )


class PairFigure(QueryFigure):
    """The window's query figure with rollout B's artists: :meth:`update_pair` draws a comparison, the
    inherited :meth:`update` a rating query (then B's artists are hidden)."""

    def __init__(self, task: str, variance: bool, low: float = 0.0, high: float = 10.0) -> None:
        super().__init__(task, variance, low, high)
        self.full_b = [ax.plot([], [], color=COLOUR_B, lw=2.2, zorder=6)[0] for ax in self.axes]
        self.part_b = [
            ax.plot([], [], color=COLOUR_B, lw=3.0, zorder=6, solid_capstyle="round")[0] for ax in self.axes
        ]
        for artist in self.full_b + self.part_b:
            artist.set_animated(True)
            artist.set_visible(False)
        self._dynamic.extend(self.full_b + self.part_b)
        self.legends["pair"] = self._pair_legend()

    def _pair_legend(self):
        h = [
            Line2D([], [], color=COLOUR_A, lw=2.6, label="A"),
            Line2D([], [], color=COLOUR_B, lw=2.6, label="B"),
            Line2D([], [], color="0.5", lw=1.0, label="rated earlier (grey scale: colour bar)"),
        ]
        legend = self.fig.legend(
            handles=h, loc="lower center", bbox_to_anchor=(0.49, 0.0), fontsize=8, frameon=False, ncol=len(h)
        )
        legend.set_visible(False)
        return legend

    def update(self, traj, segment, background, title) -> None:
        super().update(traj, segment, background, title)
        for artist in self.full_b + self.part_b:
            artist.set_visible(False)
        self.legends["pair"].set_visible(False)

    def update_pair(
        self,
        traj_a: np.ndarray,
        traj_b: np.ndarray,
        segment: int | None,
        background: list[tuple[np.ndarray, float]],
        title: str,
    ) -> None:
        """Show A = ``traj_a (800, 2)`` against B = ``traj_b (800, 2)``, whole or only ``segment``, with the
        earlier ratings ``background`` ((trajectory, rating) pairs) and ``title``."""
        QueryFigure.update(self, traj_a, segment, background, title)
        whole = segment is None
        t = time_axis(len(traj_b))
        sl = self._slice(segment)
        for i, (xs, ys) in enumerate(((t, traj_b[:, 0]), (t, traj_b[:, 1]), (traj_b[:, 0], traj_b[:, 1]))):
            self.full_b[i].set_data(xs, ys)
            self.full_b[i].set(lw=2.2 if whole else 1.0, alpha=1.0 if whole else 0.6, visible=True)
            self.part_b[i].set_data(xs[sl], ys[sl])
            self.part_b[i].set_visible(not whole)
        for i in range(3):  # A: orange in both views (a rating query's segment view draws it black)
            self.full[i].set(color=COLOUR_A, alpha=1.0 if whole else 0.6)
        for row in self.means + self.diamonds + self.bands:  # the features are one rollout's: not shown
            for artist in row:
                artist.set_visible(False)
        for artist in [*self.xy_diamonds, *self.ellipses, *self.labels, *self.cross, *self.p300]:
            artist.set_visible(False)
        for legend in ("whole", "segment"):
            self.legends[legend].set_visible(False)
        self.legends["pair"].set_visible(True)
        self._key = ("pair", segment)
        self._view(self._key, self._wanted_limits(traj_a, segment, background + [(traj_b, 0.0)]))

    @staticmethod
    def _slice(segment: int | None) -> slice:
        return slice(None) if segment is None else SLICES[segment]


def question(task: str, segment: int | None) -> str:
    """What the expert is asked for a comparison (HTML), whole trajectories or segment ``segment``."""
    a = f"<span style='color:{COLOUR_A}'><b>A</b></span>"
    b = f"<span style='color:{COLOUR_B}'><b>B</b></span>"
    goal = "passes the viapoint <b>+</b> at t = 3 s" + (
        "" if task == "viapoint" else " and stays on the viaplane x = 0.5 m from 6 to 8 s"
    )
    where = "" if segment is None else f" in <b>segment {segment + 1}</b> (shaded)"
    return (
        f"Which rollout is better{where}: {a} or {b}? (The better one {goal}.) Type <b>a</b> / <b>\u2190</b> "
        "or <b>b</b> / <b>\u2192</b>, <b>=</b> for about equal, <b>u</b> to undo."
    )


def title(q) -> str:
    """The figure title of comparison ``q``: its 1-based number, what to compare, A's and B's ids."""
    if q.segment is None:
        what = "compare the whole trajectories"
    else:
        t0, t1 = segment_bounds()[q.segment]
        what = f"compare segment {q.segment + 1} (t = {t0:.0f}\u2013{t1:.0f} s)"
    return f"Query {q.index + 1}: {what} of A (rollout id {q.rollout_id}) and B (rollout id {q.other_id})"


class PairRow:
    """The buttons of a comparison: A, B, about equal (Undo is the window's); shown only for comparisons.

    ``rating_controls`` (the window's slider, Rate and 0 buttons) are hidden while a comparison is shown
    (``visibility``, so nothing moves), shown again for a rating."""

    def __init__(self, rating_controls: tuple[widgets.Widget, ...] = ()) -> None:
        self.rating_controls = rating_controls
        self.buttons = {
            answer: widgets.Button(
                description=label,
                tooltip=f"{SAYS[answer]} (key {key} in the empty field)",
                layout=widgets.Layout(width="120px"),
            ).add_class(f"sarl-pair-{answer}")
            for answer, label, key in (
                ("a", "A is better", "a or \u2190"),
                ("b", "B is better", "b or \u2192"),
                ("tie", "= about equal", "="),
            )
        }
        #: runs :data:`ARROW_KEYS_JS` wherever the window is drawn (again after a page reload)
        self.script = widgets.Output(layout=widgets.Layout(width="0px", height="0px", overflow="hidden"))
        self.script.append_display_data(Javascript(ARROW_KEYS_JS))
        self.widget = widgets.HBox(
            [*self.buttons.values(), self.script], layout=widgets.Layout(display="none")
        ).add_class("sarl-pair")

    def refresh(self, query, enabled: bool) -> None:
        self.widget.layout.display = "flex" if is_pair(query) else "none"
        for control in self.rating_controls:
            control.layout.visibility = "hidden" if is_pair(query) else "visible"
        for button in self.buttons.values():
            button.disabled = not (enabled and is_pair(query))


def draw(window, q) -> None:
    """Draw comparison ``q`` in ``window``'s plot: its figure, question and the ``shown`` record."""
    background = panels.rated_background(window.learner, q.segment)
    window.question.value = panels.question_html(question(window.task, q.segment))
    window.canvas.update_pair(q.traj, q.other_traj, q.segment, background, title(q))
    panels.show_png(window.plot, window.canvas.png(), f"rating window, comparison query {q.index}", 1160)
    window.shown = {
        "query": q.index,
        "kind": "comparison",
        "rollout": q.rollout_id,
        "other": q.other_id,
        "segment": q.segment,
        "n_background": len(background),
    }


def answer(window, value: Any) -> None:
    """Answer the comparison shown in ``window`` with ``value`` ("a", "b" or "tie"), then show the next query.

    Logged and fsynced first (with the seconds since the query was drawn), then told to the learner. Refuses
    by name -- another answer, no comparison shown, a finished session, a shown query that is not the pending
    one -- and nothing is logged then."""
    if value not in COMPARISON_ANSWERS:
        raise SessionError(f"{value!r} is not an answer to a comparison (a, b or tie); nothing was logged")
    q = window.query
    if window._broken:
        raise SessionError(
            f"the learner failed on the last answer ({window._broken}); press Undo to take it back"
        )
    if not is_pair(q):
        what = "the session is finished" if q is None else f"query {q.index + 1} asks for a rating"
        raise SessionError(f"{what}: there is no comparison to answer; nothing was logged")
    pending = window.learner.ask()
    if pending is None or pending.index != q.index:
        raise SessionError(f"query index {q.index} is not pending any more; nothing was logged")
    window.session.log_comparison(q.describe(), value, seconds=window.seconds_shown())
    window._set_enabled(False)
    said = f"Saved: query {q.index + 1}, {SAYS[value]}."
    window._say("busy", f"{said} {panels.waiting_for(q, window.cfg)}")
    window._tell(value, q)
    window._show_current()
    window._say("ok", said + (f" Now query {window.query.index + 1}." if window.query is not None else ""))
