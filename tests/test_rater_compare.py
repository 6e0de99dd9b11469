"""A rater's session beside the simulated rater's (sarl_lib.rating.compare), checked with an honest reference:
a session rated by the noise-free computer expert itself agrees with the computer expert exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sarl_lib.experts import ExpertConfig, make_expert
from sarl_lib.figures.rater import rater_figure
from sarl_lib.learner import Learner
from sarl_lib.rating import compare, sessions
from sarl_lib.rating.sessions import RatingScale, Session
from sarl_lib.report.chapter6 import rater_table

#: Wide enough for the hand-coded return (the computer expert's ratings are <= 0).
WIDE = RatingScale(low=-1e3, high=1e3, step=1e-6)


@pytest.fixture(scope="module")
def computer_rated(tmp_path_factory):
    """A finished short multi-GP session, every query rated by the noise-free computer expert."""
    cfg = sessions.manual_config("viapoint_multi", n_updates=1)
    path = sessions.session_path("by-the-computer", tmp_path_factory.mktemp("ratings"))
    expert = make_expert(cfg.task, ExpertConfig(kind="computer", sigma=0.0))
    rng = np.random.default_rng(0)
    learner = Learner(cfg)
    with Session.create(path, cfg, scale=WIDE) as s:
        while (q := learner.ask()) is not None:
            rating = expert.rate(q, rng=rng)
            s.log_rating(q.describe(), rating)
            learner.tell(rating)
    return path, learner


def test_a_session_rated_by_the_computer_expert_agrees_with_it_exactly(computer_rated):
    path, learner = computer_rated
    c = compare.compare_session(path, "computer")
    assert c.session == "by-the-computer" and len(c.rater) == learner.n_queries
    assert np.array_equal(c.rater, c.reference_ratings)
    rows = {r["group"]: r for r in c.per_segment()}
    assert set(rows) == {"segment 1", "segment 2", "segment 3", "segment 4", "all"}
    assert all(r["mean_abs_difference"] == 0.0 for r in rows.values())
    for group in ("segment 2", "all"):  # the viapoint's segment varies; the others are rated 0 (constant)
        assert rows[group]["pearson"] == pytest.approx(1.0, abs=1e-12)
        assert rows[group]["spearman"] == pytest.approx(1.0, abs=1e-12)
    assert all(
        math.isnan(r["pearson"]) or r["pearson"] == pytest.approx(1.0, abs=1e-12) for r in rows.values()
    )


def test_against_the_simulated_rater_the_scales_differ_but_the_order_holds(computer_rated):
    path, _ = computer_rated
    c = compare.compare_session(path)  # default: the simulated rater, on the 0-10 scale
    seg2 = {r["group"]: r for r in c.per_segment()}["segment 2"]
    assert seg2["mean_abs_difference"] > 0.1  # the return is not on the rater's scale
    assert seg2["spearman"] > 0.9  # but the simulated rater is monotone in it (ties from its rounding)


def test_the_report_table_and_figure(computer_rated, tmp_path):
    c = compare.compare_session(computer_rated[0], "computer")
    table = rater_table({"multi": [c]})
    assert list(table.index.get_level_values("segment")) == [
        "segment 1",
        "segment 2",
        "segment 3",
        "segment 4",
        "all",
    ]
    assert (table["mean |rater - reference|"] == 0).all() and rater_table({}) is None
    fig = rater_figure(c, reference_label="computer expert", same_scale=False)
    assert len(fig.axes) == 4
    fig.savefig(tmp_path / "rater.png")


def test_an_unknown_reference_is_refused(computer_rated):
    with pytest.raises(ValueError, match="unknown reference 'person'"):
        compare.compare_session(computer_rated[0], "person")
