"""The numbers of the prose of chapters 1-3 (sarl_lib.report.chapter1 ... chapter3), on small hand-built
inputs whose answers are worked out here by hand."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from sarl_lib import report

approx = pytest.approx


# -- chapter 1 ------------------------------------------------------------------------------------------------

def test_detour_findings():
    detour = pd.DataFrame({
        "viapoint distance [m]": [0.001, 0.003, 0.002, 0.010],
        "path / straight path via viapoint": [1.5, 2.0, 1.2, 3.0],
        "height excursion before t = 3 s [m]": [0.0, 0.02, 0.01, 0.05],  # 0.01 is not "more than 1 cm"
        "distance to goal at t = 8 s [m]": [0.01, 0.02, 0.03, 0.06],
    })
    # initial: at P = viapoint + (3, 4) mm for samples 1-400, then at P + (0.3, 0.4): one 0.5 m jump
    initial = np.zeros((800, 2))
    initial[:400] = (0.303, 0.604)
    initial[400:] = (0.603, 1.004)
    got = report.detour_findings(detour, initial, shortest=0.25)
    assert got.n_runs == 4
    assert got.median_viapoint_distance == approx(0.0025)
    assert (got.median_ratio, got.max_ratio, got.shortest) == approx((1.75, 3.0, 0.25))
    assert got.n_excursion == 2 and got.max_excursion == approx(0.05)
    assert got.mean_goal_distance == approx(0.03)
    assert got.initial_ratio == approx(2.0)
    assert got.initial_viapoint_distance == approx(0.005)


def test_initial_policy_findings():
    original = {"initial_viapoint_sq_distance": 0.05, "initial_viaplane_sse": 0.02,
                "initial_viaplane_sse_gravity_fixed": 0.04}
    got = report.initial_policy_findings(0.051, 0.03, original)
    assert got.viapoint == approx(0.02)  # 0.051 / 0.05 - 1
    assert got.viaplane == approx(0.5)  # 0.03 / 0.02 - 1
    assert got.viaplane_fixed == approx(0.25)  # |0.03 / 0.04 - 1|, below the original: the size only
    assert got.original_viaplane_fixed == 0.04


# -- chapter 2 ------------------------------------------------------------------------------------------------

def test_baseline_findings():
    summaries = {
        "viapoint": {"viapoint_distance_mean": 0.004, "viapoint_distance_std": 0.003, "n_rollouts": 250},
        "viapoint_viaplane": {"viapoint_distance_mean": 0.003, "viapoint_distance_std": 0.0,
                              "viaplane_sse_summary_mean": 0.6, "viaplane_sse_summary_std": 0.2,
                              "viaplane_sse_mean": 99.0, "viaplane_sse_std": 99.0},  # not the summary: unused
    }
    thesis = {
        "table-6-2": {"columns": {"pibb": {"viapoint_distance_mean": 0.002, "viapoint_distance_std": 0.004}}},
        "table-6-4": {"columns": {"pibb": {"viapoint_distance_mean": 0.003, "viapoint_distance_std": 0.0,
                                           "viaplane_sse_mean": 0.4, "viaplane_sse_std": 0.4}}},
    }
    got = report.baseline_findings(summaries, thesis, n_trials=20)
    vp = got.viapoint
    assert (vp.mean, vp.std, vp.thesis_mean, vp.thesis_std) == (0.004, 0.003, 0.002, 0.004)
    # s.e. = sqrt((0.003² + 0.004²) / 20) = 0.005 / sqrt(20)
    assert vp.ratio == approx(2.0) and vp.z == approx(0.002 / (0.005 / math.sqrt(20)))
    assert got.both_viapoint.ratio == approx(1.0) and math.isnan(got.both_viapoint.z)  # no spread on either side
    sse = got.both_sse
    assert (sse.mean, sse.thesis_mean) == (0.6, 0.4)
    # s.e. = sqrt((0.04 + 0.16) / 20) = 0.1
    assert sse.ratio == approx(1.5) and sse.z == approx(2.0)
    assert got.n_rollouts == 250


# -- chapter 3 ------------------------------------------------------------------------------------------------

def test_feature_findings():
    # eight rollouts, constant within each 200-sample segment; three orthogonal zero-mean patterns (Hadamard rows)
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
    got = report.feature_findings(trajs, returns)
    assert (got.min_distance, got.max_distance) == approx((math.hypot(0.05, 0.01),) * 2)
    assert got.top_feature == "mean_y_2" and got.top_r == approx(2 / norm) and got.top_segment == 2
    assert got.viapoint_segment == 2
    assert got.r_mean_x == approx(0.5 / norm)
    assert got.r_mean_y_min == approx(-1 / norm)
    assert got.linear_r2 == approx(1.0)
    assert got.below == 0.5  # v = 0.59 on half of them
    # returns 1.5, -2.5, 3.5, -0.5, 0.5, -3.5, 2.5, -1.5: the 0.9 quantile is 2.8, only rollout 2 (u = 0.35) above it
    assert (got.best_mean_x_min, got.best_mean_x_max) == approx((0.35, 0.35))
    assert (got.mean_x_min, got.mean_x_max) == approx((0.25, 0.35))
    assert got.viapoint_x == 0.3
