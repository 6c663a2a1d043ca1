"""Text2HOI / OpenHOI adapters: [T, 99] / [T, 9] tensors and per-frame OBJ meshes."""

import numpy as np
import pytest
from test_import_mano_npz import INST, SCENE, assert_matches, to_peer

from baselines.importers import import_sequence
from baselines.importers.mano import mano_rest_points, matrix_to_rot6d_text2hoi, rig_pose_to_mano
from baselines.importers.synthetic import synthetic_interaction, write_synthetic_mano
from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import load_mano_model, mano_forward
from photohoi_bench.objects import object_geometry
from photohoi_bench.recover.scene_files import load_scene

Q = rot.axis_angle_to_matrix(np.array([0.0, 0.0, np.pi]))  # a MANO-like template turned 180 deg about z
J0 = np.array([0.0957, 0.0064, 0.0062])


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


@pytest.fixture(scope="module")
def gt(scene):
    return synthetic_interaction(scene, INST, frames=40)


def t99(go_m, hp_m, transl):
    t = len(go_m)
    aa = np.concatenate([go_m[:, None], hp_m.reshape(t, 15, 3)], 1)
    return np.concatenate([transl, matrix_to_rot6d_text2hoi(rot.axis_angle_to_matrix(aa)).reshape(t, 96)], 1)


@pytest.mark.parametrize("fmt", ["text2hoi-npy-v1", "openhoi-npy-v1"])
def test_npy_rotated_mano_frame_and_grab_objects(scene, gt, tmp_path, fmt):
    model = tmp_path / "MANO_RIGHT.pkl"
    write_synthetic_mano(model, rotation=Q, origin=J0)
    go, wrist, orot, opos = to_peer(gt)
    # x_rig = Q^T x_mano; the synthetic MANO's rest bones are the rig's (rotated by Q)
    go_m, hp_m = rig_pose_to_mano(go, gt["hand_pose"], Q.T, mano_rest_points(load_mano_model(model)))
    r_file = np.swapaxes(orot, -1, -2)  # GRAB objects: v @ R + t
    obj = np.concatenate([opos, matrix_to_rot6d_text2hoi(r_file)], 1)
    other = t99(go_m, hp_m, wrist - J0 + np.array([0.0, 0.5, 0.0]))  # a left hand far from the object
    f = tmp_path / "sample.npz"
    np.savez(f, rhand=t99(go_m, hp_m, wrist - J0), lhand=other, obj=obj)
    res = import_sequence(fmt, f, scene=scene, object_instance=INST, mano_model=model, options={"dataset": "grab"})
    assert res.sequence.hand.side == "right"  # auto: the hand nearer the object
    assert abs(res.figures["mano_frame_angle_deg"] - 180.0) < 1e-6
    assert res.fit_error_mm["mano_keypoint_max"] < 1e-6
    assert_matches(res.sequence, gt, wrist_mm=1e-3, angle_deg=1e-4)
    # the H2O convention (R v + t) on the same file gives a different (wrong) object motion
    res2 = import_sequence(fmt, f, scene=scene, object_instance=INST, mano_model=model, options={"dataset": "h2o"})
    assert np.abs(res2.sequence.hand.transl - gt["wrist"]).max() > 1e-3


def test_npy_j0_option_and_errors(scene, gt, tmp_path):
    go, wrist, orot, opos = to_peer(gt)
    obj = np.concatenate([opos, matrix_to_rot6d_text2hoi(orot)], 1)
    f = tmp_path / "s.npz"
    go_m, hp_m = rig_pose_to_mano(go, gt["hand_pose"])  # no MANO file: MANO's template axes (docs/hand.md)
    np.savez(f, rhand=t99(go_m, hp_m, wrist - J0), obj=obj)
    with pytest.raises(SchemaError, match="J0"):
        import_sequence("text2hoi-npy-v1", f, scene=scene, object_instance=INST)
    res = import_sequence("text2hoi-npy-v1", f, scene=scene, object_instance=INST, options={"j0": ",".join(map(str, J0))})
    assert_matches(res.sequence, gt, wrist_mm=1e-3, angle_deg=1e-4)
    np.savez(f, rhand=t99(go, gt["hand_pose"], wrist)[:, :98], obj=obj)
    with pytest.raises(SchemaError, match="99"):
        import_sequence("text2hoi-npy-v1", f, scene=scene, object_instance=INST, options={"j0": "0,0,0"})
    np.savez(f, rhand=t99(go, gt["hand_pose"], wrist))
    with pytest.raises(SchemaError, match="obj"):
        import_sequence("text2hoi-npy-v1", f, scene=scene, object_instance=INST, options={"j0": "0,0,0"})
    np.savez(f, rhand=t99(go, gt["hand_pose"], wrist), obj=obj)
    with pytest.raises(SchemaError, match="left"):
        import_sequence("text2hoi-npy-v1", f, scene=scene, object_instance=INST, options={"j0": "0,0,0", "hand": "left"})


def _write_obj(path, v):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(f"v {x:.8f} {y:.8f} {z:.8f}\n" for x, y, z in v))


def _write_obj_sample(root, scene, gt, model_path, frames):
    """Text2HOI's demo layout: peer world = the object's canonical frame at frame 0, x/y shifted by
    the object's frame-0 centroid."""
    o = scene.object(INST)
    r_s, t_s = o.pose.rotation_matrix, o.pose.translation
    canon = np.asarray(object_geometry(o.object_id, o.params).mesh.vertices) * o.pose.scale
    model = load_mano_model(model_path)
    go_w = rot.matrix_to_axis_angle(r_s.T @ rot.axis_angle_to_matrix(gt["global_orient"]))
    wrist = (gt["wrist"] - t_s) @ r_s
    out = mano_forward(model, gt["hand_pose"], go_w, transl=wrist)  # synthetic model: J0 = 0
    objs = np.einsum("tij,vj->tvi", r_s.T @ gt["object_rotations"], canon) + ((gt["object_positions"] - t_s) @ r_s)[:, None]
    shift = np.array([*objs[0].mean(0)[:2], 0.0])
    for k, f in enumerate(frames):
        _write_obj(root / "object" / f"{k:03d}.obj", objs[f] - shift)
        _write_obj(root / "rhand" / f"{k:03d}.obj", out.vertices[f] - shift)
    return shift


@pytest.mark.parametrize("with_mano", [True, False])
def test_obj_meshes_with_and_without_mano(scene, gt, tmp_path, with_mano):
    model = tmp_path / "MANO_RIGHT.pkl"
    write_synthetic_mano(model)
    frames = [0, 12, 24, 39] if with_mano else [0, 24, 39]  # few frames: the mesh fit is the slow part
    root = tmp_path / "batch0_0_sample0"
    shift = _write_obj_sample(root, scene, gt, model, frames)
    assert np.linalg.norm(shift[:2]) > 0.0  # the centroid shift really happened
    res = import_sequence("text2hoi-obj-v1", root, scene=scene, object_instance=INST,
                          mano_model=model if with_mano else None)
    sub = {k: (v[frames] if isinstance(v, np.ndarray) else v) for k, v in gt.items()}
    seq = res.sequence
    assert seq.num_frames == len(frames) and seq.hand.fps == 30.0
    assert res.fit_error_mm["object_rigid_mean"] < 1e-6
    if with_mano:
        assert res.fit_error_mm["keypoint_mean"] < 1.0
        assert_matches(seq, sub, wrist_mm=1.0, angle_deg=3.0)
    else:
        print("mesh fit (mm):", res.fit_error_mm)
        assert res.fit_error_mm["surface_mean"] < 2.0 and res.fit_error_mm["fingertip_mean"] < 3.0
        assert np.linalg.norm(seq.hand.transl - sub["wrist"], axis=1).max() < 0.01
        assert np.abs(seq.object_trajectory.positions - sub["object_positions"]).max() < 1e-6


def test_obj_errors(scene, tmp_path):
    with pytest.raises(SchemaError, match="object"):
        import_sequence("text2hoi-obj-v1", tmp_path, scene=scene, object_instance=INST)
    _write_obj(tmp_path / "object" / "000.obj", np.zeros((4, 3)))
    _write_obj(tmp_path / "object" / "002.obj", np.zeros((4, 3)))
    with pytest.raises(SchemaError, match="gaps"):
        import_sequence("text2hoi-obj-v1", tmp_path, scene=scene, object_instance=INST)
