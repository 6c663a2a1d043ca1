"""MANO's frame, rest skeleton and D-Grasp's pose layout against the rig (issue 18 part 1, MANO compatibility)."""

import numpy as np
import pytest

from baselines.importers.mano import DEFAULT_MANO_TO_RIG, mano_pose_to_rig, rig_pose_to_mano
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import forward, make_params, rig_for
from photohoi_bench.hand.constants import KEYPOINT_FROM_JOINTS_AND_TIPS, PARENTS, TIP_PARENT_JOINTS
from photohoi_bench.hand.fit import fit_keypoints
from photohoi_bench.hand.mano_frame import MANO_REST_POINTS, dgrasp_pose_to_mano
from photohoi_bench.hand.shape import MANO_MEAN_SHAPE

_POINT_PARENTS = list(PARENTS) + list(TIP_PARENT_JOINTS)  # 16 joints then 5 tips


def mano_keypoints(global_orient, hand_pose, wrist, rest=MANO_REST_POINTS):
    """MANO's kinematics on a rest skeleton (MANO frame): every joint rotation relative to its
    parent in the template axes, turning about the joint; -> (B, 21, 3) keypoints."""
    b = len(global_orient)
    rots = rot.axis_angle_to_matrix(np.concatenate([global_orient[:, None], hand_pose.reshape(b, 15, 3)], 1))
    world = [rots[:, 0]]
    for j in range(1, 16):
        world.append(world[PARENTS[j]] @ rots[:, j])
    pts = np.zeros((b, 21, 3))
    for p in range(1, 21):
        q = _POINT_PARENTS[p]
        pts[:, p] = pts[:, q] + np.einsum("bij,j->bi", world[q], rest[p] - rest[q])
    return pts[:, list(KEYPOINT_FROM_JOINTS_AND_TIPS)] + wrist[:, None]


def test_mano_frame_is_a_half_turn_about_y():
    assert np.allclose(DEFAULT_MANO_TO_RIG, np.diag([-1.0, 1.0, -1.0]))
    # MANO's rest hand: fingers along -x, thumb on +z, palm facing -y (the thumb's tip is palmar)
    tips = MANO_REST_POINTS[16:]
    assert np.all(tips[1:, 0] < -0.1) and tips[0, 2] > 0.05 and tips[0, 1] < -0.01


@pytest.mark.parametrize("side", ["right", "left"])
def test_mano_pose_round_trip(side):
    rng = np.random.default_rng(0)
    go, hp = rng.normal(size=(4, 3)), rng.normal(size=(4, 45)) * 0.4
    g2, h2 = mano_pose_to_rig(*rig_pose_to_mano(go, hp, side=side), side=side)
    assert np.allclose(rot.axis_angle_to_matrix(g2), rot.axis_angle_to_matrix(go))
    assert np.allclose(rot.axis_angle_to_matrix(h2.reshape(4, 15, 3)), rot.axis_angle_to_matrix(hp.reshape(4, 15, 3)))


def test_converted_mano_pose_gives_manos_keypoints():
    """A MANO pose on MANO's skeleton and the converted pose on the MANO-shaped rig: one hand."""
    rng = np.random.default_rng(1)
    go, hp, wrist = rng.normal(size=(5, 3)), rng.normal(size=(5, 45)) * 0.5, rng.normal(size=(5, 3))
    target = mano_keypoints(go, hp, wrist)
    g, h = mano_pose_to_rig(go, hp)
    kp = forward(rig_for("right", 1.0, MANO_MEAN_SHAPE), make_params(h, g, wrist)).keypoints
    assert np.abs(kp - target).max() < 5e-5  # the constants' rounding
    # the left hand: MANO's left is its right mirrored across x = 0, as the rig's
    m = np.diag([-1.0, 1.0, 1.0])
    target_l = mano_keypoints(go * [1, -1, -1], (hp.reshape(5, 15, 3) * [1, -1, -1]).reshape(5, 45), wrist @ m,
                              MANO_REST_POINTS @ m)
    g, h = mano_pose_to_rig(go * [1, -1, -1], (hp.reshape(5, 15, 3) * [1, -1, -1]).reshape(5, 45), side="left")
    kp_l = forward(rig_for("left", 1.0, MANO_MEAN_SHAPE), make_params(h, g, wrist @ m)).keypoints
    assert np.abs(kp_l - target_l).max() < 5e-5


def test_dgrasp_labels_reproduce_their_keypoints(human_grasps_dir):
    with np.load(human_grasps_dir / "dexycb-train.npz") as d:
        pose, kp = d["mano_pose"], d["keypoints_world"]
    go, hp = dgrasp_pose_to_mano(pose)
    assert np.abs(mano_keypoints(go, hp, kp[:, 0]) - kp).max() < 5e-5  # all 376, MANO's own kinematics
    g, h = mano_pose_to_rig(go, hp)
    sub = slice(0, None, 24)  # MANO pose in, keypoints out: only shape, scale and translation fitted
    fit = fit_keypoints(kp[sub], "right", fit_pose=False, init=make_params(h[sub], g[sub], kp[sub, 0] + 0.01))
    assert fit.errors.mean() < 5e-4 and fit.errors.max() < 2e-3  # 0.003 mm measured
    assert np.allclose(fit.params.hand_pose, h[sub])
    # the old reading (the rig's frame taken as MANO's, the values as axis-angle) is far off
    old = forward(rig_for("right"), make_params(pose[sub, 3:], pose[sub, :3], kp[sub, 0])).keypoints
    assert np.linalg.norm(old - kp[sub], axis=-1).mean() > 0.05


def test_mano_npz_import_of_a_human_grasp(human_grasps_dir, tmp_path):
    """mano-aa-npz-v1 with a real grasp: the imported hand (with the MANO hand's shape) lands on
    the grasp's keypoints relative to the object."""
    from baselines.importers import import_sequence
    from photohoi_bench.recover.scene_files import load_scene

    k = 7
    with np.load(human_grasps_dir / "dexycb-train.npz") as d:
        pose, kp_w, kp_o, obj = d["mano_pose"][k:k + 1], d["keypoints_world"][k], d["keypoints_object"][k], d["object_pose_world"][k]
    go, hp = dgrasp_pose_to_mano(pose)
    f = tmp_path / "grasp.npz"
    np.savez(f, global_orient=go, hand_pose=hp, transl=kp_w[:1], object_quat_wxyz=obj[None, 3:], object_translation=obj[None, :3])
    scene = load_scene("kitchen-01")
    seq = import_sequence("mano-aa-npz-v1", f, scene=scene, object_instance="apple-1").sequence
    g = seq.phase("grasp").end - 1  # the held grasp frame of the static timeline
    st = seq.hand.state(g)
    kp = forward(rig_for(st.side, 1.0, st.shape), make_params(st.hand_pose, st.global_orient, st.transl, st.scale)).keypoints[0]
    r, p = seq.object_trajectory.rotation_matrices[g], seq.object_trajectory.positions[g]
    assert np.abs((kp - p) @ r - kp_o).max() < 1e-4
