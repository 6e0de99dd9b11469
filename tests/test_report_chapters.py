"""The numbers of the prose of chapters 1-5 (sarl_lib.report.chapter1 ... chapter5), on small hand-built
inputs whose answers are worked out here by hand."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from sarl_lib import gp, gp_search
from sarl_lib.report import chapter1, chapter2, chapter3, chapter4, chapter5
from sarl_lib.runs.walkthrough import EPDBreakdown, EPDRound, EPDWalkthrough

approx = pytest.approx
TR, LB = "trust-region-cvxpy", "lbfgsb"


# -- chapter 1
# ------------------------------------------------------------------------------------------------


def test_detour_findings():
    detour = pd.DataFrame(
        {
            "viapoint distance [m]": [0.001, 0.003, 0.002, 0.010],
            "path / straight path via viapoint": [1.5, 2.0, 1.2, 3.0],
            "height excursion before t = 3 s [m]": [0.0, 0.02, 0.01, 0.05],  # 0.01 is not "more than 1 cm"
            "distance to goal at t = 8 s [m]": [0.01, 0.02, 0.03, 0.06],
        }
    )
    # initial: at P = viapoint + (3, 4) mm for samples 1-400, then at P + (0.3, 0.4): one 0.5 m jump
    initial = np.zeros((800, 2))
    initial[:400] = (0.303, 0.604)
    initial[400:] = (0.603, 1.004)
    got = chapter1.detour_findings(detour, initial, shortest=0.25)
    assert got.n_runs == 4
    assert got.median_viapoint_distance == approx(0.0025)
    assert (got.median_ratio, got.max_ratio, got.shortest) == approx((1.75, 3.0, 0.25))
    assert got.n_excursion == 2 and got.max_excursion == approx(0.05)
    assert got.mean_goal_distance == approx(0.03)
    assert got.initial_ratio == approx(2.0)
    assert got.initial_viapoint_distance == approx(0.005)


def test_initial_policy_findings():
    original = {
        "initial_viapoint_sq_distance": 0.05,
        "initial_viaplane_sse": 0.02,
        "initial_viaplane_sse_gravity_fixed": 0.04,
    }
    got = chapter1.initial_policy_findings(0.051, 0.03, original)
    assert got.viapoint == approx(0.02)  # 0.051 / 0.05 - 1
    assert got.viaplane == approx(0.5)  # 0.03 / 0.02 - 1
    assert got.viaplane_fixed == approx(0.25)  # |0.03 / 0.04 - 1|, below the original: the size only
    assert got.original_viaplane_fixed == 0.04


# -- chapter 2
# ------------------------------------------------------------------------------------------------


def test_baseline_findings():
    summaries = {
        "viapoint": {"viapoint_distance_mean": 0.004, "viapoint_distance_std": 0.003, "n_rollouts": 250},
        "viapoint_viaplane": {
            "viapoint_distance_mean": 0.003,
            "viapoint_distance_std": 0.0,
            "viaplane_sse_summary_mean": 0.6,
            "viaplane_sse_summary_std": 0.2,
            "viaplane_sse_mean": 99.0,
            "viaplane_sse_std": 99.0,
        },  # not the summary: unused
    }
    thesis = {
        "table-6-2": {"columns": {"pibb": {"viapoint_distance_mean": 0.002, "viapoint_distance_std": 0.004}}},
        "table-6-4": {
            "columns": {
                "pibb": {
                    "viapoint_distance_mean": 0.003,
                    "viapoint_distance_std": 0.0,
                    "viaplane_sse_mean": 0.4,
                    "viaplane_sse_std": 0.4,
                }
            }
        },
    }
    got = chapter2.baseline_findings(summaries, thesis, n_trials=20)
    vp = got.viapoint
    assert (vp.mean, vp.std, vp.thesis_mean, vp.thesis_std) == (0.004, 0.003, 0.002, 0.004)
    # s.e. = sqrt((0.003² + 0.004²) / 20) = 0.005 / sqrt(20)
    assert vp.ratio == approx(2.0) and vp.z == approx(0.002 / (0.005 / math.sqrt(20)))
    assert got.both_viapoint.ratio == approx(1.0) and math.isnan(
        got.both_viapoint.z
    )  # no spread on either side
    sse = got.both_sse
    assert (sse.mean, sse.thesis_mean) == (0.6, 0.4)
    # s.e. = sqrt((0.04 + 0.16) / 20) = 0.1
    assert sse.ratio == approx(1.5) and sse.z == approx(2.0)
    assert got.n_rollouts == 250


# -- chapter 3
# ------------------------------------------------------------------------------------------------


def test_feature_findings():
    # eight rollouts, constant within each 200-sample segment; three orthogonal zero-mean patterns (Hadamard
    # rows)
    d_u = np.array([1, 1, 1, 1, -1, -1, -1, -1])
    d_v = np.array([1, -1, 1, -1, 1, -1, 1, -1])
    d_w = np.array([1, 1, -1, -1, 1, 1, -1, -1])
    u, v, w = 0.3 + 0.05 * d_u, 0.6 + 0.01 * d_v, 0.3 + 0.01 * d_w
    trajs = np.zeros((8, 800, 2))
    trajs[:, :200] = (0.0, 0.5)
    trajs[:, 200:400, 0], trajs[:, 200:400, 1] = u[:, None], v[:, None]  # segment 2 holds the viapoint sample
    trajs[:, 400:, 0], trajs[:, 400:, 1] = 0.5, w[:, None]
    returns = 2 * d_v - d_w + 0.5 * d_u  # linear in the features: R² = 1
    norm = math.sqrt(4 + 1 + 0.25)  # corr(returns, pattern) = its weight / sqrt(sum of squared weights)
    got = chapter3.feature_findings(trajs, returns)
    assert (got.min_distance, got.max_distance) == approx((math.hypot(0.05, 0.01),) * 2)
    assert got.top_feature == "mean_y_2" and got.top_r == approx(2 / norm) and got.top_segment == 2
    assert got.viapoint_segment == 2
    assert got.r_mean_x == approx(0.5 / norm)
    assert got.r_mean_y_min == approx(-1 / norm)
    assert got.linear_r2 == approx(1.0)
    assert got.below == 0.5  # v = 0.59 on half of them
    # returns 1.5, -2.5, 3.5, -0.5, 0.5, -3.5, 2.5, -1.5: the 0.9 quantile is 2.8, only rollout 2 (u = 0.35)
    # above it
    assert (got.best_mean_x_min, got.best_mean_x_max) == approx((0.35, 0.35))
    assert (got.mean_x_min, got.mean_x_max) == approx((0.25, 0.35))
    assert got.viapoint_x == 0.3


# -- chapter 4
# ------------------------------------------------------------------------------------------------


def test_bound_table_names_the_sides():
    X, y = np.array([[0.0], [1.0], [3.0], [4.0], [7.0]]), np.array([0.1, -0.2, 0.3, 0.0, 0.5])
    box = gp_search.Bounds.from_data(X, y)
    mid = (box.lower + box.upper) / 2
    on = np.array([box.upper[0], mid[1], box.lower[2]])
    fits = {("a", TR, 0): SimpleNamespace(log_params=on), ("a", LB, 0): SimpleNamespace(log_params=mid)}
    got = chapter4.bound_table({"a": (X, y)}, fits)
    assert got.to_dict("records") == [
        {
            "dataset": "a",
            "method": TR,
            "on lower bound": "log_noise_std",
            "on upper bound": "log_length_scale[0]",
        },
        {"dataset": "a", "method": LB, "on lower bound": "", "on upper bound": ""},
    ]


def test_search_findings():
    rows = [
        ("A", TR, 1, -1.0, 11, True),
        ("A", LB, 1, -1.5, 30, None),
        ("B", TR, 1, -2.2, 7, False),
        ("B", LB, 1, -2.0, 25, None),
        ("A", TR, 5, -0.9, 60, None),
        ("A", LB, 5, -0.95, 150, None),
        ("B", TR, 5, -1.9, 40, None),
        ("B", LB, 5, -1.6, 120, None),
    ]
    search = pd.DataFrame(rows, columns=["dataset", "method", "starts", "lml", "n_evals", "hit_cap"])
    sides = pd.DataFrame(
        [
            ("A", TR, "log_noise_std", "log_length_scale[0]"),
            ("A", LB, "", ""),
            ("B", TR, "", "log_length_scale[0], log_length_scale[1]"),
            ("B", LB, "log_noise_std", ""),
        ],
        columns=["dataset", "method", "on lower bound", "on upper bound"],
    )
    fits = {
        ("A", TR, 0): SimpleNamespace(log_params=np.array([0.1, 2.0, -1.0])),
        ("A", LB, 0): SimpleNamespace(log_params=np.array([0.2, 0.5, -1.1])),
    }
    got = chapter4.search_findings(search, sides, fits)
    assert got.max_gap == approx(0.5) and got.max_gap_dataset == "A"
    assert (got.n_higher, got.n_lower, got.n_datasets) == (1, 1, 2)
    assert got.max_restart_gap == approx(0.3)
    assert (got.n_capped, got.n_one_start) == (1, 2)
    assert got.capped_differences == (("A", "log_signal_std", 2.0, 0.5),)
    assert got.lbfgsb_evals == (25, 30) and got.trust_region_evals == (7, 11)
    assert (got.n_long, got.n_fits, got.max_long) == (2, 4, 2)
    assert got.noise_low == (("A", TR), ("B", LB))


def test_fit_findings():
    # two rated points so far apart that the kernel between them is exp(-200): each predicted on its own as
    # sigma_f² / (sigma_f² + sigma_n²) * y = y / 4 with sigma_f = 1, sigma_n = sqrt(3)
    X = np.array([[0.0, 0.0, 0.0], [1000.0, 10.0, 1.0]])
    y = np.array([4.0, 8.0])
    log_params = np.log([50.0, 5.0, 0.6, 1.0, math.sqrt(3)])
    posts = {"m": gp.posterior(X, y, log_params)}
    got = chapter4.fit_findings(posts, X, np.array([2.0, 3.0]), ("a", "b", "c"), sigma_expert=0.012)
    assert got.rmse["m"] == approx(1.0)  # predictions 1, 2 against 2, 3
    assert (got.y_min, got.y_max) == (2.0, 3.0)
    assert got.noise["m"] == approx(math.sqrt(3))
    # spreads |diff| / sqrt(2) = 707, 7.07, 0.707: relative length scales 0.071, 0.71, 0.85 (raw: c, b
    # shortest)
    assert got.shortest["m"] == ("a", "b")
    assert got.expert_noise_std == approx(0.012 / math.sqrt(12))


def _walk(breakdowns, asked, reasons, *, ids, reused, tol=0.1, update=3):
    rounds = tuple(
        EPDRound(b, a, None if a is None else 0, r, None if a is None else 0.0)
        for b, a, r in zip(breakdowns, asked, reasons)
    )
    K = len(ids)
    return EPDWalkthrough(
        update, tuple(ids), tuple(reused), np.zeros((K, 800, 2)), np.zeros(K), rounds, tol, 10.0
    )


def _breakdown(mean, std, current, epd, sigma_weights=None):
    mean, std, epd = np.asarray(mean, float), np.asarray(std, float), np.asarray(epd, float)
    K = len(mean)
    epd = epd.reshape(K, -1)
    sw = np.zeros((K, epd.shape[1], 2, K)) if sigma_weights is None else sigma_weights
    return EPDBreakdown(mean, std, mean[:, None], std[:, None], np.asarray(current, float), sw, epd)


def test_epd_findings():
    sw = np.zeros((4, 1, 2, 4))
    sw[2, 0, 0, 2], sw[2, 0, 1, 2] = 0.35, 0.1
    first = _breakdown(
        mean=[0.0, -1.0, -0.5, -0.2],
        std=[0.1, 0.3, 0.5, 0.05],
        current=[0.4, 0.1, 0.2, 0.3],
        epd=[0.2, 0.05, 0.5, 0.01],
        sigma_weights=sw,
    )
    second = _breakdown([0.0] * 4, [0.1] * 4, [0.25] * 4, [0.08, 0.02, 0.0, 0.01])
    walk = _walk(
        [first, second],
        [2, None],
        ["asked", "below threshold"],
        ids=(10, 11, 12, 13),
        reused=(True, False, True, False),
    )
    got = chapter4.epd_findings(walk)
    assert (got.update, got.n_batch, got.n_reused, got.n_above, got.tol) == (3, 4, 2, 2, 0.1)
    assert (got.nominee, got.nominee_epd, got.std_rank) == (12, 0.5, 1)
    assert (got.weight, got.weight_rank, got.weight_plus, got.weight_minus) == (0.2, 3, 0.35, 0.1)
    # ranks of EPD 3, 2, 4, 1 and of std 2, 3, 4, 1: sum d² = 2, rho = 1 - 6 * 2 / (4 * 15)
    assert got.rho == approx(0.8)
    assert (got.runner_up, got.runner_up_std, got.runner_up_weight, got.runner_up_epd) == (11, 0.3, 0.1, 0.05)
    assert got.runner_up_can_be_min  # -1.0 - 0.3 below the others' lowest mean, -0.5
    assert got.asked == (12,) and got.last_max_epd == 0.08 and got.last_reason == "below threshold"
    higher = _breakdown([0.0, -0.1, -0.5, -0.2], first.std, first.current, first.epd[:, 0], sw)
    assert not chapter4.epd_findings(
        _walk(
            [higher, second],
            [2, None],
            ["asked", "below threshold"],
            ids=(10, 11, 12, 13),
            reused=(True,) * 4,
        )
    ).runner_up_can_be_min


# -- chapter 5
# ------------------------------------------------------------------------------------------------


def test_segment_epd_findings():
    epd = np.array([[0.0, 0.3, 0.0, 0.0], [0.01, 0.2, 0.7, 0.0], [0.0, 0.4, 0.1, 0.02]])
    seg_std = np.array([[0.0, 0.5, 0.01, 0.0], [0.02, 0.3, 0.2, 0.0], [0.0, 0.6, 0.1, 0.03]])
    first = EPDBreakdown(
        np.zeros(3), np.zeros(3), np.zeros((3, 4)), seg_std, np.ones(3) / 3, np.zeros((3, 4, 2, 3)), epd
    )
    last = EPDBreakdown(
        np.zeros(3),
        np.zeros(3),
        np.zeros((3, 4)),
        seg_std,
        np.ones(3) / 3,
        np.zeros((3, 4, 2, 3)),
        np.full((3, 4), 0.05),
    )
    walk = _walk(
        [first, first, last],
        [1, 2, None],
        ["asked", "asked", "below threshold"],
        ids=(7, 8, 9),
        reused=(False,) * 3,
        tol=0.1,
    )
    got = chapter5.segment_epd_findings(walk)
    assert got.segment_max_epd == (0.01, 0.4, 0.7, 0.02)
    assert got.segment_max_std == (0.02, 0.6, 0.2, 0.03)
    assert (got.segment, got.rollout, got.epd, got.tol) == (3, 8, 0.7, 0.1)
    assert (got.n_asked, got.last_reason, got.last_max_epd) == (2, "below threshold", 0.05)


def test_one_run_findings():
    def q(iteration, segment=None):
        return SimpleNamespace(iteration=iteration, segment=segment)

    def h(model_return, true_return):
        return SimpleNamespace(model_return=model_return, true_return=true_return)

    single = SimpleNamespace(
        viapoint_distance=0.01,
        n_queries=12,
        queries=[q(0)] * 8 + [q(3), q(4), q(9), q(20)],
        history=[h(-1.0, -2.0), h(-0.10, -0.12)],
    )
    multi = SimpleNamespace(
        viapoint_distance=0.02,
        n_queries=35,
        queries=[q(0, s) for s in range(4) for _ in range(8)]
        + [q(2, 3), q(5, 1), q(7, 1)],  # segment 4 asked first
        history=[h(-0.3, -0.25)],
    )
    columns = {
        "single_gp": {
            "viapoint_distance_mean": 0.006,
            "viapoint_distance_std": 0.002,
            "n_queries_mean": 12.5,
            "n_initial_queries": 8,
        },
        "multi_gp": {
            "viapoint_distance_mean": 0.03,
            "viapoint_distance_std": 0.005,
            "n_queries_mean": 34.75,
            "n_initial_queries": 32,
        },
    }
    got = chapter5.one_run_findings({"single": single, "multi": multi}, columns, sigma_single=0.004)
    s, m = got.single, got.multi
    assert (s.viapoint_distance, s.z, s.n_queries, s.n_active) == (0.01, approx(2.0), 12, 4)
    assert s.gap == approx(0.02)
    assert (s.thesis_distance_mean, s.thesis_distance_std, s.thesis_queries, s.thesis_active) == (
        0.006,
        0.002,
        12.5,
        4.5,
    )
    assert (m.z, m.n_queries, m.n_active, m.gap, m.thesis_active) == (
        approx(-2.0),
        35,
        3,
        approx(-0.05),
        2.75,
    )
    assert got.segment_counts == ((2, 2), (4, 1))
    assert got.single_noise_mean == 0.002
