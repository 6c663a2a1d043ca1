"""The optional MANO loader on a small synthetic pickle in the MANO layout."""

import pickle

import numpy as np
import pytest
import scipy.sparse
import torch
from scipy.spatial.transform import Rotation

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.hand import load_mano_model, mano_forward, mano_forward_torch
from photohoi_bench.hand.constants import PARENTS

V = 40


@pytest.fixture()
def model_path(tmp_path):
    rng = np.random.default_rng(0)
    weights = rng.uniform(size=(V, 16)) ** 4
    weights /= weights.sum(1, keepdims=True)
    jreg = rng.uniform(size=(16, V)) * (rng.uniform(size=(16, V)) < 0.3)
    jreg[:, 0] += 1e-3
    jreg /= jreg.sum(1, keepdims=True)
    data = {
        "v_template": rng.normal(scale=0.05, size=(V, 3)),
        "f": rng.integers(0, V, size=(60, 3)).astype(np.int32),
        "weights": weights,
        "J_regressor": scipy.sparse.csc_matrix(jreg),
        "kintree_table": np.array([[4294967295] + list(PARENTS[1:]), list(range(16))], dtype=np.int64),
        "posedirs": rng.normal(scale=1e-3, size=(V, 3, 135)),
        "shapedirs": rng.normal(scale=1e-2, size=(V, 3, 10)),
        "hands_components": np.linalg.qr(rng.normal(size=(45, 45)))[0],
        "hands_mean": rng.normal(scale=0.1, size=45),
    }
    path = tmp_path / "MANO_SYNTH.pkl"
    with open(path, "wb") as fh:
        pickle.dump(data, fh, protocol=2)
    return path, data


def reference_lbs(data, pose, go, betas):
    """Independent, loop-based MANO LBS (per joint 4x4 matrices)."""
    v = data["v_template"] + data["shapedirs"] @ betas
    j = data["J_regressor"].toarray() @ v
    aa = np.concatenate([go, pose]).reshape(16, 3)
    rots = Rotation.from_rotvec(aa).as_matrix()
    feat = np.concatenate([(rots[k] - np.eye(3)).ravel() for k in range(1, 16)])
    v = v + data["posedirs"] @ feat
    g = [None] * 16
    for k in range(16):
        local = np.eye(4)
        local[:3, :3] = rots[k]
        local[:3, 3] = j[k] - (j[PARENTS[k]] if k else 0)
        g[k] = local if k == 0 else g[PARENTS[k]] @ local
    out = np.zeros_like(v)
    for i in range(V):
        m = sum(data["weights"][i, k] * (g[k] @ np.block([[np.eye(3), -j[k][:, None]], [np.zeros((1, 3)), np.ones((1, 1))]]))
                for k in range(16))
        out[i] = (m @ np.append(v[i], 1.0))[:3]
    return out, np.array([gk[:3, 3] for gk in g])


def test_loader_shapes_template_and_lbs(model_path):
    path, data = model_path
    tips = (1, 2, 3, 4, 5)
    model = load_mano_model(path, tip_vertex_ids=tips)
    rng = np.random.default_rng(1)
    zero = mano_forward(model, np.zeros((2, 45)))
    assert zero.vertices.shape == (2, V, 3) and zero.joints.shape == (2, 16, 3)
    assert zero.keypoints.shape == (2, 21, 3) and zero.joint_transforms.shape == (2, 16, 4, 4)
    assert np.allclose(zero.vertices[0], data["v_template"])
    betas = rng.normal(size=(1, 10))
    shaped = mano_forward(model, np.zeros((1, 45)), betas=betas)
    assert np.allclose(shaped.vertices[0], data["v_template"] + data["shapedirs"] @ betas[0])
    pose, go = rng.normal(scale=0.3, size=45), rng.normal(scale=0.3, size=3)
    out = mano_forward(model, pose[None], go[None], betas)
    ref_v, ref_j = reference_lbs(data, pose, go[0] if go.ndim > 1 else go, betas[0])
    assert np.allclose(out.vertices[0], ref_v, atol=1e-10)
    assert np.allclose(out.joints[0], ref_j, atol=1e-10)
    assert np.allclose(out.keypoints[0, 4], out.vertices[0, 1])  # thumb tip = first tip vertex
    out_t = mano_forward_torch(model, torch.tensor(pose[None]), torch.tensor(go[None]), torch.tensor(betas))
    assert np.allclose(out_t.vertices.numpy(), out.vertices, atol=1e-10)
    # hands_mean / PCA
    mean_out = mano_forward(model, np.zeros((1, 45)), flat_hand_mean=False)
    assert np.allclose(mean_out.vertices, mano_forward(model, data["hands_mean"][None]).vertices)
    pca = mano_forward(model, np.ones((1, 6)))
    assert np.allclose(pca.vertices, mano_forward(model, (np.ones(6) @ data["hands_components"][:6])[None]).vertices)


def test_loader_errors(model_path, tmp_path):
    path, data = model_path
    with pytest.raises(SchemaError):
        load_mano_model(path)  # V != 778 needs tip ids
    bad = dict(data)
    del bad["weights"]
    p = tmp_path / "bad.pkl"
    p.write_bytes(pickle.dumps(bad))
    with pytest.raises(SchemaError, match="weights"):
        load_mano_model(p, tip_vertex_ids=(0, 1, 2, 3, 4))
    with pytest.raises(SchemaError):
        load_mano_model(tmp_path / "missing.pkl")


def test_chumpy_file_needs_chumpy(tmp_path):
    from photohoi_bench.core.errors import OptionalDependencyError

    p = tmp_path / "chumpy.pkl"
    p.write_bytes(b"cchumpy.ch\nCh\n.")  # a pickle that references chumpy.ch.Ch, as real MANO files do
    try:
        import chumpy  # noqa: F401
    except ImportError:
        with pytest.raises(OptionalDependencyError, match="chumpy"):
            load_mano_model(p, tip_vertex_ids=(0, 1, 2, 3, 4))
