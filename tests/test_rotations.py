"""Property-based tests of photohoi_bench.geometry.rotations (numpy and torch)."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as R

finite = st.floats(-1.0, 1.0, allow_nan=False)
vec3 = arrays(np.float64, (3,), elements=finite)
SETTINGS = settings(max_examples=60, deadline=None)


def axis_angle_from(v, angle):
    n = np.linalg.norm(v)
    axis = v / n if n > 1e-3 else np.array([0.0, 0.0, 1.0])
    return axis * angle


def random_matrix(v, angle):
    return R.axis_angle_to_matrix(axis_angle_from(v, angle))


def assert_rotation(m, tol=1e-9):
    assert np.allclose(m @ np.swapaxes(m, -1, -2), np.eye(3), atol=tol)
    assert np.allclose(np.linalg.det(m), 1.0, atol=tol)


@SETTINGS
@given(vec3, st.floats(0.0, np.pi - 1e-6))
def test_axis_angle_round_trip(v, angle):
    aa = axis_angle_from(v, angle)
    m = R.axis_angle_to_matrix(aa)
    assert_rotation(m)
    back = R.matrix_to_axis_angle(m)
    assert np.allclose(R.axis_angle_to_matrix(back), m, atol=1e-9)
    if angle < np.pi - 1e-3:
        assert np.allclose(back, aa, atol=1e-8)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-5, np.pi - 1e-9, np.pi])
def test_axis_angle_stable_near_zero_and_pi(angle):
    for axis in np.eye(3).tolist() + [[1 / np.sqrt(3)] * 3]:
        aa = np.array(axis) * angle
        m = R.axis_angle_to_matrix(aa)
        back = R.matrix_to_axis_angle(m)
        assert np.all(np.isfinite(back))
        assert np.allclose(R.axis_angle_to_matrix(back), m, atol=1e-9)
        mt = R.axis_angle_to_matrix_torch(torch.tensor(aa))
        assert np.allclose(mt.numpy(), m, atol=1e-12)
        assert np.allclose(R.axis_angle_to_matrix_torch(R.matrix_to_axis_angle_torch(mt)).numpy(), m, atol=1e-9)


def test_torch_gradients_finite_at_zero():
    aa = torch.zeros(2, 3, dtype=torch.float64, requires_grad=True)
    R.axis_angle_to_matrix_torch(aa).sum().backward()
    assert torch.isfinite(aa.grad).all()
    m = torch.eye(3, dtype=torch.float64).repeat(2, 1, 1).requires_grad_(True)
    R.matrix_to_axis_angle_torch(m).sum().backward()
    assert torch.isfinite(m.grad).all()
    assert torch.autograd.gradcheck(R.axis_angle_to_matrix_torch, (torch.randn(4, 3, dtype=torch.float64, requires_grad=True),))


@SETTINGS
@given(arrays(np.float64, (4,), elements=finite))
def test_quat_round_trip(q):
    if np.linalg.norm(q) < 1e-3:
        return
    q = q / np.linalg.norm(q)
    m = R.quat_to_matrix(q)
    assert_rotation(m)
    q2 = R.matrix_to_quat(m)
    assert q2[0] >= 0
    assert np.allclose(q2, q if q[0] >= 0 else -q, atol=1e-9) or abs(q[0]) < 1e-9
    assert np.allclose(R.quat_to_matrix(q2), m, atol=1e-10)
    assert np.allclose(R.matrix_to_quat_torch(torch.tensor(m)).numpy(), q2, atol=1e-9)
    assert np.allclose(R.quat_to_axis_angle(q), R.matrix_to_axis_angle(m), atol=1e-7) or np.pi - np.linalg.norm(R.quat_to_axis_angle(q)) < 1e-6


@SETTINGS
@given(arrays(np.float64, (6,), elements=finite))
def test_rot6d_round_trip(d):
    a, b = d[:3], d[3:]
    if np.linalg.norm(a) < 1e-2 or np.linalg.norm(np.cross(a, b)) < 1e-2:
        return
    m = R.rot6d_to_matrix(d)
    assert_rotation(m)
    assert np.allclose(R.rot6d_to_matrix(R.matrix_to_rot6d(m)), m, atol=1e-10)
    assert np.allclose(R.matrix_to_rot6d(m)[:3], a / np.linalg.norm(a))  # convention: first column
    assert np.allclose(R.rot6d_to_matrix_torch(torch.tensor(d)).numpy(), m, atol=1e-12)


@SETTINGS
@given(arrays(np.float64, (3,), elements=st.floats(-1.5, 1.5)), st.sampled_from(["XYZ", "ZYX", "YZX", "xyz", "zxy", "XZY"]))
def test_euler_round_trip(angles, seq):
    from scipy.spatial.transform import Rotation

    m = R.euler_to_matrix(angles, seq)
    assert_rotation(m)
    assert np.allclose(m, Rotation.from_euler(seq, angles).as_matrix(), atol=1e-12)
    back = R.matrix_to_euler(m, seq)
    assert np.allclose(back, angles, atol=1e-8)
    assert np.allclose(R.matrix_to_euler_torch(torch.tensor(m), seq).numpy(), back, atol=1e-9)
    assert np.allclose(R.euler_to_matrix_torch(torch.tensor(angles), seq).numpy(), m, atol=1e-12)


def test_euler_gimbal_lock_and_bad_sequence():
    for seq in ("XYZ", "zyx", "YXZ"):
        m = R.euler_to_matrix(np.array([0.3, np.pi / 2, 0.2]), seq)
        assert np.allclose(R.euler_to_matrix(R.matrix_to_euler(m, seq), seq), m, atol=1e-9)
    with pytest.raises(SchemaError):
        R.euler_to_matrix(np.zeros(3), "XYX")
    with pytest.raises(SchemaError):
        R.axis_angle_to_matrix(np.zeros(4))


@SETTINGS
@given(vec3, st.floats(0.05, 3.0), vec3, st.floats(0.05, 3.0))
def test_slerp_endpoints_and_constant_speed(v0, a0, v1, a1):
    q0 = R.axis_angle_to_quat(axis_angle_from(v0, a0))
    q1 = R.axis_angle_to_quat(axis_angle_from(v1, a1))
    m0, m1 = R.quat_to_matrix(q0), R.quat_to_matrix(q1)
    assert np.allclose(R.quat_to_matrix(R.slerp_quat(q0, q1, 0.0)), m0, atol=1e-9)
    assert np.allclose(R.quat_to_matrix(R.slerp_quat(q0, q1, 1.0)), m1, atol=1e-9)
    # shortest path: same result from -q1
    assert np.allclose(R.quat_to_matrix(R.slerp_quat(q0, -q1, 0.3)), R.quat_to_matrix(R.slerp_quat(q0, q1, 0.3)), atol=1e-9)
    ts = np.linspace(0.0, 1.0, 6)
    path = R.quat_to_matrix(R.slerp_quat(q0[None], q1[None], ts))
    steps = [np.linalg.norm(R.matrix_to_axis_angle(path[i].T @ path[i + 1])) for i in range(5)]
    assert np.allclose(steps, steps[0], atol=1e-7)  # constant angular speed
    total = np.linalg.norm(R.matrix_to_axis_angle(m0.T @ m1))
    assert np.isclose(sum(steps), total, atol=1e-7)
    pm = R.slerp_matrix(m0[None], m1[None], ts)
    assert np.allclose(pm, path, atol=1e-7)
    pt = R.slerp_quat_torch(torch.tensor(q0)[None], torch.tensor(q1)[None], torch.tensor(ts))
    assert np.allclose(R.quat_to_matrix(pt.numpy()), path, atol=1e-9)
    assert np.allclose(R.slerp_matrix_torch(torch.tensor(m0)[None], torch.tensor(m1)[None], torch.tensor(ts)).numpy(), path, atol=1e-7)


def test_batched_shapes():
    aa = np.random.default_rng(0).normal(size=(2, 5, 3))
    m = R.axis_angle_to_matrix(aa)
    assert m.shape == (2, 5, 3, 3)
    assert R.matrix_to_quat(m).shape == (2, 5, 4)
    assert R.matrix_to_rot6d(m).shape == (2, 5, 6)
    assert R.matrix_to_euler(m, "XYZ").shape == (2, 5, 3)
    assert np.allclose(R.matrix_to_axis_angle_torch(torch.tensor(m)).numpy(), R.matrix_to_axis_angle(m), atol=1e-9)
