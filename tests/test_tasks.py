"""Tests of sarl_lib.tasks on hand-built trajectories with closed-form returns (facts §2)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sarl_lib import features, reward_models, tasks
from sarl_lib.figures import trajectories

VIA = tasks.TaskConfig(task="viapoint")
BOTH = tasks.TaskConfig(task="viapoint_viaplane")


def flat(x: float = 0.1, y: float = 0.2) -> np.ndarray:
    """A trajectory resting at (x, y): ||p|| = 0.22 m, far from the 0.9 m singularity radius."""
    return np.tile([x, y], (800, 1)).astype(float)


def with_viapoint_offset() -> np.ndarray:
    """p_300 = v + (0.03, -0.04): distance 0.05 m; neighbouring samples far off to catch off-by-one errors."""
    traj = flat(0.5, 0.0)  # x on the plane, so the plane term is 0
    traj[298], traj[300] = (0.0, 0.0), (0.0, 0.0)
    traj[299] = (0.33, 0.56)
    return traj


def with_plane_ramp() -> np.ndarray:
    """x_k - 0.5 = (k - 600) 1e-3 for k = 601..800 and x_600 far off: SSE = 1e-6 * 200*201*401/6."""
    traj = flat(0.5, 0.3)
    traj[600:, 0] = 0.5 + 1e-3 * np.arange(1, 201)
    traj[599, 0] = 0.8  # (0.8 - 0.5)^2 = 0.09 would show; ||p|| = 0.854 stays below the radius
    traj[299] = tasks.VIAPOINT  # viapoint met: distance 0
    return traj


RAMP_SSE = 1e-6 * 200 * 201 * 401 / 6


def test_constants():
    assert tasks.VIAPOINT == (0.3, 0.6) and tasks.VIAPOINT_SAMPLE == 300
    assert tasks.PLANE_X == 0.5 and tasks.PLANE_SAMPLES == (601, 800)
    assert tasks.SEGMENTS == ((1, 200), (201, 400), (401, 600), (601, 800))
    assert [tasks.segment_of(k) for k in (1, 200, 201, 300, 600, 601, 800)] == [0, 0, 1, 1, 2, 3, 3]


def test_viapoint_distance_closed_form():
    assert tasks.viapoint_distance(with_viapoint_offset()) == pytest.approx(0.05, abs=1e-15)
    assert tasks.viaplane_sse(with_viapoint_offset()) == 0.0


def test_viaplane_sse_closed_form_over_samples_601_to_800():
    assert tasks.viaplane_sse(with_plane_ramp()) == pytest.approx(RAMP_SSE, rel=1e-12)  # 2.6867 m^2
    assert tasks.viapoint_distance(with_plane_ramp()) == 0.0


def test_viapoint_task_returns_squared_distance_in_segment_2_only():
    traj = with_viapoint_offset()
    seg = tasks.true_segment_returns(traj, VIA)
    np.testing.assert_allclose(seg, [0.0, -0.0025, 0.0, 0.0], rtol=1e-12, atol=0)
    assert tasks.true_return(traj, VIA) == pytest.approx(-0.0025, rel=1e-12)
    assert seg.sum() == pytest.approx(tasks.true_return(traj, VIA), rel=1e-15)


def test_viaplane_task_weighted_terms_and_decomposition():
    task = tasks.TaskConfig(task="viapoint_viaplane", w_point=2.0, w_plane=3.0)
    traj = with_plane_ramp()
    traj[299] = (0.33, 0.56)  # distance 0.05 again
    seg = tasks.true_segment_returns(traj, task)
    np.testing.assert_allclose(seg, [0.0, -2.0 * 0.0025, 0.0, -3.0 * RAMP_SSE], rtol=1e-12, atol=0)
    assert tasks.true_return(traj, task) == pytest.approx(-2.0 * 0.0025 - 3.0 * RAMP_SSE, rel=1e-12)
    assert seg.sum() == pytest.approx(tasks.true_return(traj, task), rel=1e-14)


def test_singularity_penalty_per_segment_and_over_the_whole_trajectory():
    traj = flat()
    traj[299] = tasks.VIAPOINT
    traj[600:, 0] = 0.5
    base = tasks.true_return(traj, BOTH)
    assert base == 0.0 and not tasks.singular(traj)
    edge = traj.copy()
    edge[450] = (0.9, 0.0)  # exactly at the radius: not penalised (strict >)
    assert tasks.true_return(edge, BOTH) == 0.0
    one = traj.copy()
    one[450] = (0.6, 0.76)  # ||p|| = 0.968 in segment 3 (index 2)
    assert tasks.singular(one)
    np.testing.assert_array_equal(tasks.true_segment_returns(one, BOTH), [0.0, 0.0, -10.0, 0.0])
    assert tasks.true_return(one, BOTH) == -10.0  # one segment penalised: sum == whole-trajectory return
    two = one.copy()
    two[50] = (0.0, 0.95)  # and in segment 1 (index 0)
    np.testing.assert_array_equal(tasks.true_segment_returns(two, BOTH), [-10.0, 0.0, -10.0, 0.0])
    assert tasks.true_return(two, BOTH) == -10.0  # counted once over the whole trajectory
    # the viapoint task has no singularity penalty (VPSingleSegmentExpert / VPMultiSegmentExpert)
    assert tasks.true_return(two, VIA) == 0.0
    assert np.all(tasks.true_segment_returns(two, VIA) == 0.0)


def test_batches_match_single_trajectories():
    trajs = np.stack([with_viapoint_offset(), with_plane_ramp(), flat()])
    trajs[2, 450] = (0.0, 0.95)
    for fn in (tasks.viapoint_distance, tasks.viaplane_sse, tasks.singular):
        np.testing.assert_array_equal(fn(trajs), [fn(t) for t in trajs])
    for task in (VIA, BOTH):
        np.testing.assert_array_equal(
            tasks.true_return(trajs, task), [tasks.true_return(t, task) for t in trajs]
        )
        seg = tasks.true_segment_returns(trajs, task)
        assert seg.shape == (3, 4)
        np.testing.assert_array_equal(seg, [tasks.true_segment_returns(t, task) for t in trajs])
    assert isinstance(tasks.true_return(flat(), BOTH), float)


def test_config_validation():
    with pytest.raises(ValueError, match="'viaplane'"):
        tasks.TaskConfig(task="viaplane")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="w_plane"):
        tasks.TaskConfig(task="viapoint", w_plane=-1.0)
    with pytest.raises(ValueError, match="singularity_radius"):
        tasks.TaskConfig(task="viapoint", singularity_radius=0.0)
    with pytest.raises(TypeError):
        tasks.TaskConfig("viapoint")  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        VIA.w_point = 2.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="shape"):
        tasks.true_return(np.zeros((799, 2)), VIA)


def test_task_constants_have_one_home():
    """Samples, sample time and segments are defined in tasks only; the other modules use those objects."""
    # thesis 5-1-1 / facts §6.1: four blocks of 200 samples over 800 samples of 0.01 s
    assert tasks.SEGMENTS == ((1, 200), (201, 400), (401, 600), (601, 800))
    assert (tasks.N_SAMPLES, tasks.DT, tasks.N_SEGMENTS) == (800, 0.01, 4)
    assert features.N_SEGMENTS is tasks.N_SEGMENTS and reward_models.N_SEGMENTS is tasks.N_SEGMENTS
    assert trajectories.DT is tasks.DT and trajectories.N_SAMPLES is tasks.N_SAMPLES
