"""Optional loader for a user's own MANO model file, with the same HandOutput interface.

The file is the standard MANO pickle (``MANO_RIGHT.pkl``): keys ``v_template`` (V, 3), ``f``
(F, 3), ``weights`` (V, 16), ``J_regressor`` (16, V; may be scipy sparse), ``kintree_table``
(2, 16), ``posedirs`` (V, 3, 135), ``shapedirs`` (V, 3, 10), ``hands_components`` (45, 45),
``hands_mean`` (45,). No MANO data ships with this project: the licence is the user's.

Real MANO files were pickled with chumpy objects inside; unpickling them needs the ``chumpy``
package (unmaintained, not a dependency). Without it we raise OptionalDependencyError; with it,
chumpy arrays are converted through ``.r``. Files that hold plain numpy / scipy arrays (e.g.
re-saved ones) load without chumpy. Pickle runs code from the file: only load files you trust.

LBS follows the published MANO / SMPL model (Romero et al. 2017; Loper et al. 2015):
v_shaped = T + S betas; J = J_regressor v_shaped; v_posed = v_shaped + P (R(theta) - I)
over joints 1..15; skinning with the weights.
"""

from __future__ import annotations

import os
import pickle
from dataclasses import dataclass

import numpy as np
import torch

from photohoi_bench.core.errors import OptionalDependencyError, SchemaError
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand.constants import KEYPOINT_FROM_JOINTS_AND_TIPS, NUM_JOINTS
from photohoi_bench.hand.kinematics import HandOutput, blend_skinning, blend_skinning_torch, forward_kinematics, forward_kinematics_torch

# Fingertip vertex ids of the 778-vertex MANO mesh (thumb, index, middle, ring, pinky), as
# used by smplx (``smplx/vertex_ids.py``, "mano" entry).
MANO_TIP_VERTEX_IDS = (744, 320, 443, 554, 671)


@dataclass(frozen=True, eq=False)
class ManoModel:
    """Buffers of a MANO model file. v_template (V, 3), faces (F, 3), weights (V, 16),
    j_regressor (16, V) dense, parents (16,), posedirs (V*3, 135), shapedirs (V, 3, NB),
    hands_components (45, 45) or None, hands_mean (45,) zeros if absent, tip_vertex_ids (5,)."""

    v_template: np.ndarray
    faces: np.ndarray
    weights: np.ndarray
    j_regressor: np.ndarray
    parents: tuple[int, ...]
    posedirs: np.ndarray
    shapedirs: np.ndarray
    hands_components: np.ndarray | None
    hands_mean: np.ndarray
    tip_vertex_ids: np.ndarray
    path: str = ""


def _to_array(value, key: str, path: str) -> np.ndarray:
    if hasattr(value, "toarray"):  # scipy sparse
        value = value.toarray()
    if type(value).__module__.startswith("chumpy") and hasattr(value, "r"):
        value = value.r
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise SchemaError(f"{path}: key {key!r} is not an array ({type(value).__name__})") from e


def load_mano_model(path: str | os.PathLike, tip_vertex_ids=None) -> ManoModel:
    """Read a MANO pickle. tip_vertex_ids (5,) default to MANO's for a 778-vertex mesh; other
    vertex counts need them given explicitly."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            data = pickle.load(fh, encoding="latin1")
    except FileNotFoundError:
        raise SchemaError(f"{path}: MANO model file not found") from None
    except ModuleNotFoundError as e:
        if "chumpy" in str(e):
            raise OptionalDependencyError(
                f"{path}: this MANO file holds chumpy objects; install the 'chumpy' package to read it, "
                "or re-save its arrays as plain numpy"
            ) from e
        raise
    if not isinstance(data, dict):
        raise SchemaError(f"{path}: expected a dict of arrays, got {type(data).__name__}")
    required = ("v_template", "f", "weights", "J_regressor", "kintree_table", "posedirs", "shapedirs")
    missing = [k for k in required if k not in data]
    if missing:
        raise SchemaError(f"{path}: missing keys {missing} (expected the MANO pickle layout)")
    arr = {k: _to_array(data[k], k, path) for k in required}
    v = arr["v_template"]
    nv = v.shape[0]
    if v.ndim != 2 or v.shape[1] != 3:
        raise SchemaError(f"{path}: v_template must be (V, 3), got {v.shape}")
    checks = {"weights": (nv, NUM_JOINTS), "J_regressor": (NUM_JOINTS, nv), "kintree_table": (2, NUM_JOINTS),
              "posedirs": (nv, 3, 9 * (NUM_JOINTS - 1))}
    for k, shape in checks.items():
        if arr[k].shape != shape:
            raise SchemaError(f"{path}: {k} must have shape {shape}, got {arr[k].shape}")
    if arr["shapedirs"].ndim != 3 or arr["shapedirs"].shape[:2] != (nv, 3):
        raise SchemaError(f"{path}: shapedirs must be (V, 3, NB), got {arr['shapedirs'].shape}")
    kin = arr["kintree_table"].astype(np.int64)
    id_to_col = {int(kin[1, i]): i for i in range(kin.shape[1])}
    parents = tuple([-1] + [id_to_col[int(kin[0, i])] for i in range(1, kin.shape[1])])
    comps = _to_array(data["hands_components"], "hands_components", path) if "hands_components" in data else None
    mean = _to_array(data["hands_mean"], "hands_mean", path) if "hands_mean" in data else np.zeros(45)
    if tip_vertex_ids is None:
        if nv != 778:
            raise SchemaError(f"{path}: {nv} vertices; pass tip_vertex_ids (5 fingertip vertex ids) for a non-MANO mesh")
        tip_vertex_ids = MANO_TIP_VERTEX_IDS
    return ManoModel(v, arr["f"].astype(np.int64), arr["weights"], arr["J_regressor"], parents,
                     arr["posedirs"].reshape(nv * 3, -1), arr["shapedirs"], comps, mean.reshape(45),
                     np.asarray(tip_vertex_ids, dtype=np.int64), path)


def _full_pose(model: ManoModel, hand_pose, flat_hand_mean: bool, lib):
    if hand_pose.shape[-1] != 45:
        if model.hands_components is None:
            raise SchemaError("hand_pose: PCA coefficients given but the model has no hands_components")
        comps = model.hands_components[: hand_pose.shape[-1]]
        hand_pose = hand_pose @ (comps if lib is np else torch.as_tensor(comps, dtype=hand_pose.dtype))
    if not flat_hand_mean:
        hand_pose = hand_pose + (model.hands_mean if lib is np else torch.as_tensor(model.hands_mean, dtype=hand_pose.dtype))
    return hand_pose


def mano_forward(model: ManoModel, hand_pose: np.ndarray, global_orient=None, betas=None, transl=None,
                 flat_hand_mean: bool = True) -> HandOutput:
    """MANO LBS in numpy. hand_pose (B, 45) axis-angle or (B, n<45) PCA coefficients,
    global_orient (B, 3), betas (B, NB), transl (B, 3). flat_hand_mean=True: pose 0 = flat hand
    (False adds the model's hands_mean)."""
    hand_pose = np.atleast_2d(np.asarray(hand_pose, np.float64))
    bsz = hand_pose.shape[0]
    go = np.zeros((bsz, 3)) if global_orient is None else np.atleast_2d(global_orient)
    tr = np.zeros((bsz, 3)) if transl is None else np.atleast_2d(transl)
    nb = model.shapedirs.shape[-1]
    betas = np.zeros((bsz, nb)) if betas is None else np.atleast_2d(betas)
    hand_pose = _full_pose(model, hand_pose, flat_hand_mean, np)
    v_shaped = model.v_template + np.einsum("vkl,bl->bvk", model.shapedirs[..., : betas.shape[1]], betas)
    joints = np.einsum("jv,bvk->bjk", model.j_regressor, v_shaped)
    rots = rot.axis_angle_to_matrix(np.concatenate([go[:, None], hand_pose.reshape(bsz, 15, 3)], 1))
    pose_feature = (rots[:, 1:] - np.eye(3)).reshape(bsz, -1)
    v_posed = v_shaped + (pose_feature @ model.posedirs.T).reshape(bsz, -1, 3)
    out_r, out_p = [], []
    verts = np.empty_like(v_posed)
    for b in range(bsz):  # rest joints depend on betas, so per sample
        wr, wp = forward_kinematics(rots[b : b + 1], joints[b], model.parents)
        verts[b] = blend_skinning(v_posed[b], model.weights, wr, wp, joints[b])[0]
        out_r.append(wr[0])
        out_p.append(wp[0])
    wr, wp = np.stack(out_r), np.stack(out_p)
    verts = verts + tr[:, None]
    jts = wp + tr[:, None]
    kp = np.concatenate([jts, verts[:, model.tip_vertex_ids]], 1)[:, list(KEYPOINT_FROM_JOINTS_AND_TIPS)]
    tf = np.zeros((bsz, NUM_JOINTS, 4, 4))
    tf[..., :3, :3], tf[..., :3, 3], tf[..., 3, 3] = wr, jts, 1.0
    return HandOutput(verts, jts, kp, tf, model.faces)


def mano_forward_torch(model: ManoModel, hand_pose: torch.Tensor, global_orient=None, betas=None, transl=None,
                       flat_hand_mean: bool = True) -> HandOutput:
    """Torch twin of ``mano_forward`` (differentiable in all inputs)."""
    dt, dev = hand_pose.dtype, hand_pose.device
    conv = lambda a: torch.as_tensor(a, dtype=dt, device=dev)
    bsz = hand_pose.shape[0]
    go = torch.zeros(bsz, 3, dtype=dt, device=dev) if global_orient is None else global_orient
    tr = torch.zeros(bsz, 3, dtype=dt, device=dev) if transl is None else transl
    nb = model.shapedirs.shape[-1]
    betas = torch.zeros(bsz, nb, dtype=dt, device=dev) if betas is None else betas
    hand_pose = _full_pose(model, hand_pose, flat_hand_mean, torch)
    v_shaped = conv(model.v_template) + torch.einsum("vkl,bl->bvk", conv(model.shapedirs[..., : betas.shape[1]]), betas)
    joints = torch.einsum("jv,bvk->bjk", conv(model.j_regressor), v_shaped)
    rots = rot.axis_angle_to_matrix_torch(torch.cat([go[:, None], hand_pose.reshape(bsz, 15, 3)], 1))
    eye = torch.eye(3, dtype=dt, device=dev)
    pose_feature = (rots[:, 1:] - eye).reshape(bsz, -1)
    v_posed = v_shaped + (pose_feature @ conv(model.posedirs).T).reshape(bsz, -1, 3)
    weights = conv(model.weights)
    verts, wrs, wps = [], [], []
    for b in range(bsz):
        wr, wp = forward_kinematics_torch(rots[b : b + 1], joints[b], model.parents)
        verts.append(blend_skinning_torch(v_posed[b], weights, wr, wp, joints[b])[0])
        wrs.append(wr[0])
        wps.append(wp[0])
    verts = torch.stack(verts) + tr[:, None]
    jts = torch.stack(wps) + tr[:, None]
    wr = torch.stack(wrs)
    tips = verts[:, torch.as_tensor(model.tip_vertex_ids, device=dev)]
    kp = torch.cat([jts, tips], 1)[:, list(KEYPOINT_FROM_JOINTS_AND_TIPS)]
    bottom = torch.zeros(bsz, NUM_JOINTS, 1, 4, dtype=dt, device=dev)
    bottom[..., 0, 3] = 1.0
    tf = torch.cat([torch.cat([wr, jts[..., None]], -1), bottom], -2)
    return HandOutput(verts, jts, kp, tf, torch.as_tensor(model.faces, device=dev))
