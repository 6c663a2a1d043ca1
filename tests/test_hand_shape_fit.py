"""Hand shape: shaped rigs, the batched keypoint fit, records that carry a shape (issue 18 part 1)."""

import json

import numpy as np

from photohoi_bench.core.types import HandSequence, HandState
from photohoi_bench.hand import default_rig, forward, make_params, rig_for, sample_pose_within_limits
from photohoi_bench.hand.fit import fit_keypoints
from photohoi_bench.hand.ik import kabsch
from photohoi_bench.hand.params import limit_violation
from photohoi_bench.hand.rig import MIRROR
from photohoi_bench.hand.shape import (
    HAND_SHAPE_NAMES, LENGTH_INDEX, MANO_MEAN_SHAPE, NUM_SHAPE, SHAPE_PRIOR_SD, shaped_skeleton,
)


def _random_shapes(rng, n, sds=1.5):
    return np.clip(rng.normal(size=(n, NUM_SHAPE)), -sds, sds) * SHAPE_PRIOR_SD


def test_zero_shape_is_the_default_rig():
    assert rig_for("right") is default_rig("right")
    assert rig_for("left", 1.1, np.zeros(NUM_SHAPE)) is default_rig("left", 1.1)
    assert len(HAND_SHAPE_NAMES) == NUM_SHAPE == 33 and len(set(HAND_SHAPE_NAMES)) == NUM_SHAPE


def test_shaped_rig_follows_the_shape():
    rng = np.random.default_rng(0)
    shape = _random_shapes(rng, 1)[0]
    base = default_rig("right")
    joints, tips = shaped_skeleton(shape, base.joints, base.tips)
    right, left = rig_for("right", 1.2, shape), rig_for("left", 1.2, shape)
    assert np.allclose(right.joints, 1.2 * joints) and np.allclose(right.tips, 1.2 * tips)
    assert np.allclose(left.joints, right.joints @ MIRROR) and np.allclose(left.vertices, right.vertices @ MIRROR)
    assert np.array_equal(right.faces, base.faces) and right.shape.tolist() == shape.tolist()
    # thickness scales the radii; the skin moves with the joints (no vertex left behind)
    thick = np.zeros(NUM_SHAPE)
    thick[HAND_SHAPE_NAMES.index("thickness")] = 0.1
    assert np.allclose(rig_for("right", 1.0, thick).radii, base.radii * np.exp(0.1))
    moved = np.linalg.norm(right.vertices / 1.2 - base.vertices, axis=1)
    assert moved.max() < 0.03
    # a shaped rig poses like the default one: keypoints from its own joints and tips
    pose = sample_pose_within_limits(base, rng, 2, 0.1)
    out = forward(right, make_params(pose))
    assert np.allclose(out.keypoints[:, 0], 0.0) and out.vertices.shape == (2, base.num_vertices, 3)


def test_fit_recovers_a_known_shape():
    rng = np.random.default_rng(1)
    rig = default_rig("right")
    n = 6
    shapes = _random_shapes(rng, n)
    scales = rng.uniform(0.9, 1.1, n)
    poses = sample_pose_within_limits(rig, rng, n, 0.15)
    go = rng.normal(size=(n, 3))
    tr = rng.normal(size=(n, 3)) * 0.1
    kp = np.stack([forward(rig_for("right", 1.0, shapes[b]), make_params(poses[b], go[b], tr[b], scales[b:b + 1])).keypoints[0]
                   for b in range(n)])
    fit = fit_keypoints(kp, "right", prior_mean="rig", prior_weight=1e-3)
    assert fit.errors.max() < 2e-4 and fit.shape.shape == (n, NUM_SHAPE) and len(fit.states) == n
    # keypoints see the skeleton up to its overall size: segment lengths (times the scale) and the rest joints
    true_len = np.log(scales)[:, None] + shapes[:, LENGTH_INDEX.reshape(-1)]
    got_len = np.log(fit.params.scale)[:, None] + fit.shape[:, LENGTH_INDEX.reshape(-1)]
    assert np.abs(true_len - got_len).max() < 0.01
    palm = [0, 1, 4, 7, 10, 13]  # wrist and finger bases: rigid, so seen up to the rotation the global orientation takes
    for b in range(n):
        j_true = shaped_skeleton(shapes[b], rig.joints, rig.tips)[0][None, palm] * scales[b]
        j_fit = shaped_skeleton(fit.shape[b], rig.joints, rig.tips)[0][None, palm] * fit.params.scale[b]
        r, t, _ = kabsch(j_fit, j_true)
        assert np.abs(j_fit[0] @ r[0].T + t[0] - j_true[0]).max() < 5e-4
    # fitted poses lie within the joint limits
    assert np.degrees(limit_violation(rig, fit.params.hand_pose)).max() < 1e-6


def test_left_hand_fit_is_the_mirror_of_the_right():
    rng = np.random.default_rng(2)
    rig = default_rig("right")
    shape = _random_shapes(rng, 1)[0]
    kp = forward(rig_for("right", 1.0, shape), make_params(sample_pose_within_limits(rig, rng, 2, 0.15))).keypoints
    right = fit_keypoints(kp, "right", prior_mean="rig")
    left = fit_keypoints(kp @ MIRROR, "left", prior_mean="rig")
    assert np.allclose(right.errors, left.errors, atol=1e-6) and np.allclose(right.shape, left.shape, atol=1e-5)
    st = left.states[0]
    out = forward(rig_for("left", 1.0, st.shape), make_params(st.hand_pose, st.global_orient, st.transl, st.scale))
    assert np.abs(out.keypoints[0] - left.keypoints[0]).max() < 1e-9  # the state's own rig gives the fit's keypoints
    assert np.allclose(left.errors[0], np.linalg.norm(out.keypoints[0] - kp[0] @ MIRROR, axis=-1))


def test_fit_with_the_pose_kept():
    rng = np.random.default_rng(3)
    rig = default_rig("right")
    shape = _random_shapes(rng, 1, 1.0)[0]
    params = make_params(sample_pose_within_limits(rig, rng, 3, 0.15), rng.normal(size=(3, 3)), rng.normal(size=(3, 3)) * 0.1)
    kp = forward(rig_for("right", 1.0, shape), params).keypoints
    start = make_params(params.hand_pose, params.global_orient, params.transl + 0.01)
    fit = fit_keypoints(kp, "right", fit_pose=False, init=start, prior_mean="rig", prior_weight=1e-3)
    assert np.allclose(fit.params.hand_pose, params.hand_pose) and np.allclose(fit.params.global_orient, params.global_orient)
    assert fit.errors.max() < 1e-3


def test_old_hand_files_load_as_the_default_hand(tmp_path):
    old = {"record": "HandState", "schema_version": 1, "global_orient": [0.1, 0.2, 0.3], "hand_pose": [0.0] * 45,
           "transl": [0.0, 0.0, 0.5], "scale": 1.0, "side": "right"}
    st = HandState.from_dict(old)
    assert np.array_equal(st.shape, np.zeros(NUM_SHAPE)) and not st.has_shape
    assert st.to_dict() == old  # the default hand writes exactly the old layout
    path = tmp_path / "old.json"
    path.write_text(json.dumps(old))
    assert not HandState.load_json(path).has_shape
    seq_old = {"record": "HandSequence", "schema_version": 1, "global_orient": [[0.0] * 3] * 2, "hand_pose": [[0.0] * 45] * 2,
               "transl": [[0.0] * 3] * 2, "scale": 1.0, "side": "left", "fps": 30.0}
    seq = HandSequence.from_dict(seq_old)
    assert seq.to_dict() == seq_old and not seq.state(1).has_shape
    # a shaped hand round-trips (JSON and NPZ) and its frames carry the shape
    shaped = HandSequence(seq.global_orient, seq.hand_pose, seq.transl, side="left", shape=MANO_MEAN_SHAPE)
    assert np.allclose(HandSequence.from_dict(json.loads(json.dumps(shaped.to_dict()))).shape, MANO_MEAN_SHAPE)
    shaped.save_npz(tmp_path / "s.npz")
    back = HandSequence.load_npz(tmp_path / "s.npz")
    assert np.allclose(back.shape, MANO_MEAN_SHAPE) and np.allclose(back.state(0).shape, MANO_MEAN_SHAPE)


def test_mano_mean_shape_is_the_closed_form_of_the_mano_skeleton():
    from photohoi_bench.hand.mano_frame import mano_rest_keypoints, mano_rest_shape

    assert np.abs(mano_rest_shape() - MANO_MEAN_SHAPE).max() < 1e-5
    rest = forward(rig_for("right", 1.0, MANO_MEAN_SHAPE), make_params(batch_size=1)).keypoints[0]
    # the shaped rig's rest bones have MANO's lengths and bases (not its bone directions)
    assert np.abs(rest[[0, 1, 5, 9, 13, 17]] - mano_rest_keypoints()[[0, 1, 5, 9, 13, 17]]).max() < 2e-5  # rounded constants


def test_fit_on_shared_human_grasps(human_grasps_dir):
    with np.load(human_grasps_dir / "dexycb-train.npz") as d:
        kp = d["keypoints_object"][::24][:16]  # 16 grasps spread over the objects
    fit = fit_keypoints(kp, "right")
    per_grasp = fit.errors.mean(1) * 1e3
    assert per_grasp.mean() < 1.2 and per_grasp.max() < 2.5  # 1.00 / 1.79 mm measured (docs/hand.md)
    assert np.degrees(limit_violation(default_rig(), fit.params.hand_pose)).max() < 1e-6


def test_shaped_rig_exports_to_mujoco():
    """The judge's model of a fitted hand: a shaped rig composes and compiles like the default."""
    import mujoco

    from photohoi_bench.hand import to_mjcf

    models = []
    for shape in (None, MANO_MEAN_SHAPE):
        xml, assets = to_mjcf(rig_for("right", 1.0, shape))
        models.append(mujoco.MjModel.from_xml_string(xml, assets))
    assert models[0].njnt == models[1].njnt and models[0].nbody == models[1].nbody
    data = mujoco.MjData(models[1])
    mujoco.mj_forward(models[1], data)
    body = mujoco.mj_name2id(models[1], mujoco.mjtObj.mjOBJ_BODY, "hand_right/index2")
    assert np.allclose(data.xpos[body], rig_for("right", 1.0, MANO_MEAN_SHAPE).joints[2], atol=1e-6)
