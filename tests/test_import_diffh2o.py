"""DiffH2O results_*.npy: [T, 117] motion, 24 PCA, rot6d rows, v @ R objects, 20 fps, mirrored names."""

import numpy as np
import pytest
from test_import_mano_npz import INST, SCENE, to_peer

from baselines.importers import import_sequence
from baselines.importers.mano import matrix_to_rot6d_rows
from baselines.importers.synthetic import synthetic_interaction, write_synthetic_mano
from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import make_params, mirror_params
from photohoi_bench.recover.scene_files import load_scene

M = np.diag([-1.0, 1.0, 1.0])


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


def motion_row(go, wrist, coeffs, orot, opos, side):
    t = len(go)
    m = np.zeros((t, 117))
    sp, sc, sg = ((slice(0, 3), slice(6, 30), slice(30, 36)) if side == "left" else (slice(3, 6), slice(36, 60), slice(60, 66)))
    m[:, sp] = wrist
    m[:, sc] = coeffs
    m[:, sg] = matrix_to_rot6d_rows(rot.axis_angle_to_matrix(go))
    m[:, -9:-6] = opos
    m[:, -6:] = matrix_to_rot6d_rows(np.swapaxes(orot, -1, -2))  # applied as v @ R
    # the other hand far away
    other = slice(3, 6) if side == "left" else slice(0, 3)
    m[:, other] = wrist + 1.0
    return m


def gt_from_pca(scene, comps, seed=0):
    gt = synthetic_interaction(scene, INST, frames=30)
    rng = np.random.default_rng(seed)
    coeffs = np.repeat(rng.normal(scale=0.3, size=(1, 24)), 30, 0) * np.linspace(0, 1, 30)[:, None]
    gt["hand_pose"] = coeffs @ comps[:24]
    return gt, coeffs


def test_diffh2o_right_hand_20fps(scene, tmp_path):
    model = tmp_path / "MANO_RIGHT.pkl"
    data = write_synthetic_mano(model)
    gt, coeffs = gt_from_pca(scene, data["hands_components"])
    go, wrist, orot, opos = to_peer(gt)
    f = tmp_path / "results_test_grab.npy"
    np.save(f, {"motion": [[motion_row(go, wrist, coeffs, orot, opos, "right")]], "text": ["lift the apple"], "lengths": [30]},
            allow_pickle=True)
    res = import_sequence("diffh2o-npy-v1", f, scene=scene, object_instance=INST, mano_model=model)
    seq = res.sequence
    assert seq.hand.fps == 20.0 and seq.num_frames == 30 and seq.hand.side == "right"
    assert np.linalg.norm(seq.hand.transl - gt["wrist"], axis=1).max() < 1e-6
    assert np.abs(seq.object_trajectory.rotation_matrices - gt["object_rotations"]).max() < 1e-6
    assert np.abs(seq.hand.hand_pose - gt["hand_pose"]).max() < 1e-6
    res30 = import_sequence("diffh2o-npy-v1", f, scene=scene, object_instance=INST, mano_model=model, options={"fps": "30"})
    s30 = res30.sequence
    assert s30.hand.fps == 30.0 and s30.num_frames == 44  # 29 / 20 s at 30 fps
    assert np.allclose(s30.hand.transl[3], gt["wrist"][2])  # t = 0.1 s
    with pytest.raises(SchemaError, match="MANO"):
        import_sequence("diffh2o-npy-v1", f, scene=scene, object_instance=INST)  # PCA without a MANO file


def test_diffh2o_mirrored_sample_is_unmirrored(scene, tmp_path):
    left = tmp_path / "MANO_LEFT.pkl"
    data = write_synthetic_mano(left, side="left")
    gt, coeffs = gt_from_pca(scene, data["hands_components"], seed=1)
    # the file holds the mirror image: a left hand in a world reflected across x = 0
    go, wrist, orot, opos = to_peer(gt)
    lp = make_params(gt["hand_pose"], go, wrist)  # gt["hand_pose"] read as the left hand's pose
    mo, mp = M @ orot @ M, opos @ M
    f = tmp_path / "results_m.npy"
    np.save(f, {"motion": [[motion_row(lp.global_orient, lp.transl, coeffs, mo, mp, "left")]], "seq_names": ["s1_apple_lift_m"]},
            allow_pickle=True)
    res = import_sequence("diffh2o-npy-v1", f, scene=scene, object_instance=INST, mano_model={"left": left})
    seq = res.sequence
    assert res.figures["mirrored"] == 1.0 and seq.hand.side == "right"
    # expected: the mirror of the file's left hand, placed on the scene object
    exp = mirror_params(lp)
    assert np.abs(seq.hand.hand_pose - exp.hand_pose).max() < 1e-6
    # un-mirroring restores the object of to_peer; the wrist keeps its pose relative to it
    rel = np.einsum("tji,tj->ti", seq.object_trajectory.rotation_matrices, seq.hand.transl - seq.object_trajectory.positions)
    rel_exp = np.einsum("tji,tj->ti", orot, exp.transl - opos)
    assert np.abs(rel - rel_exp).max() < 1e-6
    keep = import_sequence("diffh2o-npy-v1", f, scene=scene, object_instance=INST, mano_model={"left": left},
                           options={"unmirror": "false"})
    assert keep.sequence.hand.side == "left"


def test_diffh2o_errors(scene, tmp_path):
    model = tmp_path / "MANO_RIGHT.pkl"
    write_synthetic_mano(model)
    f = tmp_path / "r.npy"
    np.save(f, {"motion": [[np.zeros((10, 100))]]}, allow_pickle=True)
    with pytest.raises(SchemaError, match="117"):
        import_sequence("diffh2o-npy-v1", f, scene=scene, object_instance=INST, mano_model=model)
    np.save(f, {"text": ["x"]}, allow_pickle=True)
    with pytest.raises(SchemaError, match="motion"):
        import_sequence("diffh2o-npy-v1", f, scene=scene, object_instance=INST, mano_model=model)
