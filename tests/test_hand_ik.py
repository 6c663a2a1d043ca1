"""Inverse kinematics recovers a known pose from its own keypoints."""

import numpy as np
import pytest

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.hand import default_rig, fit_to_keypoints, forward, limit_penalty, make_params, sample_pose_within_limits


def test_ik_recovers_pose_within_limits():
    rig = default_rig()
    rng = np.random.default_rng(7)
    hp = sample_pose_within_limits(rig, rng, 3, margin=np.deg2rad(2.0))
    params = make_params(hp, rng.normal(size=(3, 3)), rng.normal(size=(3, 3)) * 0.2)
    target = forward(rig, params).keypoints
    fit = fit_to_keypoints(rig, target)
    assert fit.residual.shape == (3, 21)
    assert (fit.mean_error < 0.002).all(), fit.mean_error
    assert np.allclose(limit_penalty(rig, fit.params.hand_pose), 0.0, atol=1e-12)
    # vertices follow too (twist about a straight bone is unobservable, so compare keypoints/joints)
    assert np.abs(forward(rig, fit.params).joints - forward(rig, params).joints).max() < 0.005


def test_ik_single_and_scale():
    rig = default_rig()
    rng = np.random.default_rng(8)
    params = make_params(sample_pose_within_limits(rig, rng, 1, margin=0.05), scale=np.array([1.1]))
    fit = fit_to_keypoints(rig, forward(rig, params).keypoints[0], fit_scale=True)
    assert fit.mean_error[0] < 0.002
    assert abs(fit.params.scale[0] - 1.1) < 0.02
    with pytest.raises(SchemaError):
        fit_to_keypoints(rig, np.zeros((20, 3)))
