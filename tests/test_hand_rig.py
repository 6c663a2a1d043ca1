"""The procedural rig: geometry, kinematics, limits, collision, conversions."""

import numpy as np
import pytest
import torch
import trimesh

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.hand import (
    HandParams, clamp, collision_pairs, default_rig, euler_to_hand_pose, forward, forward_torch, hand_pose_to_euler,
    hand_pose_to_euler_torch, limit_penalty, limit_penalty_torch, make_params, mirror_params, params_to_rot6d,
    params_to_rot6d_torch, rig_info, rot6d_to_params, sample_pose_within_limits, self_penetration,
    self_penetration_torch,
)
from photohoi_bench.hand.constants import (
    BONE_END, FINGER_JOINTS, JOINT_NAMES, KEYPOINT_FROM_JOINTS_AND_TIPS, KEYPOINT_NAMES, PARENTS,
)
from photohoi_bench.hand.rig import MIRROR


@pytest.fixture(scope="module")
def rig():
    return default_rig()


@pytest.fixture(scope="module")
def poses(rig):
    rng = np.random.default_rng(42)
    hp = sample_pose_within_limits(rig, rng, 50)
    return make_params(hp, rng.normal(size=(50, 3)), rng.normal(size=(50, 3)) * 0.1, rng.uniform(0.8, 1.2, 50))


def test_constants():
    assert PARENTS == (-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14)
    assert len(JOINT_NAMES) == 16 and len(KEYPOINT_NAMES) == 21
    names = list(JOINT_NAMES) + ["thumb_tip", "index_tip", "middle_tip", "ring_tip", "pinky_tip"]
    anat = {"wrist": "wrist", "thumb1": "thumb_cmc", "thumb2": "thumb_mcp", "thumb3": "thumb_ip"}
    for f in ("index", "middle", "ring", "pinky"):
        anat.update({f"{f}1": f"{f}_mcp", f"{f}2": f"{f}_pip", f"{f}3": f"{f}_dip"})
    for kp_name, src in zip(KEYPOINT_NAMES, KEYPOINT_FROM_JOINTS_AND_TIPS):
        assert anat.get(names[src], names[src]) == kp_name


def test_rest_is_flat_hand(rig):
    out = forward(rig, make_params())
    assert np.allclose(out.vertices[0], rig.vertices)
    kp = out.keypoints[0]
    assert np.allclose(kp[:, 1], 0.0)  # all joints and tips in the plane y = 0
    for jids in FINGER_JOINTS.values():
        pts = kp[[KEYPOINT_FROM_JOINTS_AND_TIPS.index(j) for j in jids]]
        d = np.diff(np.concatenate([pts, kp[[KEYPOINT_FROM_JOINTS_AND_TIPS.index(BONE_END[jids[-1]])]]]), axis=0)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        assert np.allclose(d, d[0], atol=1e-12)  # straight finger
    assert np.allclose(out.joint_transforms[0, :, :3, :3], np.eye(3))
    assert kp[KEYPOINT_NAMES.index("middle_tip"), 0] > 0.15  # fingers along +x
    assert kp[KEYPOINT_NAMES.index("thumb_tip"), 2] < kp[KEYPOINT_NAMES.index("pinky_tip"), 2]


def test_surface_is_watertight_single_volume(rig):
    m = trimesh.Trimesh(np.array(rig.vertices), np.array(rig.faces), process=False)
    assert m.is_watertight and m.is_volume and m.volume > 0
    assert len(m.split(only_watertight=False)) == 1
    assert 700 <= len(rig.vertices) <= 2000
    assert np.allclose(rig.weights.sum(1), 1.0) and (rig.weights >= 0).all()
    assert {"palm_centre", "thumb_tip", "index_tip", "middle_tip", "ring_tip", "pinky_tip"} <= set(rig.anchors)
    tip = rig.vertices[rig.anchors["index_tip"][0]]
    assert np.linalg.norm(tip - rig.tips[1]) < 0.012


def test_bone_lengths_preserved(rig, poses):
    rest = forward(rig, make_params()).keypoints[0]
    out = forward(rig, poses)
    kp = out.keypoints
    for j in range(1, 16):
        a = KEYPOINT_FROM_JOINTS_AND_TIPS.index(j)
        b = KEYPOINT_FROM_JOINTS_AND_TIPS.index(BONE_END[j])
        rest_len = np.linalg.norm(rest[a] - rest[b])
        posed = np.linalg.norm(kp[:, a] - kp[:, b], axis=-1)
        assert np.allclose(posed, poses.scale * rest_len, atol=1e-12)


def test_watertight_and_volume_under_poses(rig, poses):
    rest_volume = trimesh.Trimesh(np.array(rig.vertices), np.array(rig.faces), process=False).volume
    out = forward(rig, poses)
    for b in range(poses.batch_size):
        m = trimesh.Trimesh(out.vertices[b], np.array(rig.faces), process=False)
        assert m.is_watertight  # topological: faces unchanged
        ratio = m.volume / (rest_volume * poses.scale[b] ** 3)
        assert 0.8 < ratio < 1.2, ratio
    # no claim of freedom from self-intersection is made; LBS can fold at bent knuckles


def test_torch_numpy_agree_and_differentiable(rig, poses):
    out_np = forward(rig, poses)
    pt = poses.to_torch()
    out_t = forward_torch(rig, pt)
    for f in ("vertices", "joints", "keypoints", "joint_transforms"):
        assert np.allclose(getattr(out_t, f).numpy(), getattr(out_np, f), atol=1e-6)
    hp = pt.hand_pose[:2].clone().requires_grad_(True)
    out = forward_torch(rig, HandParams(pt.global_orient[:2], hp, pt.transl[:2], pt.scale[:2]))
    out.vertices.sum().backward()
    assert torch.isfinite(hp.grad).all() and hp.grad.abs().sum() > 0


def test_euler_and_rot6d_conversions(rig, poses):
    e = hand_pose_to_euler(rig, poses.hand_pose)
    assert e.shape == (50, 15, 3)
    assert np.allclose(euler_to_hand_pose(rig, e), poses.hand_pose, atol=1e-9)
    assert np.allclose(hand_pose_to_euler_torch(rig, torch.tensor(poses.hand_pose)).numpy(), e, atol=1e-9)
    r6 = params_to_rot6d(poses)
    assert r6.shape == (50, 16, 6)
    assert np.allclose(params_to_rot6d_torch(poses.to_torch()).numpy(), r6, atol=1e-12)
    back = rot6d_to_params(r6, poses.transl, poses.scale)
    assert np.allclose(forward(rig, back).vertices, forward(rig, poses).vertices, atol=1e-9)
    # bend axis: positive bend of a finger MCP moves the fingertip palmar (-y)
    e0 = np.zeros((1, 15, 3))
    e0[0, 3, 2] = 0.5  # middle1 bend
    kp = forward(rig, make_params(euler_to_hand_pose(rig, e0))).keypoints[0]
    assert kp[KEYPOINT_NAMES.index("middle_tip"), 1] < -0.02
    d = HandParams.from_dict(poses.to_dict())
    assert np.allclose(d.hand_pose, poses.hand_pose)


def test_limits_clamp_and_penalty(rig):
    rng = np.random.default_rng(3)
    inside = sample_pose_within_limits(rig, rng, 8)
    assert np.allclose(limit_penalty(rig, inside), 0.0, atol=1e-16)
    wild = rng.normal(scale=1.0, size=(8, 45))
    assert (limit_penalty(rig, wild) > 0).all()
    clamped = clamp(rig, make_params(wild))
    e = hand_pose_to_euler(rig, clamped.hand_pose)
    lo, hi = rig.limits[1:, :, 0], rig.limits[1:, :, 1]
    assert (e >= lo - 1e-9).all() and (e <= hi + 1e-9).all()
    assert np.allclose(clamp(rig, make_params(inside)).hand_pose, inside, atol=1e-9)
    t = torch.tensor(wild, requires_grad=True)
    pen = limit_penalty_torch(rig, t)
    assert np.allclose(pen.detach().numpy(), limit_penalty(rig, wild), rtol=1e-9)
    pen.sum().backward()
    assert torch.isfinite(t.grad).all()
    clamped_t = clamp(rig, make_params(torch.tensor(wild)))
    assert np.allclose(clamped_t.hand_pose.numpy(), clamped.hand_pose, atol=1e-9)


def test_self_penetration(rig):
    rest = make_params()
    assert self_penetration(rig, rest).max() == 0.0  # no non-adjacent overlap in the flat hand
    pairs = collision_pairs(rig)
    assert not set(map(tuple, pairs.tolist())) & set(rig.ignore_pairs)
    # full fist: fingertips press into the palm
    e = np.zeros((1, 15, 3))
    e[0, :, 2] = rig.limits[1:, 2, 1]
    fist = make_params(euler_to_hand_pose(rig, e))
    depth = self_penetration(rig, fist)
    assert depth.max() > 0.001
    hp = torch.tensor(fist.hand_pose, requires_grad=True)
    dt = self_penetration_torch(rig, make_params(hp))
    assert np.allclose(dt.detach().numpy(), depth, atol=1e-9)
    dt.sum().backward()
    assert torch.isfinite(hp.grad).all() and hp.grad.abs().sum() > 0


def test_left_is_mirror_of_right(rig, poses):
    left = default_rig("left")
    lm = trimesh.Trimesh(np.array(left.vertices), np.array(left.faces), process=False)
    assert lm.is_watertight and lm.is_volume and lm.volume > 0
    right_out = forward(rig, poses)
    left_out = forward(left, mirror_params(poses))
    assert np.allclose(left_out.vertices, right_out.vertices @ MIRROR, atol=1e-9)
    assert np.allclose(left_out.keypoints, right_out.keypoints @ MIRROR, atol=1e-9)
    # same anatomical angles, so the same limits apply to both hands
    assert np.allclose(hand_pose_to_euler(left, mirror_params(poses).hand_pose), hand_pose_to_euler(rig, poses.hand_pose), atol=1e-9)


def test_scale_and_info(rig):
    small = default_rig(scale=0.8)
    assert np.allclose(small.joints, 0.8 * rig.joints)
    info = rig_info(rig)
    assert info["watertight"] and info["is_volume"]
    assert info["dof_finger"] == 22 and info["dof_total"] == 28
    assert 0.18 < info["hand_length_m"] < 0.195
    assert 0.075 < info["hand_breadth_m"] < 0.095
    assert info["limits_deg"]["index2"]["bend"] == [0.0, 100.0]
    with pytest.raises(SchemaError):
        default_rig("middle")
    with pytest.raises(SchemaError):
        make_params(np.zeros((2, 44)))


def test_palm_anchor_is_on_the_palmar_side():
    """The palm anchor must face the object (-y), not be a vertex on the back of the hand."""
    from photohoi_bench.hand import default_rig

    for side in ("right", "left"):
        rig = default_rig(side=side)
        v = np.asarray(rig.vertices)[int(rig.anchors["palm_centre"][0])]
        assert v[1] < -0.008, v
