"""Chapter 10's switches and report: each ablation changes its one point only, every switch at its default is
chapter 6's trial bit for bit, and the sampling test, the verdicts and the decisions column read a record.

The bit-for-bit references are digests of tiny-profile trials computed by the code from before the switches
existed (the queries, their ratings and the final trajectory's bytes); learner runs use the tiny profile's
three updates."""

from __future__ import annotations

import dataclasses
import hashlib
import math

import numpy as np
import pytest
import scipy.stats

from sarl_lib import deviations, learner, paths, reward_models, seeding, thesis
from sarl_lib.experts import ComputerExpert, ExpertConfig
from sarl_lib.learner import Query, run_trial
from sarl_lib.report import index, prose
from sarl_lib.report.chapter10 import decision_effects, flags, sampling, save_record, verdict
from sarl_lib.runs import cache, chapter6, chapter10, params

#: (n_queries, digest) of trial 0 (master seed 1) of each cell on the tiny profile, computed by the code
#: before the switches existed.
BEFORE = {
    "viapoint_computer single": (10, "72d6ddb51994498074d2"),
    "viaplane_var_computer multi": (36, "38ce29a109c659a6831f"),
}
#: The leaves of the config and expert dicts each ablation changes (the "one point").
CHANGES = {
    "query_loop": {"cfg.deviations.query_loop"},
    "search_original": {"cfg.gp_method"},
    "search_previous_stop": {"cfg.gp_method"},
    "search_open_box": {"cfg.gp_method"},
    "sigma_points": {"cfg.deviations.sigma_points"},
    "already_in_d": {"cfg.deviations.in_demonstrations"},
    "rating_noise": {"expert.cfg.noise"},
    "noise_level": {"expert.cfg.sigma"},
    "objectiveless": {"expert.cfg.deviations.objectiveless_segments"},
    "lambda_a": {"cfg.tol"},
    "plane_weight": {"cfg.task.w_plane", "expert.task.w_plane"},
    "singularity": {"cfg.task.singularity_penalty", "expert.task.singularity_penalty"},
    "exploration": {"cfg.pibb.std"},
    "plant": {"cfg.arm.controller_quirk", "cfg.arm.ik", "cfg.arm.plant", "cfg.arm.substeps"},
}


def chapter6_cell(cell: str, profile: str = "tiny"):
    experiment, kind = cell.split()
    p = params.resolve(paths.PARAMS / "ch6_experiments" / f"{experiment}.yaml", profile)
    configs, experts, _ = chapter6.configure(thesis.SECTIONS[experiment], p)
    return thesis.SECTIONS[experiment].task, configs[kind], experts[kind]


def leaves(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out |= leaves(v, f"{prefix}{k}.")
        else:
            out[f"{prefix}{k}"] = v
    return out


def described(cfg, expert):
    """Every field of the config and the expert, nested ones as dotted leaves (defaults included)."""
    return leaves({"cfg": dataclasses.asdict(cfg), "expert": dataclasses.asdict(expert)})


def digest(res) -> tuple[int, str]:
    h = hashlib.sha256(np.ascontiguousarray(res.final_traj).tobytes())
    for q in res.queries:
        h.update(repr((q.rollout, q.segment, q.rating)).encode())
    return res.n_queries, h.hexdigest()[:20]


def test_every_ablation_has_its_expected_change():
    assert set(CHANGES) == set(chapter10.BY_NAME)


@pytest.mark.parametrize("name", sorted(CHANGES))
def test_each_ablation_changes_only_its_point(name):
    a, p = chapter10.BY_NAME[name], {"tol_factor": 2.0, "thesis_exploration_std": 10.0}
    cells = [
        f"{e} {k}"
        for e, s in thesis.SECTIONS.items()
        if not s.human
        for k in ("single", "multi")
        if a.affects(e, s.task, k)
    ]
    assert cells, f"{name} affects no cell"
    for cell in cells:
        _, cfg, expert = chapter6_cell(cell, "full")
        before = described(cfg, expert)
        after = described(*a.change(cfg, expert, p))
        changed = {k for k in before.keys() | after.keys() if before.get(k) != after.get(k)}
        assert changed == CHANGES[name], cell


@pytest.mark.parametrize("cell", sorted(BEFORE))
def test_switches_at_their_defaults_give_chapter_6s_trial_bit_for_bit(cell):
    _, cfg, expert = chapter6_cell(cell)
    cfg = dataclasses.replace(cfg, seed=seeding.trial_seed(1, 0), deviations=deviations.LoopDeviations())
    expert = dataclasses.replace(
        expert, cfg=dataclasses.replace(expert.cfg, deviations=deviations.ExpertDeviations())
    )
    assert "deviations" not in cfg.to_dict() and "deviations" not in str(cache.config_dict(expert))
    assert digest(run_trial(cfg, expert)) == BEFORE[cell]


def test_the_original_query_loop_drops_queried_rollouts():
    u = np.array([[0.5], [0.3], [0.2]])
    devs = deviations.LoopDeviations(query_loop="next_candidate")
    assert deviations.candidate_values(deviations.LoopDeviations(), u, [0]) is u
    np.testing.assert_array_equal(deviations.candidate_values(devs, u, [0]), [[-np.inf], [0.3], [0.2]])
    assert deviations.candidate_values(devs, u, [0, 2, 1]) is None


def test_already_in_d_for_any_segment():
    rated = np.array([[False, True, False, False], [False, False, False, False]])
    assert deviations.in_demonstrations(deviations.LoopDeviations(), rated) is rated
    anyseg = deviations.in_demonstrations(deviations.LoopDeviations(in_demonstrations="any_segment"), rated)
    np.testing.assert_array_equal(anyseg, [[True] * 4, [False] * 4])


def test_noisy_objectiveless_segments_get_the_noise():
    _, cfg, expert = chapter6_cell("viaplane_var_computer multi")
    traj = np.tile([0.2, 0.5], (800, 1))
    query = Query(0, 0, 0, 1, traj)  # segment 0: no objective term
    assert expert.rate(query, rng=np.random.default_rng(1)) == 0.0
    noisy = ComputerExpert(
        expert.task,
        dataclasses.replace(
            expert.cfg, deviations=deviations.ExpertDeviations(objectiveless_segments="noisy")
        ),
    )
    # the noise is sigma * N(0, 1) from the same generator: the first standard normal of seed 1 (numpy)
    z = np.random.default_rng(1).standard_normal()
    assert noisy.rate(query, rng=np.random.default_rng(1)) == pytest.approx(noisy.cfg.sigma * z, rel=1e-15)


def test_bad_switch_value_is_refused_by_name():
    with pytest.raises(ValueError, match="query_loop"):
        deviations.LoopDeviations(query_loop="sideways")
    with pytest.raises(ValueError, match="objectiveless_segments"):
        ExpertConfig(deviations=deviations.ExpertDeviations(objectiveless_segments="loud"))


def test_unknown_ablation_is_refused_by_name():
    _, cfg, expert = chapter6_cell("viapoint_computer single")
    with pytest.raises(ValueError, match="wobble"):
        chapter10.cell_variants(
            "viapoint_computer single", "viapoint", cfg, expert, ["wobble"], {}, n_trials=1, n_baseline=1
        )


# -- the report ------------------------------------------------------------------------------------------
def record(ours, ablated, cell="viapoint_computer single", table="table-6-2"):
    def trials(qs):
        return [
            {"viapoint_distance": 0.01, "viaplane_sse_summary": None, "viaplane_sse": None, "n_queries": q}
            for q in qs
        ]

    return {
        "parameters": {"master_seed": 1},
        "cells": {
            cell: {
                "table": table,
                "variants": {
                    "chapter6": {"label": "chapter 6", "point": "", "position": 0, "trials": trials(ours)},
                    "lambda_a": {
                        "label": "lambda_a x 2",
                        "point": "EPD threshold lambda_a",
                        "position": 1,
                        "trials": trials(ablated),
                    },
                },
            }
        },
    }


THESIS = params.thesis_values()  # Table 6-2 single GP: 20.5 ± 3.8 queries


def test_bootstrap_p_matches_the_normal_approximation():
    # 400 draws of N(26, 4): the bootstrap p of two 20-trial means differing by |26 - 20.5| against the
    # normal closed form 2 (1 - Phi(d / (s sqrt(2 / 20)))) with the sample's s, to 0.01 (20,000 resamples).
    x = np.random.default_rng(4).normal(26.0, 4.0, 400)
    s = sampling(x, 20.5, 3.8, seed=1)
    d, sd = abs(x.mean() - 20.5), x.std(ddof=1)
    closed = 2 * (1 - scipy.stats.norm.cdf(d / (sd * math.sqrt(2 / 20))))
    assert s["bootstrap p"] == pytest.approx(closed, abs=0.01)
    assert s["Welch p vs thesis"] == pytest.approx(
        scipy.stats.ttest_ind_from_stats(x.mean(), sd, 400, 20.5, 3.8, 20, equal_var=False).pvalue
    )


def test_verdicts_explained_chance_and_not_explained():
    rng = np.random.default_rng(0)
    high, low = list(26 + 4 * rng.standard_normal(20)), list(20.5 + 3.8 * rng.standard_normal(20))
    rec = record(high, low)
    assert flags(rec, THESIS) == [("viapoint_computer single", "n_queries")]
    assert "explained by lambda_a x 2" in verdict(rec, "viapoint_computer single", "n_queries", THESIS)
    rec = record(high, high)
    text = verdict(rec, "viapoint_computer single", "n_queries", THESIS)
    assert text.startswith("table-6-2") and "not explained by any of the 1 ablations tried" in text
    # outside 20.5 ± 3.8 but a spread of 12: a 20-trial mean lands that far by chance (Welch p ~ 0.2)
    slightly = list((np.array(low) - np.mean(low)) / np.std(low, ddof=1) * 12.0 + 24.5)
    rec = record(slightly, slightly)
    assert "consistent with chance (p = " in verdict(rec, "viapoint_computer single", "n_queries", THESIS)


def test_decisions_column_on_the_index(tmp_path):
    rng = np.random.default_rng(0)
    rec = record(list(26 + 4 * rng.standard_normal(20)), list(20.5 + 3.8 * rng.standard_normal(20)))
    save_record(rec, tmp_path / "results")
    effects = decision_effects(rec, THESIS)
    assert set(effects) == {"EPD threshold lambda_a"}
    page = index.Page(tmp_path, {}, THESIS)
    html = str(index.render_decisions(page).body)
    assert index.EFFECT_COLUMN in html and f"{effects['EPD threshold lambda_a']:.3g}" in html
    assert "explained by" in str(index.render_chapter10(page).body)


@pytest.mark.slow
def test_notebook_builds_the_tables_and_figure_on_the_tiny_profile(tmp_path, monkeypatch):
    import pandas as pd
    import papermill

    for var, sub in (("SARL_REPORT_DIR", "report"), ("SARL_CACHE_DIR", "cache")):
        monkeypatch.setenv(var, str(tmp_path / sub))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    values = params.resolve(paths.PARAMS / "ch10_deviations.yaml", "tiny")
    (tmp_path / "cwd").mkdir()
    papermill.execute_notebook(
        str(paths.NOTEBOOKS / "ch10_deviations.ipynb"),
        str(tmp_path / "out.ipynb"),
        parameters=values,
        kernel_name="python3",
        cwd=str(tmp_path / "cwd"),
        progress_bar=False,
        execution_timeout=1800,
    )
    tables = tmp_path / "report" / "tables"
    # the tiny run's viapoint single-GP query count is flagged (3 updates): sampling, its ablations (chapter 6
    # + 2), the unflagged cells' effects, the decisions table (one row per point of conclusions.yaml)
    assert len(pd.read_csv(tables / "table-10-2.csv")) == 3
    assert len(pd.read_csv(tables / "table-10-4.csv")) == len(prose.discrepancies())
    assert (tmp_path / "report" / "figures" / "fig-10-1-ablation-effects.png").stat().st_size > 10_000
    assert not list((tmp_path / "cwd").iterdir())


def test_the_original_query_loop_goes_on_where_the_thesis_loop_stops(monkeypatch):
    # EPD stubbed to decrease over the batch and stay above lambda_a: the thesis's loop asks the first
    # rollout, finds it (rated now) still the arg max and stops; the original's drops it and asks every
    # other one of the first update's fresh batch in turn.
    def epd(model, cands, batch, h):
        return np.tile(np.linspace(1.0, 0.5, len(cands))[:, None], (1, 1))

    monkeypatch.setattr("sarl_lib.learner.expected_policy_divergence", epd)
    _, cfg, expert = chapter6_cell("viapoint_computer single")
    cfg = dataclasses.replace(cfg, pibb=dataclasses.replace(cfg.pibb, n_updates=1))
    active = {}
    for loop in ("thesis", "next_candidate"):
        c = dataclasses.replace(cfg, deviations=deviations.LoopDeviations(query_loop=loop))
        res = run_trial(c, expert)
        active[loop] = [q.rollout for q in res.queries if q.iteration > 0]
    assert len(active["thesis"]) == 1
    assert (
        active["next_candidate"][0] == active["thesis"][0]
        and len(set(active["next_candidate"])) == cfg.pibb.n_first
    )


def test_latent_sigma_points_drop_the_noise_from_the_spread():
    # The sigma points' spread m(+) - m(-) at a candidate's own input: with the latent std it is smaller
    # than with the predictive std (which adds sigma_n^2), and with_sigma_points sets every GP of a model.
    rng = np.random.default_rng(2)
    X, y = rng.uniform(0, 1, (12, 2)), rng.normal(0, 0.01, 12)
    model = reward_models.empty_model("multi", False)
    for x, r in zip(X, y):
        model = model.add(np.tile(x, (800, 1)), float(r), 1)
    model = model.refit(1, rng=rng, method="trust-region-cvxpy")
    latent = reward_models.with_sigma_points(model, noise=False)
    assert [g.sigma_noise for g in latent.gps] == [False] * 4 and model.gps[1].sigma_noise
    C = X[:3]
    wide, narrow = (m.gps[1].hypothetical_means(C, C) for m in (model, latent))
    spread = lambda h: np.abs(h[:, 0] - h[:, 1]).diagonal()  # noqa: E731
    assert np.all(spread(narrow) < spread(wide))


def test_the_original_plant_is_the_rk4_analytic_arm():
    # The analytic plant with RK4 over 2 sub-steps follows pybullet's within 2 mm (the sub-step error of
    # sim.ArmConfig's docstring is about 1 mm) and is a different trajectory (> 1e-5 m somewhere).
    _, cfg, _ = chapter6_cell("viapoint_computer single")
    thetas = np.random.default_rng(0).normal(0, 100, (2, 2, cfg.dmp.n_basis))
    rk4 = dataclasses.replace(cfg, arm=dataclasses.replace(cfg.arm, plant="analytic_rk4", substeps=2))
    a, b = learner.simulate(thetas, cfg), learner.simulate(thetas, rk4)
    gap = np.abs(a - b).max()
    assert 1e-5 < gap < 2e-3


def test_two_trials_are_judged_by_welch_alone():
    # Two trials cannot be resampled: the bootstrap p is NaN and the verdict rests on Welch's test.
    s = sampling([30.0, 31.0], 20.5, 3.8, seed=1)
    assert math.isnan(s["bootstrap p"]) and s["Welch p vs thesis"] < 0.05
    wide = record([10.0, 40.0], [10.0, 40.0])
    assert "consistent with chance" in verdict(wide, "viapoint_computer single", "n_queries", THESIS)
