"""mano-aa-npz-v1 and the shared import steps (placement, phases, task, errors, CLI, replay)."""

import json

import numpy as np
import pytest

from baselines.importers import IMPORTERS, import_sequence
from baselines.importers.common import infer_phases, resample_motion, PeerMotion
from baselines.importers.mano import rig_pose_to_mano
from baselines.importers.synthetic import synthetic_interaction, write_synthetic_mano
from photohoi_bench.core.errors import RegistryError, SchemaError
from photohoi_bench.core.types import HOISequence
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import default_rig, hand_pose_to_euler
from photohoi_bench.recover.scene_files import load_scene

SCENE = "kitchen-01"
INST = "apple-1"


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


@pytest.fixture(scope="module")
def gt(scene):
    return synthetic_interaction(scene, INST, frames=40)


def peer_world():
    """An arbitrary peer world: x_peer = A x_scene + b."""
    return rot.axis_angle_to_matrix(np.array([0.4, -1.1, 0.7])), np.array([1.5, -2.0, 0.3])


def to_peer(gt):
    a, b = peer_world()
    g = a @ rot.axis_angle_to_matrix(gt["global_orient"])
    return (rot.matrix_to_axis_angle(g), gt["wrist"] @ a.T + b, a @ gt["object_rotations"], gt["object_positions"] @ a.T + b)


def as_mano(go, hp):
    """A rig pose written as a MANO pose (MANO's template axes and rest bones, docs/hand.md): what
    the importer turns back into the rig pose."""
    return rig_pose_to_mano(go, hp)


def assert_matches(seq, gt, wrist_mm=1.0, angle_deg=0.5):
    assert seq.num_frames == len(gt["wrist"])
    werr = np.linalg.norm(seq.hand.transl - gt["wrist"], axis=1).max() * 1e3
    assert werr < wrist_mm, werr
    assert np.abs(seq.object_trajectory.positions - gt["object_positions"]).max() < 1e-6
    rerr = np.abs(seq.object_trajectory.rotation_matrices - gt["object_rotations"]).max()
    assert rerr < 1e-6
    rig = default_rig(seq.hand.side)
    de = np.degrees(np.abs(hand_pose_to_euler(rig, seq.hand.hand_pose) - hand_pose_to_euler(rig, gt["hand_pose"]))).max()
    assert de < angle_deg, de
    g = rot.axis_angle_to_matrix(seq.hand.global_orient) @ np.swapaxes(rot.axis_angle_to_matrix(gt["global_orient"]), -1, -2)
    assert np.degrees(np.arccos(np.clip((np.trace(g, axis1=-2, axis2=-1) - 1) / 2, -1, 1))).max() < angle_deg


def test_registry_lists_versioned_formats():
    names = IMPORTERS.names()
    for n in ("text2hoi-obj-v1", "text2hoi-npy-v1", "openhoi-obj-v1", "openhoi-npy-v1", "diffh2o-npy-v1",
              "graspd-npy-v1", "grasptta-json-v1", "mano-aa-npz-v1"):
        assert n in names and IMPORTERS.metadata(n)["peer"]
    with pytest.raises(RegistryError, match="did you mean"):
        IMPORTERS.get("text2hoi-obj-v2")


def test_npz_reproduces_poses_and_phases(scene, gt, tmp_path):
    go, wrist, orot, opos = to_peer(gt)
    f = tmp_path / "seq.npz"
    go_m, hp_m = as_mano(go, gt["hand_pose"])
    np.savez(f, global_orient=go_m, hand_pose=hp_m, transl=wrist, object_rotation=orot, object_translation=opos)
    res = import_sequence("mano-aa-npz-v1", f, scene=scene, object_instance=INST)
    seq = res.sequence
    assert_matches(seq, gt, wrist_mm=1e-3, angle_deg=1e-4)
    names = [p.name for p in seq.phases]
    assert names == ["approach", "grasp", "manipulation"]  # ends holding the lifted apple
    assert seq.phase("manipulation").start == 21 and seq.phase("approach").end == 10
    assert seq.task.interaction_object == INST and seq.hand.fps == 30.0
    # round trip through the file format replay reads
    seq.save_npz(tmp_path / "out.npz")
    back = HOISequence.load_npz(tmp_path / "out.npz")
    assert np.allclose(back.hand.transl, seq.hand.transl)


def test_npz_mano_transl_needs_j0(scene, gt, tmp_path):
    go, wrist, orot, opos = to_peer(gt)
    j0 = np.array([0.0957, 0.0064, 0.0062])
    f = tmp_path / "seq.npz"
    go, hp = as_mano(go, gt["hand_pose"])
    np.savez(f, global_orient=go, hand_pose=hp, transl=wrist - j0, object_rotation=orot, object_translation=opos,
             transl_kind="mano")
    with pytest.raises(SchemaError, match="j0"):
        import_sequence("mano-aa-npz-v1", f, scene=scene, object_instance=INST)
    np.savez(f, global_orient=go, hand_pose=hp, transl=wrist - j0, object_rotation=orot, object_translation=opos,
             transl_kind="mano", j0=j0)
    assert_matches(import_sequence("mano-aa-npz-v1", f, scene=scene, object_instance=INST).sequence, gt, 1e-3, 1e-4)


def test_npz_errors(scene, gt, tmp_path):
    f = tmp_path / "bad.npz"
    np.savez(f, global_orient=gt["global_orient"], transl=gt["wrist"])
    with pytest.raises(SchemaError, match="hand_pose"):
        import_sequence("mano-aa-npz-v1", f, scene=scene, object_instance=INST)
    np.savez(f, global_orient=gt["global_orient"], hand_pose=gt["hand_pose"][:, :40], transl=gt["wrist"])
    with pytest.raises(SchemaError, match="MANO"):
        import_sequence("mano-aa-npz-v1", f, scene=scene, object_instance=INST)  # PCA without a MANO file
    np.savez(f, global_orient=gt["global_orient"][:, :2], hand_pose=gt["hand_pose"], transl=gt["wrist"])
    with pytest.raises(SchemaError, match="global_orient"):
        import_sequence("mano-aa-npz-v1", f, scene=scene, object_instance=INST)
    np.savez(f, global_orient=gt["global_orient"], hand_pose=gt["hand_pose"], transl=gt["wrist"])
    with pytest.raises(SchemaError, match="object"):
        import_sequence("mano-aa-npz-v1", f, scene=scene)  # several candidate objects
    with pytest.raises(SchemaError, match="option"):
        import_sequence("mano-aa-npz-v1", f, scene=scene, object_instance=INST, options={"bogus": "1"})


def test_npz_pca_with_user_mano_file(scene, gt, tmp_path):
    model = tmp_path / "MANO_RIGHT.pkl"
    data = write_synthetic_mano(model)
    go, wrist, orot, opos = to_peer(gt)
    coeffs = gt["hand_pose"] @ data["hands_components"].T  # 45 orthonormal components: exact
    f = tmp_path / "pca.npz"
    np.savez(f, global_orient=go, hand_pose=coeffs[:, :44] * 0 + coeffs[:, :44], transl=wrist, object_rotation=orot,
             object_translation=opos)
    res = import_sequence("mano-aa-npz-v1", f, scene=scene, object_instance=INST, mano_model=model)
    full = coeffs[:, :44] @ data["hands_components"][:44]
    rig = default_rig()
    de = np.degrees(np.abs(hand_pose_to_euler(rig, res.sequence.hand.hand_pose) - hand_pose_to_euler(rig, full))).max()
    assert de < 1e-4
    assert res.fit_error_mm["mano_keypoint_max"] < 1e-6  # the synthetic MANO is the rig's skeleton
    assert res.figures["mano_frame_angle_deg"] < 1e-6


def test_static_grasp_gets_timeline(scene, gt, tmp_path):
    go, wrist, orot, opos = to_peer(gt)
    k = 25  # a held frame, object lifted
    f = tmp_path / "one.npz"
    go_m, hp_m = as_mano(go[k], gt["hand_pose"][k])
    np.savez(f, global_orient=go_m[0], hand_pose=hp_m[0], transl=wrist[k], object_rotation=orot[k:k + 1],
             object_translation=opos[k:k + 1])
    seq = import_sequence("mano-aa-npz-v1", f, scene=scene, object_instance=INST).sequence
    names = [p.name for p in seq.phases]
    assert names[:3] == ["approach", "grasp", "manipulation"]
    g = seq.phase("grasp").end - 1  # last grasp frame: the object still at the scene pose
    assert np.allclose(seq.object_trajectory.positions[g], scene.object(INST).pose.translation)
    # relative hand-object pose kept: hand at the grasp = gt frame k relative to its object
    rel_gt = gt["object_rotations"][k].T @ (gt["wrist"][k] - gt["object_positions"][k])
    rel = seq.object_trajectory.rotation_matrices[g].T @ (seq.hand.transl[g] - seq.object_trajectory.positions[g])
    assert np.linalg.norm(rel - rel_gt) < 1e-6
    # the scene's task on the apple is "next to the mug": the planner's path, then release and retreat
    assert seq.task.relation == "next_to" and names[-2:] == ["release", "retreat"]
    assert np.linalg.norm(seq.object_trajectory.positions[-1] - seq.object_trajectory.positions[0]) > 0.05
    lift = import_sequence("mano-aa-npz-v1", f, scene=scene, object_instance=INST, instruction="pick up the apple").sequence
    assert lift.task.relation == "lifted" and [p.name for p in lift.phases] == ["approach", "grasp", "manipulation"]
    assert lift.object_trajectory.positions[-1, 2] - lift.object_trajectory.positions[0, 2] > 0.11  # naive lift


def test_phase_rule_and_resampling():
    eye = np.repeat(np.eye(3)[None], 10, 0)
    pos = np.zeros((10, 3))
    pos[4:7, 2] = [0.01, 0.02, 0.03]
    pos[7:, 2] = 0.03
    contact = np.array([0, 0, 1, 1, 1, 1, 1, 1, 0, 0], bool)
    ph = infer_phases(contact, eye, pos)
    assert [(p.name, p.start, p.end) for p in ph] == [("approach", 0, 2), ("grasp", 2, 4), ("manipulation", 4, 6),
                                                     ("release", 6, 8), ("retreat", 8, 10)]
    assert [p.name for p in infer_phases(np.zeros(5, bool), eye[:5], np.zeros((5, 3)))] == ["approach"]
    m = PeerMotion(np.zeros((3, 3)), np.zeros((3, 45)), np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]]), eye[:3], np.zeros((3, 3)),
                   "right", 20.0)
    r = resample_motion(m, 30.0)
    assert r.fps == 30.0 and len(r.wrist) == 4 and np.allclose(r.wrist[:, 0], [0, 2 / 3, 4 / 3, 2])


def test_cli_import_then_replay(scene, gt, tmp_path, capsys):
    from photohoi_bench.cli.main import main

    go, wrist, orot, opos = to_peer(gt)
    f = tmp_path / "seq.npz"
    go_m, hp_m = as_mano(go, gt["hand_pose"])
    np.savez(f, global_orient=go_m, hand_pose=hp_m, transl=wrist, object_rotation=orot, object_translation=opos)
    out = tmp_path / "imported.npz"
    assert main(["import", "mano-aa-npz-v1", str(f), "--scene", SCENE, "--object", INST, "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["num_frames"] == 40 and doc["task"]["interaction_object"] == INST and doc["phases"][0][0] == "approach"
    assert main(["import", "--list", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["count"] == 8
    assert main(["import", "diffh2o-npy-v1", str(f), "--scene", SCENE, "--out", str(out)]) == 2  # bad input -> exit 2
    assert "error" in capsys.readouterr().err
    assert main(["replay", str(out), "--scene", SCENE, "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["task"]["interaction_object"] == INST and "tsr" in rep and rep["geometric"]["frames"]
