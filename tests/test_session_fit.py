"""Trying the window does not change the reproduction: only a session that fits a chapter-6 run counts.

:mod:`sarl_lib.runs.session_fit` compares a session's learner config with the runs that replay its protocol
(the thesis's 49 policy updates under the full profile, params/ch6_experiments/*_human.yaml); the rating
window keeps a finished draft that fits none in ``drafts/`` and says why, and the catalogue stamp of ``make
reproduce`` lists a finished session under ``ratings/`` that fits none as "other settings".
"""

from __future__ import annotations

import pytest
from test_rating import expert_rating

from sarl_lib import pibb
from sarl_lib.rating import launch, sessions
from sarl_lib.report import index
from sarl_lib.runs import ratings_stamp, session_fit


class _Header:
    """What the check reads of a session header: its protocol and learner config."""

    def __init__(self, protocol: str, cfg):
        self.protocol, self._cfg = protocol, cfg

    def learner_config(self):
        return self._cfg


@pytest.mark.parametrize("protocol", sorted(sessions.MANUAL_PROTOCOLS))
def test_a_session_with_the_thesis_settings_fits_and_a_short_one_does_not(protocol):
    thesis = pibb.PIBBConfig().n_updates
    assert thesis == 49  # Table 6-1 (the original's 49 policy updates)
    cfg = sessions.manual_config(protocol, seed=7)
    assert session_fit.why_not_counted(_Header(protocol, cfg)) is None
    why = session_fit.why_not_counted(
        _Header(protocol, sessions.manual_config(protocol, seed=7, n_updates=2))
    )
    assert why and "other settings" in why and f"pibb.n_updates 2 (this run: {thesis})" in why
    # the tiny profile's runs (3 updates) replay a 3-update session, the full profile's do not
    short = _Header(protocol, sessions.manual_config(protocol, n_updates=3))
    assert session_fit.why_not_counted(short, "tiny") is None and session_fit.why_not_counted(short)


def test_an_unknown_protocol_fits_no_run():
    cfg = sessions.manual_config("viapoint_single")
    assert "no chapter-6 run replays" in session_fit.why_not_counted(_Header("custom", cfg))


def _finish(w):
    while w.query is not None:
        w.slider.value = expert_rating(w.query)
        w.rate_button.click()


def test_a_short_session_stays_a_draft_and_the_window_says_why(tmp_path):
    w = launch.open_rating(
        "try",
        "viapoint_single",
        n_updates=1,
        ratings_dir=tmp_path,
        double_click_guard=0.0,
        results_folder=tmp_path / "results",
        publish_check=session_fit.publish_check(),
    )
    _finish(w)
    table = w.results.outputs[0]["data"]["text/html"]
    assert w.session.done is not None and w.session.path == tmp_path / "drafts" / "try.jsonl"
    assert not (tmp_path / "try.jsonl").exists()
    assert "not moved to" in table and "pibb.n_updates 1 (this run: 49)" in table
    assert "does not count in make reproduce" in table


def test_the_stamp_marks_a_finished_session_of_other_settings(tmp_path):
    cfg = sessions.manual_config("viapoint_single", n_updates=3)
    with sessions.Session.create(tmp_path / "short.jsonl", cfg, protocol="viapoint_single") as s:
        s.log_rating({"query": 0, "rollout": 0, "segment": None, "iteration": 0}, 1.0)
        s.log_done(1, 0.01, 0.0)
    assert ratings_stamp.stamp(tmp_path)["sessions"][0]["status"] == "finished"  # no profile: not checked
    (entry,) = ratings_stamp.stamp(tmp_path, "full")["sessions"]
    assert entry["status"] == "other settings" and "pibb.n_updates 3 (this run: 49)" in entry["reason"]
    assert ratings_stamp.stamp(tmp_path, "tiny")["sessions"][0]["status"] == "finished"
    assert ratings_stamp.lines(ratings_stamp.stamp(tmp_path, "full"))[0].endswith(entry["reason"])
    # the index names it, with the reason, among the sessions not used
    report = tmp_path / "report"
    ratings_stamp.write(report / "logs" / ratings_stamp.NAME, tmp_path, "full")
    html = str(index.render_sessions(report))
    assert "1 not used" in html and "other settings" in html and "pibb.n_updates 3 (this run: 49)" in html
