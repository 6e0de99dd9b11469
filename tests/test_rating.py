"""The rating window's logic in plain Python: set the slider's value, click the buttons, read the log file.

ipywidgets fire their callbacks without a kernel or browser (``Button.click()``), and the window shows its
figures by replacing ``Output.outputs``, so what it displays can be read back here.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_identical

from sarl_lib import tasks
from sarl_lib.learner import Learner
from sarl_lib.rating import launch, panels, sessions
from sarl_lib.rating.sessions import SessionError

NOTEBOOK = Path(__file__).resolve().parent.parent / "notebooks" / "rating.ipynb"


def expert_rating(query, task: str = "viapoint") -> float:
    """A stand-in for a person on the 0-10 scale: 10 at the viapoint, less further away (segments without
    an objective get 0, as the thesis's expert rated them)."""
    d = float(np.linalg.norm(query.traj[tasks.VIAPOINT_SAMPLE - 1] - np.asarray(tasks.VIAPOINT)))
    if query.segment not in (None, 1):
        return 0.0
    return round(float(np.clip(10.0 - 40.0 * d, 0.0, 10.0)), 1)


def _window(tmp_path, name="s", protocol="viapoint_single", n_updates=2, **kw):
    kw.setdefault("double_click_guard", 0.0)
    return launch.open_rating(
        name, protocol, n_updates=n_updates, ratings_dir=tmp_path, results_folder=tmp_path / "results", **kw
    )


def _events(path):
    return [json.loads(line) for line in Path(path).read_text().splitlines()[1:]]


def _shown_alt(out):
    return out.outputs[0]["data"]["text/plain"] if out.outputs else None


def _rate_by_click(w, value):
    w.slider.value = value
    w.rate_button.click()


def _rate_by_keys(w, text):
    """Type ``text`` into the rating field and press Enter (a newline in the field's value)."""
    w.keys.value = text
    w.keys.value = text + "\n"


def test_a_new_session_shows_the_first_query(tmp_path):
    w = _window(tmp_path)
    assert w.query.index == 0 and w.query.iteration == 0 and w.query.segment is None
    assert "Query 1" in w.counters.value and "iteration 0 of 2" in w.counters.value
    assert "rollouts used 8" in w.counters.value
    assert _shown_alt(w.plot) == "rating window, query 0"
    assert w.plot.outputs[0]["data"]["image/png"]  # a PNG is shown
    s = w.slider
    assert (s.max, s.step, s.continuous_update) == (10.0, 0.1, False) and s.value < 0.0  # at rest: not chosen
    assert w.chosen is None and w.rate_button.disabled and w.undo_button.disabled  # nothing preset
    assert "not chosen" in w.chosen_label.value
    assert _events(w.session.path) == []


def test_slider_and_click_log_the_rating_and_show_the_next_query(tmp_path):
    w = _window(tmp_path)
    first = w.query
    _rate_by_click(w, 6.3)
    (event,) = _events(w.session.path)
    assert (event["event"], event["query"], event["rollout"], event["segment"], event["rating"]) == (
        "rate",
        0,
        first.rollout_id,
        None,
        6.3,
    )
    assert w.query.index == 1 and w.learner.ask().index == 1
    assert _shown_alt(w.plot) == "rating window, query 1" and w.shown["n_background"] == 1
    assert "Query 2" in w.counters.value and "ratings in effect 1" in w.counters.value
    assert w.chosen is None and w.rate_button.disabled  # the next query starts with no rating chosen
    assert "Saved: query 1 rated 6.3" in w.message_text
    assert not w.undo_button.disabled


def test_nan_from_the_slider_is_refused_and_nothing_logged(tmp_path):
    w = _window(tmp_path)
    before = w.session.path.read_bytes()
    w.slider.value = float("nan")  # the FloatSlider accepts NaN (it only clamps numbers)
    assert math.isnan(w.slider.value)
    w.rate_button.click()
    assert w.chosen is None and w.rate_button.disabled
    assert "Refused" in w.message_text and "choose a rating first" in w.message_text
    assert w.session.path.read_bytes() == before and w.query.index == 0
    with pytest.raises(SessionError, match="finite"):
        w.rate(float("inf"))


@pytest.mark.parametrize("value", [12.0, -0.5, 10.05])
def test_values_outside_the_scale_are_refused(tmp_path, value):
    w = _window(tmp_path)
    before = w.session.path.read_bytes()
    with pytest.raises(SessionError, match=f"rating {value!r} is outside the scale 0 ... 10"):
        w.rate(value)
    assert w.session.path.read_bytes() == before and w.query.index == 0
    w.slider.value = value  # the slider clamps into its range; below the scale is its rest: none chosen
    assert w.slider.min <= w.slider.value <= 10.0
    assert w.chosen is None if value < 0 else w.chosen == 10.0


def test_a_rating_for_a_query_that_is_not_pending_is_refused(tmp_path):
    w = _window(tmp_path)
    stale = w.query
    _rate_by_click(w, 5.0)
    w.query = stale  # e.g. a window still showing an answered query
    before = w.session.path.read_bytes()
    w.slider.value = 4.0
    w.rate_button.click()
    assert "Refused" in w.message_text and "query index 0 is not pending" in w.message_text
    assert w.session.path.read_bytes() == before
    with pytest.raises(ValueError, match="pending query is 1"):
        w.learner.tell(4.0, query_index=0)


def test_undo_is_an_event_and_shows_the_query_again(tmp_path):
    w = _window(tmp_path)
    for v in (2.0, 4.0, 7.5):
        _rate_by_click(w, v)
    assert w.query.index == 3
    w.slider.value = 1.0
    w.undo_button.click()
    events = _events(w.session.path)
    assert [e["event"] for e in events] == ["rate", "rate", "rate", "undo"]
    assert events[-1]["undoes"] == 3 and events[-1]["query"] == 2
    assert w.query.index == 2 and w.learner.ask().index == 2 and w.chosen is None
    assert "Undone: query 3" in w.message_text and "(1 undone)" in w.counters.value
    w.undo_button.click()
    assert w.query.index == 1
    _rate_by_click(w, 9.0)
    assert sessions.read_session(w.session.path).effective[-1].rating == 9.0
    assert [e.rating for e in w.session.effective] == [2.0, 9.0]
    assert w.query.index == 2


def test_undo_with_nothing_rated_is_refused(tmp_path):
    w = _window(tmp_path)
    w.undo_button.click()
    assert "Refused: nothing to undo" in w.message_text
    assert _events(w.session.path) == []


def test_reopening_resumes_at_the_query_where_it_stopped(tmp_path):
    w = _window(tmp_path)
    for v in (2.0, 4.0, 7.5):
        _rate_by_click(w, v)
    w.undo_button.click()
    _rate_by_click(w, 8.0)
    expected = w.query
    w.session.close()  # as if the notebook were closed

    again = _window(tmp_path)
    assert again.query.index == 3 == expected.index
    assert (again.query.rollout_id, again.query.segment) == (expected.rollout_id, expected.segment)
    assert np.array_equal(again.query.traj, expected.traj)
    assert [q.rating for q in again.learner.queries] == [2.0, 4.0, 8.0]
    assert again.shown["n_background"] == 3 and "Resumed session 's': 3 rating(s)" in again.message_text
    _rate_by_click(again, 5.5)
    assert [e.rating for e in sessions.read_session(again.session.path).effective] == [2.0, 4.0, 8.0, 5.5]


def test_an_older_window_on_the_same_session_refuses_to_write(tmp_path):
    old = _window(tmp_path)
    new = _window(tmp_path)  # e.g. the cell was run again in the same kernel
    before = old.session.path.read_bytes()
    _rate_by_click(old, 3.0)
    assert "reopened elsewhere" in old.message_text and old.session.path.read_bytes() == before
    _rate_by_click(new, 3.0)
    assert len(_events(new.session.path)) == 1


def test_segmented_queries_show_the_segment_and_its_earlier_ratings(tmp_path):
    w = _window(tmp_path, protocol="viapoint_multi")
    assert w.query.segment == 0 and "segment 1 of 4" in w.counters.value
    for v in (0.0, 6.0, 0.0, 0.0):  # rollout 0, segments 1..4
        _rate_by_click(w, v)
    assert (w.query.index, w.query.segment) == (4, 0) and w.shown["n_background"] == 1
    _rate_by_click(w, 0.0)
    assert (w.query.segment, w.shown["n_background"]) == (1, 1)  # only the rating of segment 2


def test_double_clicks_are_ignored(tmp_path):
    now = [100.0]
    w = _window(tmp_path, double_click_guard=0.4, clock=lambda: now[0])
    now[0] += 0.1  # a second click that reached the kernel right after the query appeared
    _rate_by_click(w, 5.0)
    assert "Ignored" in w.message_text and _events(w.session.path) == []
    now[0] += 0.1
    w.rate_button.click()  # a deliberate click: acts
    assert [e["rating"] for e in _events(w.session.path)] == [5.0] and w.query.index == 1


def test_keys_typed_the_moment_a_query_appears_are_taken_repeated_ones_are_not(tmp_path):
    """The field is guarded by its text, not the clock: a text extending the one acted on was typed before
    the browser got the emptied field (a repeated Enter or key); new typing acts at once."""
    now = [100.0]
    w = _window(tmp_path, protocol="viapoint_multi", double_click_guard=0.4, clock=lambda: now[0])
    ratings = lambda: [e["rating"] for e in _events(w.session.path)]  # noqa: E731
    _rate_by_keys(w, "6.5")  # 0 s after the query appeared: taken
    assert ratings() == [6.5] and w.query.index == 1 and w.keys.value == ""
    for stale in ("6.5\n\n", "6.5\n\nz"):  # a second Enter, then a key, sent before the field was emptied
        w.keys.value = stale
        assert "was typed before the query appeared, not used" in w.message_text
        assert ratings() == [6.5] and w.query.index == 1 and w.keys.value == "" and w.chosen is None
    w.keys.value = "z"  # new typing: taken
    assert ratings() == [6.5, 0.0] and w.query.index == 2
    w.keys.value = "zz"  # a repeated key
    assert ratings() == [6.5, 0.0] and "Ignored" in w.message_text
    w.keys.value = "3"
    now[0] += 1.0
    w.rate_button.click()  # a click with "3" in the field ...
    w.keys.value = "3\n"  # ... and an Enter after it, sent before the field was emptied
    assert ratings() == [6.5, 0.0, 3.0] and w.query.index == 3
    _rate_by_keys(w, "3")  # new typing after the click: taken at once
    assert ratings() == [6.5, 0.0, 3.0, 3.0] and w.query.index == 4
    now[0] += 1.0
    w.zero_button.click()  # a click with the field empty: only the clock can tell a key sent just after it
    _rate_by_keys(w, "5")
    assert ratings() == [6.5, 0.0, 3.0, 3.0, 0.0]
    assert "Ignored: '5' was typed before the query appeared, not used" in w.message_text
    now[0] += 1.0
    w.keys.value = "5\n\n"  # Enter again, later: taken
    assert ratings() == [6.5, 0.0, 3.0, 3.0, 0.0, 5.0]


def test_a_failing_learner_keeps_the_rating_in_the_log_and_undo_recovers(tmp_path, monkeypatch):
    w = _window(tmp_path)

    def broken(*args, **kwargs):
        raise RuntimeError("simulated failure in the learner")

    monkeypatch.setattr(w.learner, "tell", broken)
    _rate_by_click(w, 4.0)
    assert "RuntimeError: simulated failure" in w.message_text
    assert [e["rating"] for e in _events(w.session.path)] == [4.0]  # saved before the learner ran
    assert w.rate_button.disabled and w.zero_button.disabled and not w.undo_button.disabled
    w.undo_button.click()  # rebuilds a fresh learner from the log
    assert w.query.index == 0 and not w.zero_button.disabled and w.rate_button.disabled  # open, none chosen
    _rate_by_click(w, 4.5)
    assert [e.rating for e in w.session.effective] == [4.5] and w.query.index == 1


def test_an_existing_session_with_another_experiment_is_refused(tmp_path):
    w = _window(tmp_path)
    _rate_by_click(w, 5.0)
    w.session.close()
    before = w.session.path.read_bytes()
    with pytest.raises(
        SessionError, match="different experiment: protocol 'viapoint_single'.*'viapoint_multi'"
    ):
        _window(tmp_path, protocol="viapoint_multi")
    with pytest.raises(SessionError, match="n_updates 2 \\(asked: 3\\)"):
        _window(tmp_path, n_updates=3)
    with pytest.raises(SessionError, match="seed 0 \\(asked: 5\\)"):
        _window(tmp_path, seed=5)
    assert w.session.path.read_bytes() == before


# -- a whole (short) session, its results, and the headless replay ------------------------------------------
@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A complete 2-update session, rated through the slider and the Rate button."""
    folder = tmp_path_factory.mktemp("finished")
    w = launch.open_rating(
        "done",
        "viapoint_single",
        n_updates=2,
        ratings_dir=folder,
        double_click_guard=0.0,
        results_folder=folder / "results",
    )
    progress_seen = {_shown_alt(w.progress)}
    while w.query is not None:
        _rate_by_click(w, expert_rating(w.query))
        progress_seen.add(_shown_alt(w.progress))
    return w, folder, progress_seen


def test_a_finished_session_shows_and_logs_its_results(finished):
    w, folder, progress_seen = finished
    r = w.result
    assert r.n_queries == len(w.session.effective) >= 8 and r.n_initial_queries == 8
    assert "Finished" in w.counters.value and _shown_alt(w.plot) == "final noiseless rollout"
    table = w.results.outputs[0]["data"]["text/html"]
    assert "Distance viapoint" in table and f"{r.viapoint_distance:.2e}" in table
    assert f"<b>{r.n_queries}</b>" in table
    done = w.session.done
    assert (done.n_queries, done.viapoint_distance, done.viaplane_sse) == (
        r.n_queries,
        r.viapoint_distance,
        r.viaplane_sse,
    )
    # the progress panel was redrawn after each policy update (3 records: after 0, 1 and 2 updates)
    assert {f"learning progress after {k} record(s)" for k in (1, 2, 3)} <= progress_seen
    assert w.session.path == folder / "done.jsonl" and not (folder / "drafts" / "done.jsonl").exists()
    assert "saved to" in table and "counts in make reproduce" in table  # the finished draft was published
    saved = json.loads((folder / "results" / "done.json").read_text())
    assert saved["results"] == sessions.results_summary(r)
    assert w.rate_button.disabled
    with pytest.raises(SessionError, match="finished"):
        w.rate(5.0)


def test_session_results_replays_the_log_to_the_same_result(finished):
    w, _, _ = finished
    r = sessions.session_results(w.session.path)
    assert (r.viapoint_distance, r.viaplane_sse, r.n_queries) == (
        w.result.viapoint_distance,
        w.result.viaplane_sse,
        w.result.n_queries,
    )
    assert np.array_equal(r.final_traj, w.result.final_traj)
    assert r.queries == w.result.queries


@pytest.mark.slow
def test_the_notebook_replays_a_recorded_session_headless(finished, tmp_path, monkeypatch):
    import papermill

    w, folder, _ = finished
    report = tmp_path / "report"
    monkeypatch.setenv("SARL_REPORT_DIR", str(report))
    papermill.execute_notebook(
        str(NOTEBOOK),
        str(tmp_path / "out.ipynb"),
        kernel_name="python3",
        parameters={"interactive": False, "session": "done", "ratings_dir": str(folder)},
        cwd=str(tmp_path),
        progress_bar=False,
        execution_timeout=600,
    )
    headless = json.loads((report / "sessions" / "done.json").read_text())
    interactive = json.loads((folder / "results" / "done.json").read_text())
    assert headless["results"] == interactive["results"]
    assert headless["learning_curve"] == interactive["learning_curve"]
    assert (report / "sessions" / "done-trajectory.png").stat().st_size > 0


def test_undo_after_the_end_reopens_the_last_query(tmp_path):
    w = _window(tmp_path, n_updates=1)
    while w.query is not None:
        _rate_by_click(w, expert_rating(w.query))
    n = len(w.session.effective)
    w.undo_button.click()
    assert (
        w.query.index == n - 1
        and w.session.done is None
        and not w.zero_button.disabled
        and not w.slider.disabled
    )
    _rate_by_click(w, 3.0)
    assert w.query is None and w.session.done.n_queries == n
    assert sessions.session_results(w.session.path).n_queries == n


def test_the_rating_is_on_disk_before_the_learner_runs(tmp_path, monkeypatch):
    w = _window(tmp_path)
    real_tell = w.learner.tell
    seen = []

    def tell(rating, query_index=None):
        seen.append([e.rating for e in sessions.read_session(w.session.path).effective])
        real_tell(rating, query_index=query_index)

    monkeypatch.setattr(w.learner, "tell", tell)
    _rate_by_click(w, 3.3)
    assert seen == [[3.3]] and w.query.index == 1


def test_the_launcher_opens_a_window_for_the_chosen_experiment(tmp_path):
    form = launch.launcher(ratings_dir=tmp_path, n_updates=2, double_click_guard=0.0)
    top, row, start, note, _ = form.children
    protocol, feedback = top.children
    name, rater, seed, updates = row.children
    protocol.value = "advancedx_multi"
    name.value = "bad name"
    start.click()
    assert form.window is None and "Refused" in note.value and "invalid session name" in note.value
    name.value, rater.value = "carol", "Carol"
    start.click()
    w = form.window
    assert w.session.header.protocol == "advancedx_multi" and w.cfg.tol == 0.03 and w.cfg.pibb.n_updates == 2
    assert w.query.segment == 0 and (tmp_path / "drafts" / "carol.jsonl").exists()  # a draft until finished
    assert w.session.header.rater == "Carol" and not (tmp_path / "carol.jsonl").exists()
    assert w.cfg.feedback == "ratings"
    # the feedback is the session's: a resume with another one is refused by name, a new name takes it
    feedback.value = "mixed"
    start.click()
    assert form.window is w and "feedback &#x27;ratings&#x27; (asked: &#x27;mixed&#x27;)" in note.value
    name.value = "carol-both"
    start.click()
    assert form.window.cfg.feedback == "mixed" and form.window.session.header.protocol == "advancedx_multi"


# -- keyboard ------------------------------------------------------------------------------------------------
def test_digits_and_enter_rate_z_rates_zero_u_undoes(tmp_path):
    w = _window(tmp_path, protocol="viapoint_multi")
    w.keys.value = "7."  # typing: each keystroke reaches the kernel
    assert w.chosen == 7.0 and not w.rate_button.disabled and abs(w.slider.value - 7.0) < 1e-9
    w.keys.value = "7.x"  # not a rating: none chosen
    assert w.chosen is None and w.rate_button.disabled
    _rate_by_keys(w, "6.5")
    assert [e["rating"] for e in _events(w.session.path)] == [6.5] and w.query.index == 1
    assert w.keys.value == "" and w.chosen is None
    w.keys.value = "\n"  # Enter with nothing typed: refused, nothing logged
    assert "choose a rating first" in w.message_text and len(_events(w.session.path)) == 1
    w.keys.value = "z"  # segment 2 of rollout 0 ... the key rates 0 at once
    assert [e["rating"] for e in _events(w.session.path)] == [6.5, 0.0] and w.query.index == 2
    w.keys.value = "u"
    assert [e["event"] for e in _events(w.session.path)] == ["rate", "rate", "undo"] and w.query.index == 1
    assert w.keys.value == "" and "Undone: query 2" in w.message_text
    w.zero_button.click()
    assert [e.rating for e in w.session.effective] == [6.5, 0.0]


def test_the_field_is_a_number_field_letters_act_only_alone(tmp_path):
    """Typing nan / inf never acts; Enter refuses what is no rating with its reason and logs nothing."""
    w = _window(tmp_path, protocol="viapoint_multi")
    for typed, reason in [
        ("nan", "'nan' is not a rating"),
        ("inf", "'inf' is not a rating"),
        ("1e1", "'1e1' is not a rating"),
        ("11", "11 is outside 0\u201310"),
        ("7,5", "use a point, not a comma: 7.5"),
        ("7.25", "one decimal: 7.25"),
    ]:
        for i in range(1, len(typed) + 1):  # every keystroke reaches the kernel: none acts
            w.keys.value = typed[:i]
            assert _events(w.session.path) == [] and w.query.index == 0, typed[:i]
        assert w.chosen is None and w.rate_button.disabled and html.escape(reason) in w.chosen_label.value
        w.keys.value = typed + "\n"
        assert w.message_text.startswith(f"Refused: {reason}") and "nothing was logged" in w.message_text
        assert _events(w.session.path) == [] and w.query.index == 0 and w.keys.value == ""
    w.keys.value = "7.3"
    assert "rating: <b>7.3</b>" in w.chosen_label.value  # the readout shows the rating as logged
    w.keys.value = "7.3\n"
    assert [e["rating"] for e in _events(w.session.path)] == [7.3]
    assert w.message_text == "Saved: query 1 rated 7.3. Now query 2."
    w.keys.value = "-0\n"
    assert json.dumps(_events(w.session.path)[-1]["rating"]) == "0.0"
    with pytest.raises(SessionError, match="one decimal: 7.25"):  # the window's API checks the step too
        w.rate(7.25)


def test_the_field_keeps_the_focus_while_the_learner_works_and_reports_keys_typed_then(tmp_path):
    """Not disabled, in its wait state, while the learner computes; keys typed then are not used, said so."""
    w = _window(tmp_path)
    seen = []
    tell = w.learner.tell

    def watched(*args, **kwargs):
        k = w.keys
        seen.append((k.disabled, "sarl-wait" in k._dom_classes, k.placeholder, k.style.background))
        return tell(*args, **kwargs)

    w.learner.tell = watched
    _rate_by_keys(w, "7")
    assert seen == [(False, True, "wait\u2026", panels.WAIT_BACKGROUND)]
    k = w.keys
    assert (k.disabled, "sarl-wait" in k._dom_classes, k.placeholder, k.style.background) == (
        False,
        False,
        panels.FIELD_PLACEHOLDER,
        None,
    )
    for late in ("7\n4", "7\n4\n"):  # "4" and Enter typed while the learner worked, delivered after
        w.keys.value = late
        assert (
            "Ignored: '4" in w.message_text and "typed before the query appeared, not used" in w.message_text
        )
        assert [e["rating"] for e in _events(w.session.path)] == [7.0] and w.query.index == 1
    _rate_by_keys(w, "4")  # typed once the query is shown: taken
    assert [e["rating"] for e in _events(w.session.path)] == [7.0, 4.0]


def test_a_keyboard_session_replays_headless_to_the_same_learner_state(tmp_path):
    w = _window(tmp_path, n_updates=1)
    typed = 0
    while w.query is not None:
        r = expert_rating(w.query)
        if typed == 3:
            _rate_by_keys(w, "9")
            w.keys.value = "u"  # one undo along the way
        _rate_by_keys(w, f"{r:g}")
        typed += 1
    headless = sessions.replay(sessions.Session.open(w.session.path, readonly=True))
    assert_same_learner(headless, w.learner)


def assert_same_learner(a, b) -> None:
    """Bit-for-bit equality of two learners' state: events, rated rollouts, policy, history, reward model."""
    assert a.events == b.events
    for name in ("queries", "history", "theta", "model", "n_rollouts"):
        assert_identical(getattr(a, name), getattr(b, name), name)
    rated = [[x.rollouts[q.rollout].traj for q in x.queries] for x in (a, b)]
    assert_identical(*rated, "rated rollouts")
    assert_identical(a.ask(), b.ask(), "pending query")
    if a.ask() is not None:
        assert np.array_equal(a.ask().traj, b.ask().traj)


def test_undo_with_the_memo_equals_a_fresh_replay_bit_for_bit(tmp_path):
    w = _window(tmp_path, protocol="viapoint_multi", n_updates=1)
    while w.query is not None and w.query.iteration == 0 or (w.query is not None and w.query.index < 34):
        _rate_by_click(w, expert_rating(w.query))
    assert w.memo.misses["simulate"] > 0 and w.memo.misses["fit"] > 0
    hits = dict(w.memo.hits)
    w.undo_button.click()
    # the replay took rollouts and fits from the memo (a search option the memo does not key on, passed by the
    # learner, would send every fit past it)
    assert w.memo.hits["simulate"] > hits["simulate"] and w.memo.hits["fit"] > hits["fit"]
    fresh = Learner.replay(w.cfg, [e.rating for e in w.session.effective])  # no memo: computed anew
    assert_same_learner(w.learner, fresh)
