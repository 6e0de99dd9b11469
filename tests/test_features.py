"""Tests of sarl_lib.features on hand-built data with closed-form means and variances (facts §6.1-6.2)."""

from __future__ import annotations

import numpy as np
import pytest

from sarl_lib import features, tasks


def hand_built() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x_k = k (1-based sample number); y alternates c_s + a_s, c_s - a_s within segment s.

    Closed forms per segment s (n = 200 samples): mean x = 200 s + 100.5, var x = n (n + 1) / 12 = 3350
    (consecutive integers, N - 1 normalisation), mean y = c_s, var y = a_s^2 n / (n - 1).
    """
    c, a = np.array([0.1, -0.2, 0.3, 0.45]), np.array([0.01, 0.02, 0.0, 0.05])
    traj = np.empty((800, 2))
    traj[:, 0] = np.arange(1, 801)
    sign = np.tile([1.0, -1.0], 400)
    traj[:, 1] = np.repeat(c, 200) + sign * np.repeat(a, 200)
    return traj, c, a


def test_means_and_variances_closed_forms():
    traj, c, a = hand_built()
    f = features.segment_features(traj, variance=True)
    assert f.shape == (4, 4)
    np.testing.assert_allclose(f[:, 0], 200 * np.arange(4) + 100.5, rtol=1e-14)
    np.testing.assert_allclose(f[:, 1], c, rtol=0, atol=1e-14)
    np.testing.assert_allclose(f[:, 2], 200 * 201 / 12, rtol=1e-12)
    np.testing.assert_allclose(f[:, 3], a**2 * 200 / 199, rtol=1e-12, atol=1e-18)
    np.testing.assert_array_equal(features.segment_features(traj, variance=False), f[:, :2])


def test_segments_are_the_tasks_segments():
    for s, (first, last) in enumerate(tasks.SEGMENTS):
        traj = np.zeros((800, 2))
        traj[first - 1 : last] = 1.0
        np.testing.assert_array_equal(features.segment_features(traj, False)[:, 0], np.eye(4)[s])


def test_batches_of_any_leading_shape():
    rng = np.random.default_rng(0)
    trajs = rng.normal(size=(2, 3, 800, 2))
    f = features.segment_features(trajs, variance=True)
    assert f.shape == (2, 3, 4, 4)
    np.testing.assert_allclose(f[1, 2], features.segment_features(trajs[1, 2], True), rtol=1e-15)
    assert features.single_gp_inputs(f).shape == (2, 3, 16)


def test_single_gp_inputs_are_feature_major():
    seg = 10.0 * np.arange(4)[None, :] + np.arange(4)[:, None]  # seg[s, f] = 10 f + s
    np.testing.assert_array_equal(
        features.single_gp_inputs(seg), [0, 1, 2, 3, 10, 11, 12, 13, 20, 21, 22, 23, 30, 31, 32, 33]
    )
    np.testing.assert_array_equal(features.single_gp_inputs(seg[:, :2]), [0, 1, 2, 3, 10, 11, 12, 13])
    names = features.feature_names(variance=True)
    assert (
        names[:5] == ("mean_x_1", "mean_x_2", "mean_x_3", "mean_x_4", "mean_y_1") and names[-1] == "var_y_4"
    )
    traj, c, _ = hand_built()
    x = features.single_gp_inputs(features.segment_features(traj, False))
    np.testing.assert_allclose(x[4:], c, atol=1e-14)  # [mx1..mx4, my1..my4]


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match="multiple of 4"):
        features.segment_features(np.zeros((801, 2)), False)
    with pytest.raises(ValueError, match="shape"):
        features.single_gp_inputs(np.zeros((3, 2)))
