"""Entry points for the rating notebook: a session's window, or a form.

Open (create or resume) a session's window, or a form to choose one.
"""

from __future__ import annotations

import html
import os
import time
from pathlib import Path
from typing import Callable

import ipywidgets as widgets
from IPython.display import display

from sarl_lib import paths
from sarl_lib.rating import sessions
from sarl_lib.rating.records import DEFAULT_SCALE
from sarl_lib.rating.sessions import RatingScale, Session, SessionError
from sarl_lib.rating.window import RatingWindow


def open_rating(
    session: str,
    protocol: str,
    *,
    seed: int = 0,
    n_updates: int | None = None,
    feedback: str = "ratings",
    query_cost: tuple[float, float] | None = None,
    rater: str = "",
    ratings_dir: str | Path | None = None,
    draft: bool = True,
    scale: RatingScale = DEFAULT_SCALE,
    double_click_guard: float = 0.4,
    results_folder: str | Path | None = None,
    clock: Callable[[], float] = time.monotonic,
    publish_check: Callable[[sessions.Header], str | None] | None = None,
) -> RatingWindow:
    """Create session ``session`` for manual protocol ``protocol``, or resume it.

    The session is rated by ``rater``. ``ratings_dir`` (default ``ratings/``) holds the finished sessions that
    count. A new session is rated in its drafts folder ``<ratings_dir>/drafts`` (ignored by git and by ``make
    reproduce``) and moved to ``ratings_dir`` when it finishes; ``draft=False`` rates directly in
    ``ratings_dir``. An existing session of that name (finished, or a draft) is resumed; resuming refuses when
    the stored configuration differs from the one ``protocol``, ``seed`` and ``n_updates`` give (pick a new
    session name for a new experiment). ``feedback`` and ``query_cost`` ask for comparisons too (see
    :func:`~sarl_lib.rating.protocols.manual_config`; the window shows a comparison as the pair view,
    :mod:`~sarl_lib.rating.pair_view`); they are part of the experiment a resume checks. ``publish_check``
    (see :class:`RatingWindow`) can keep a finished draft that would not count in ``drafts``; the rating
    notebook passes the chapter-6 runs' check.
    """
    folder = Path(ratings_dir or paths.RATINGS)
    final, drafted = sessions.session_path(session, folder), sessions.session_path(session, folder / "drafts")
    path = next((p for p in (final, drafted) if os.path.lexists(p)), None)
    cfg = sessions.manual_config(
        protocol, seed=seed, n_updates=n_updates, feedback=feedback, query_cost=query_cost
    )
    if path is not None:
        s = Session.open(path)
        try:
            _check_same_experiment(s, protocol, cfg, scale)
        except SessionError:
            s.close()
            raise
    else:
        s = Session.create(drafted if draft else final, cfg, protocol=protocol, scale=scale, rater=rater)
    return RatingWindow(
        s,
        double_click_guard=double_click_guard,
        results_folder=results_folder,
        clock=clock,
        publish_to=folder,
        publish_check=publish_check,
    )


def _check_same_experiment(s: Session, protocol: str, cfg, scale: RatingScale) -> None:
    """Refuse to resume ``s`` as a different experiment.

    Protocol, seed, number of updates, feedback, query cost or scale differ. The rest of the config is the
    session's own (stored in its header, used by the replay), even if the library's defaults have changed
    since it was recorded.
    """
    h = s.header
    stored = h.learner_config()
    diffs = []
    if h.protocol != protocol:
        diffs.append(f"protocol {h.protocol!r} (asked: {protocol!r})")
    if stored.seed != cfg.seed:
        diffs.append(f"seed {stored.seed!r} (asked: {cfg.seed!r})")
    if stored.pibb.n_updates != cfg.pibb.n_updates:
        diffs.append(f"n_updates {stored.pibb.n_updates!r} (asked: {cfg.pibb.n_updates!r})")
    for name in ("feedback", "query_cost"):
        if getattr(stored, name) != getattr(cfg, name):
            diffs.append(f"{name} {getattr(stored, name)!r} (asked: {getattr(cfg, name)!r})")
    if h.scale != scale:
        diffs.append(f"scale {h.scale} (asked: {scale})")
    if diffs:
        raise SessionError(
            f"session {h.session!r} exists with a different experiment: "
            + "; ".join(diffs)
            + ". Resume it with its own settings, or choose a new session name"
        )


def launcher(
    *,
    ratings_dir: str | Path | None = None,
    n_updates: int | None = None,
    double_click_guard: float = 0.4,
    publish_check: Callable[[sessions.Header], str | None] | None = None,
) -> widgets.VBox:
    """A form to choose a protocol and session, then open its window.

    A form to choose a manual protocol and a session name, then open its window below.

    The window opens a new session, or resumes the one of that name; ``form.window`` is the last one opened.
    """
    f = _form_fields(n_updates)
    note, area = widgets.HTML(_existing_note(Path(ratings_dir or paths.RATINGS))), widgets.Output()

    def go(_b) -> None:
        try:
            window = open_rating(
                f["name"].value.strip(),
                f["protocol"].value,
                seed=f["seed"].value,
                n_updates=f["updates"].value,
                feedback=f["feedback"].value,
                rater=f["rater"].value,
                ratings_dir=ratings_dir,
                double_click_guard=double_click_guard,
                publish_check=publish_check,
            )
        except (SessionError, ValueError) as exc:
            note.value = f"<span style='color:#b00020'>Refused: {html.escape(str(exc))}</span>"
            return
        note.value = ""
        area.outputs = ()
        with area:
            display(window.widget)
        form.window = window

    f["start"].on_click(go)
    row = widgets.HBox([f["name"], f["rater"], f["seed"], f["updates"]])
    form = widgets.VBox([widgets.HBox([f["protocol"], f["feedback"]]), row, f["start"], note, area])
    form.window = None
    return form


def _form_fields(n_updates: int | None) -> dict[str, widgets.Widget]:
    """The launcher's inputs and its button.

    Protocol, session name, rater, seed, number of updates, feedback (ratings, comparisons or both).
    """
    wide = {"description_width": "90px"}
    return {
        "protocol": widgets.Dropdown(
            options=[(p.title, p.name) for p in sessions.MANUAL_PROTOCOLS.values()],
            description="Experiment",
            layout=widgets.Layout(width="640px"),
            style=wide,
        ),
        "name": widgets.Text(
            value="",
            placeholder="e.g. alice-viapoint-single-1",
            description="Session",
            layout=widgets.Layout(width="360px"),
            style=wide,
        ),
        "rater": widgets.Text(
            value="",
            placeholder="your name",
            description="Rater",
            layout=widgets.Layout(width="260px"),
            style={"description_width": "50px"},
        ),
        "seed": widgets.BoundedIntText(
            value=0,
            min=0,
            max=2**31 - 1,
            description="Seed",
            layout=widgets.Layout(width="200px"),
            style=wide,
        ),
        "updates": widgets.BoundedIntText(
            value=n_updates or 49,
            min=1,
            max=500,
            description="Updates",
            layout=widgets.Layout(width="200px"),
            style=wide,
        ),
        "feedback": widgets.Dropdown(
            options=[("ratings", "ratings"), ("comparisons", "comparisons"), ("both (EPD picks)", "mixed")],
            value="ratings",
            description="Feedback",
            layout=widgets.Layout(width="240px"),
            style={"description_width": "70px"},
        ),
        "start": widgets.Button(description="Start / resume", button_style="primary", icon="play"),
    }


def _existing_note(folder: Path) -> str:
    """HTML naming the sessions in ``folder``, finished and drafts.

    Empty when there are none.
    """
    existing = [
        f"{p.stem}{' (draft)' if p.parent.name == 'drafts' else ''}"
        for p in sorted(folder.glob("*.jsonl")) + sorted((folder / "drafts").glob("*.jsonl"))
    ]
    if not existing:
        return ""
    return "<span style='color:#666'>existing sessions: " + html.escape(", ".join(existing)) + "</span>"
