"""Grasp'D outputs/{exp}.npy and GraspTTA obj_id_*.json: static grasps, units, frame flips, PCA."""

import json

import numpy as np
import pytest

from baselines.importers import import_sequence
from baselines.importers.synthetic import write_synthetic_mano
from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.recover.scene_files import load_scene

SCENE, INST = "kitchen-01", "apple-1"
J0 = np.array([0.0957, 0.0064, 0.0062])


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


def grasp_frame(seq):
    return seq.phase("grasp").end - 1


def rel_pose(seq, k):
    r, p = seq.object_trajectory.rotation_matrices[k], seq.object_trajectory.positions[k]
    return r.T @ rot.axis_angle_to_matrix(seq.hand.global_orient[k]), r.T @ (seq.hand.transl[k] - p)


def test_graspd_units_and_free_joint(scene, tmp_path):
    model = tmp_path / "MANO_RIGHT.pkl"
    data = write_synthetic_mano(model, origin=J0)
    rng = np.random.default_rng(3)
    pca = rng.normal(scale=0.3, size=44)
    aa = np.array([0.2, -0.3, 0.5])
    r_q = rot.axis_angle_to_matrix(np.array([0.0, 1.0, 0.3]))
    quat = rot.matrix_to_quat(r_q)  # wxyz
    s_h = 2.0
    want_wrist = np.array([0.05, -0.07, 0.04])  # metres, object frame
    p = s_h * want_wrist - r_q @ (s_h * J0)
    f = tmp_path / "exp.npy"
    np.save(f, {"result": {"final_mano_q": np.concatenate([aa, pca]), "final_joint_q": np.concatenate([p, quat[1:], quat[:1]])},
                "obj_config": {"rescale": 0.2}, "name": "apple"}, allow_pickle=True)
    res = import_sequence("graspd-npy-v1", f, scene=scene, object_instance=INST, mano_model=model,
                          instruction="pick up the apple")
    seq = res.sequence
    assert abs(res.figures["object_scale_vs_hand"] - 1.0) < 1e-9
    r_rel, p_rel = rel_pose(seq, grasp_frame(seq))
    assert np.linalg.norm(p_rel - want_wrist) < 1e-6
    assert np.abs(r_rel - r_q @ rot.axis_angle_to_matrix(aa)).max() < 1e-6
    assert np.abs(seq.hand.hand_pose[grasp_frame(seq)] - pca @ data["hands_components"][:44]).max() < 1e-6
    assert [p.name for p in seq.phases] == ["approach", "grasp", "manipulation"]
    with pytest.raises(SchemaError, match="MANO"):
        import_sequence("graspd-npy-v1", f, scene=scene, object_instance=INST)
    np.save(f, {"result": {"final_mano_q": np.zeros(40), "final_joint_q": np.zeros(7)}}, allow_pickle=True)
    with pytest.raises(SchemaError, match="47"):
        import_sequence("graspd-npy-v1", f, scene=scene, object_instance=INST, mano_model=model)


def test_grasptta_json_object_pose_and_flip(scene, tmp_path):
    model = tmp_path / "MANO_RIGHT.pkl"
    data = write_synthetic_mano(model, origin=J0)
    rng = np.random.default_rng(4)
    pca = rng.normal(scale=0.3, size=45)
    go = np.array([-1.2, 0.1, 1.9])
    want_wrist = np.array([0.02, -0.08, 0.05])  # object frame, metres
    r_o = rot.axis_angle_to_matrix(np.array([0.3, 0.2, -0.4]))
    t_o = np.array([0.01, -0.02, 0.6])
    # the grasp frame: object at [R | t]; the hand's wrist there is R want + t = J0 + transl
    g_world = r_o @ rot.axis_angle_to_matrix(go)
    transl = r_o @ want_wrist + t_o - J0
    params = np.concatenate([np.zeros(10), rot.matrix_to_axis_angle(g_world), pca, transl])
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = r_o, t_o
    f = tmp_path / "obj_id_4.json"
    f.write_text(json.dumps({"recon_params": [[params.tolist()], [params.tolist()]], "R_list": [m.tolist(), m.tolist()]}))
    out = {}
    for flip in ("false", "true"):
        res = import_sequence("grasptta-json-v1", f, scene=scene, object_instance=INST, mano_model=model,
                              instruction="pick up the apple", options={"flip": flip, "grasp": "1"})
        seq = res.sequence
        r_rel, p_rel = rel_pose(seq, grasp_frame(seq))
        assert np.linalg.norm(p_rel - want_wrist) < 1e-6
        assert np.abs(r_rel - rot.axis_angle_to_matrix(go)).max() < 1e-6
        assert np.abs(seq.hand.hand_pose[grasp_frame(seq)] - pca @ data["hands_components"]).max() < 1e-6
        assert res.fit_error_mm["mano_keypoint_max"] < 1e-6
        out[flip] = seq.hand.transl
    assert np.allclose(out["false"], out["true"])  # the flip of hand and object drops out
    f.write_text(json.dumps({"recon_params": [[params[:60].tolist()]]}))
    with pytest.raises(SchemaError, match="61"):
        import_sequence("grasptta-json-v1", f, scene=scene, object_instance=INST, mano_model=model)
    with pytest.raises(SchemaError, match="MANO"):
        f.write_text(json.dumps({"recon_params": [[params.tolist()]]}))
        import_sequence("grasptta-json-v1", f, scene=scene, object_instance=INST)
