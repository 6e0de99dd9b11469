"""The rating window's text and widgets.

The question, the counters, the key hint, the controls, PNG outputs.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

import ipywidgets as widgets

from sarl_lib import tasks
from sarl_lib.figures import style
from sarl_lib.figures.segments import segment_bounds
from sarl_lib.rating import field
from sarl_lib.rating.records import RatingScale
from sarl_lib.thesis import MANUAL_PROTOCOLS

#: Keys of the keyboard field (:data:`field.KEYS`): digits and a point type a rating, Enter rates it,
#: these act at once when typed into the empty field.
KEY_UNDO, KEY_ZERO = ({a: k for k, a in field.KEYS.items()}[a] for a in ("undo", "zero"))
#: The rating field's placeholder, and its background while the learner works (the wait state).
FIELD_PLACEHOLDER, WAIT_BACKGROUND = "rating, Enter", "#fff1c2"


def question(task: str, segment: int | None) -> str:
    """What the expert is asked (HTML), whole trajectory or segment.

    For one segment of the ``task`` when ``segment`` is given.
    """
    point = "pass the viapoint <b>+</b> at t = 3 s"
    plane = (
        f"stay on the viaplane x = 0.5 m (<span style='color:{style.VIAPLANE_COLOUR}'><b>purple</b></span>) "
        "from 6 to 8 s"
    )
    to_rate = style.RATED_COLOUR
    if segment is None:
        goal = point if task == "viapoint" else f"{point} and {plane}"
        return f"How well does the <span style='color:{to_rate}'><b>orange rollout</b></span> {goal}?"
    seg = f"<span style='color:{to_rate}'><b>segment {segment + 1}</b></span>"
    if segment == tasks.segment_of(tasks.VIAPOINT_SAMPLE):
        return f"How well does the orange {seg} {point}?"
    if task == "viapoint_viaplane" and segment == tasks.segment_of(tasks.PLANE_SAMPLES[0]):
        return f"How well does the orange {seg} {plane}?"
    return (
        f"The orange {seg} holds no objective of this task: press <b>{KEY_ZERO}</b> in the empty rating "
        f"field (or the <i>0: no objective</i> button) to rate it 0, as the thesis's expert did, or rate it "
        "as you judge."
    )


def query_title(q) -> str:
    """The figure title of query ``q``.

    Its 1-based number, what to rate, the rollout's id.
    """
    if q.segment is None:
        what = f"rate the whole trajectory (rollout id {q.rollout_id})"
    else:
        t0, t1 = segment_bounds()[q.segment]
        what = f"rate segment {q.segment + 1} (t = {t0:.0f}\u2013{t1:.0f} s) (rollout id {q.rollout_id})"
    return f"Query {q.index + 1}: {what}"


def counters_html(
    q,
    *,
    n_effective: int,
    n_undone: int,
    n_rollouts: int,
    n_initial: int,
    n_updates: int,
    n_volunteered: int = 0,
) -> str:
    """One line of counters: query, progress, rollouts, ratings in effect.

    The query (1-based), where in the session it is, rollouts used, ratings in effect (answered, and
    volunteered if any).
    """
    if q is None:
        head = f"<b>Finished</b> after {n_effective} queries"
        where = f"{n_updates} of {n_updates} policy updates done"
    else:
        head = f"<b>Query {q.index + 1}</b> <span style='color:#777'>(index {q.index})</span>"
        if q.iteration == 0:
            per = 1 if q.segment is None else len(tasks.SEGMENTS)
            where = (
                f"initial demonstrations ({q.index // per + 1} of {n_initial}"
                + (")" if q.segment is None else f", segment {q.segment + 1} of 4)")
                + f" &middot; iteration 0 of {n_updates}"
            )
        else:
            where = f"iteration {q.iteration} of {n_updates}"
    undone = (f" + {n_volunteered} volunteered" if n_volunteered else "") + (
        f" ({n_undone} undone)" if n_undone else ""
    )
    return (
        f"<div style='font-size:13px'>{head} &middot; {where} &middot; rollouts used {n_rollouts} "
        f"&middot; ratings in effect {n_effective}{undone}</div>"
    )


def key_hint(scale: RatingScale) -> str:
    return (
        f"<span style='color:#555;font-size:12px;white-space:nowrap'>Keys in the field: {scale.low:g}&ndash;"
        f"{scale.high:g} then <b>Enter</b> = rate &middot; in the empty field <b>{KEY_ZERO}</b> = 0 (no "
        f"objective in this segment), <b>{KEY_UNDO}</b> = undo</span>"
    )


def chosen_html(value: float | None, problem: str | None = None) -> str:
    """The readout of the chosen rating, as it will be logged (or why the field's text is none)."""
    if value is None:
        why = f" ({html.escape(problem)})" if problem else ""
        return (
            "<span class='sarl-chosen' style='color:#999;font-size:13px;white-space:nowrap'>rating: not "
            f"chosen{why}</span>"
        )
    return (
        "<span class='sarl-chosen' style='font-size:13px;white-space:nowrap'>"
        f"rating: <b>{html.escape(field.logged(value))}</b></span>"
    )


def field_wait(keys: widgets.Textarea, wait: bool) -> None:
    """Show the rating field ``keys`` in its wait state (``wait``) or ready for a rating.

    The wait state: class ``sarl-wait``, a yellow background and the placeholder "wait". The field stays
    enabled (and focused) either way; the window does not use what is typed while it waits.
    """
    if wait:
        keys.add_class("sarl-wait")
    else:
        keys.remove_class("sarl-wait")
    keys.placeholder = "wait\u2026" if wait else FIELD_PLACEHOLDER
    keys.style.background = WAIT_BACKGROUND if wait else None


def make_controls(scale: RatingScale) -> dict[str, widgets.Widget]:
    """The slider, the keyboard field and the buttons.

    The slider has no readout: its value counts only once the rater chose.

    The slider's range starts one step below the scale: its rest position there means "not chosen", so
    any position on the scale, the low end included, is a change the window sees.
    """
    small = {"description_width": "0px"}
    return {
        "slider": widgets.FloatSlider(
            value=scale.low - scale.step,
            min=scale.low - scale.step,
            max=scale.high,
            step=scale.step,
            continuous_update=False,
            readout=False,
            layout=widgets.Layout(width="330px"),
            style=small,
        ).add_class("sarl-slider"),
        # A one-row text area: Enter puts a newline into the value itself, so the kernel sees the rating and
        # the Enter in one ordered state update (a separate "submit" message can overtake typed characters
        # still queued in the front end's state throttle).
        "keys": widgets.Textarea(
            value="",
            placeholder=FIELD_PLACEHOLDER,
            continuous_update=True,
            rows=1,
            layout=widgets.Layout(width="150px", height="30px"),
        ).add_class("sarl-keys"),
        "chosen": widgets.HTML(chosen_html(None)),
        "rate": widgets.Button(
            description="Rate",
            button_style="primary",
            icon="check",
            disabled=True,
            tooltip="Record the chosen rating (Enter in the rating field)",
            layout=widgets.Layout(width="90px"),
        ).add_class("sarl-rate"),
        "zero": widgets.Button(
            description="0: no objective",
            tooltip=f"Rate 0 (key {KEY_ZERO} in the empty rating field)",
            layout=widgets.Layout(width="130px"),
        ).add_class("sarl-zero"),
        "undo": widgets.Button(
            description="Undo",
            button_style="warning",
            icon="undo",
            tooltip=f"Take back the last rating (key {KEY_UNDO} in the empty rating field; logged as an undo "
            "event)",
            layout=widgets.Layout(width="90px"),
        ).add_class("sarl-undo"),
    }


def show_png(out: widgets.Output, png: bytes, alt: str, width: int) -> None:
    """Replace what ``out`` shows by one PNG, ``width`` px wide.

    In one assignment (``clear_output(wait=True)`` + display, no flicker).
    """
    out.outputs = (
        {
            "output_type": "display_data",
            "metadata": {"image/png": {"width": width}},
            "data": {"image/png": base64.b64encode(png).decode("ascii"), "text/plain": alt},
        },
    )


def show_html(out: widgets.Output, text: str, plain: str) -> None:
    out.outputs = (
        {"output_type": "display_data", "metadata": {}, "data": {"text/html": text, "text/plain": plain}},
    )


def say_html(kind: str, text: str) -> str:
    colour = {"ok": "#1b7f3b", "info": "#333", "busy": "#8a6d00", "warn": "#b35c00", "error": "#b00020"}[kind]
    body = html.escape(text).replace("\n", "<br>")
    return f"<div style='color:{colour};font-size:13px;white-space:pre-wrap'>{body}</div>"


def waiting_for(q, cfg) -> str:
    """What the learner computes after the answer to ``q`` (config ``cfg``), shown while it does.

    The initial demonstrations (rated, or compared in a chain: one pair fewer than demos) need no learner."""
    per = 1 if q.segment is None else 4
    n_initial = cfg.n_initial - (cfg.feedback == "comparisons")
    if q.iteration == 0 and q.index + 1 < n_initial * per:
        return "Next demonstration\u2026"
    return (
        "Waiting for the learner: fitting the reward model, choosing the next query by its expected "
        "policy divergence, and simulating the next batch after a policy update when no rollout is "
        f"above \u03bb_a = {cfg.tol:g}\u2026"
    )


def rated_background(learner, segment: int | None) -> list:
    """The earlier ratings drawn behind a query of ``segment`` (None: whole trajectories): ``(traj (800, 2),
    rating)`` of each rating query of that segment the learner holds, in the order asked."""
    return [
        (learner.rollouts[r.rollout].traj, r.rating)
        for r in learner.queries
        if r.segment == segment and r.kind == "rating"
    ]


def question_html(text: str) -> str:
    """The window's question line (HTML) around the question ``text`` (HTML)."""
    return f"<div style='font-size:14px;margin:0 0 2px 0'>{text}</div>"


def answer_text(event) -> str:
    """An answer event in words: "rating 7.5" or "answer 'a'" (a comparison)."""
    if event.event == "compare":
        return f"answer {event.answer!r}"
    return f"rating {event.rating:g}"


def resumed_text(session) -> str:
    """What a reopened window says of ``session``'s answers replayed (its effective rating and compare
    events): "Resumed session 'x': 4 rating(s) replayed from its log." ("... and 2 comparison(s)" when it
    has any)."""
    kinds = [e.event for e in session.effective]
    n_compared = kinds.count("compare")
    also = f" and {n_compared} comparison(s)" if n_compared else ""
    return (
        f"Resumed session {session.name!r}: {len(kinds) - n_compared} rating(s){also} replayed from its log."
    )


def title_html(session, cfg, task: str) -> str:
    """The window's title line (HTML): session, rater, protocol, lambda_a, seed and the log's file."""
    h = session.header
    proto = MANUAL_PROTOCOLS.get(h.protocol)
    what = proto.title if proto else f"{task}, {cfg.reward} GP"
    rater = f" &middot; rater {html.escape(h.rater)}" if h.rater else ""
    return (
        "<div style='font-size:14px'><b>Rating session "
        f"<code>{html.escape(h.session)}</code></b>{rater} "
        f"&middot; {html.escape(what)} &middot; &lambda;<sub>a</sub> = {cfg.tol:g} "
        f"&middot; seed {h.seed} "
        f"<span style='font-size:11px;color:#777'>&middot; log: "
        f"{html.escape(Path(session.path).parent.name + '/' + Path(session.path).name)}"
        f"</span></div>"
    )
