"""Forward kinematics and linear blend skinning (smplx ``lbs.py`` style pure functions).

``forward`` (numpy) and ``forward_torch`` (batched, differentiable) give the same
``HandOutput``. Per-sample ``scale`` multiplies the posed hand about the wrist before
``transl`` is added, so ``vertices = scale * LBS(pose) + transl``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from photohoi_bench.hand.constants import KEYPOINT_FROM_JOINTS_AND_TIPS, PARENTS, TIP_PARENT_JOINTS
from photohoi_bench.hand.params import HandParams, local_rotations, local_rotations_torch

_TIP_PARENTS = list(TIP_PARENT_JOINTS)
_KEYPOINT_INDEX = list(KEYPOINT_FROM_JOINTS_AND_TIPS)


@dataclass(frozen=True)
class HandOutput:
    """Posed hands (numpy arrays or torch tensors, float64 for numpy).

    vertices (B, V, 3) m; joints (B, 16, 3) m, MANO order; keypoints (B, 21, 3) m, KEYPOINT_NAMES
    order; joint_transforms (B, 16, 4, 4): world pose of each joint frame (rotation = the
    accumulated joint rotation, which is the identity in the rest pose; translation = the posed
    joint position); faces (F, 3) of the mesh, shared by the batch.
    """

    vertices: Any
    joints: Any
    keypoints: Any
    joint_transforms: Any
    faces: Any = None


# ---- numpy -------------------------------------------------------------------------------


def forward_kinematics(rotations: np.ndarray, rest_joints: np.ndarray, parents=PARENTS) -> tuple[np.ndarray, np.ndarray]:
    """Chain the local rotations.

    rotations (B, J, 3, 3) relative to the parent, rest_joints (J, 3) ->
    world rotations (B, J, 3, 3), world joint positions (B, J, 3).
    """
    bsz, nj = rotations.shape[:2]
    world_r = np.empty_like(rotations)
    world_p = np.empty((bsz, nj, 3))
    world_r[:, 0] = rotations[:, 0]
    world_p[:, 0] = rest_joints[0]
    # a level of the tree at a time (the five digits together): the same per-joint products as
    # one joint at a time (tests/test_photohoi_v8_speed.py), in a third of the numpy calls
    for level, up in _tree_levels(tuple(parents[:nj])):
        world_r[:, level] = world_r[:, up] @ rotations[:, level]
        world_p[:, level] = world_p[:, up] + np.einsum("bnij,nj->bni", world_r[:, up], rest_joints[level] - rest_joints[up])
    return world_r, world_p


@functools.lru_cache(maxsize=8)
def _tree_levels(parents: tuple[int, ...]) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """(joints, their parents) per depth of the kinematic tree ``parents`` (-1: the root), root excluded."""
    depth = [0] * len(parents)
    for j in range(1, len(parents)):
        if not 0 <= parents[j] < j:
            raise ValueError(f"parents[{j}] = {parents[j]}: a joint's parent must come before it")
        depth[j] = depth[parents[j]] + 1
    levels = [np.array([j for j in range(1, len(parents)) if depth[j] == k]) for k in range(1, max(depth, default=0) + 1)]
    return tuple((lv, np.array([parents[j] for j in lv])) for lv in levels)


def blend_skinning(vertices: np.ndarray, weights: np.ndarray, world_r: np.ndarray, world_p: np.ndarray,
                   rest_joints: np.ndarray) -> np.ndarray:
    """LBS: v' = sum_j w_j (R_j (v - J_j) + p_j).

    vertices (V, 3) or (B, V, 3), weights (V, J), world_r (B, J, 3, 3), world_p (B, J, 3),
    rest_joints (J, 3) -> (B, V, 3).
    """
    # per-joint affine part applied to rest coordinates: A_j v = R_j v + (p_j - R_j J_j)
    offset = world_p - np.einsum("bjik,jk->bji", world_r, rest_joints)
    bsz, nj = world_r.shape[:2]
    # the blends as matrix products (BLAS), about 3x faster than the equivalent einsums
    r_blend = (weights @ world_r.reshape(bsz, nj, 9)).reshape(bsz, -1, 3, 3)
    t_blend = weights @ offset
    v = np.broadcast_to(vertices, (bsz,) + vertices.shape[-2:])
    return (r_blend * v[:, :, None, :]).sum(-1) + t_blend


def forward(rig, params: HandParams) -> HandOutput:
    """Pose the rig (numpy). params: numpy HandParams with batch B. Returns HandOutput."""
    if params.is_torch:
        params = params.to_numpy()
    rots = local_rotations(params)
    world_r, world_p = forward_kinematics(rots, rig.joints)
    verts = blend_skinning(rig.vertices, rig.weights, world_r, world_p, rig.joints)
    tip_r = world_r[:, _TIP_PARENTS]
    tips = world_p[:, _TIP_PARENTS] + np.einsum("btik,tk->bti", tip_r, rig.tips - rig.joints[_TIP_PARENTS])
    s = params.scale[:, None, None]
    t = params.transl[:, None, :]
    joints = s * world_p + t
    keypoints = np.concatenate([joints, s * tips + t], 1)[:, _KEYPOINT_INDEX]
    transforms = np.zeros(world_r.shape[:2] + (4, 4))
    transforms[..., :3, :3] = world_r
    transforms[..., :3, 3] = joints
    transforms[..., 3, 3] = 1.0
    return HandOutput(s * verts + t, joints, keypoints, transforms, rig.faces)


# ---- torch -------------------------------------------------------------------------------


@functools.lru_cache(maxsize=32)
def _rig_tensors(rig, dtype: torch.dtype, device: str) -> dict[str, torch.Tensor]:
    conv = lambda a: torch.as_tensor(np.array(a), dtype=dtype, device=device)
    return {
        "joints": conv(rig.joints),
        "vertices": conv(rig.vertices),
        "weights": conv(rig.weights),
        "tips_local": conv(rig.tips - rig.joints[_TIP_PARENTS]),
        "faces": torch.as_tensor(np.array(rig.faces), dtype=torch.long, device=device),
    }


def forward_kinematics_torch(rotations: torch.Tensor, rest_joints: torch.Tensor, parents=PARENTS):
    """Torch twin of ``forward_kinematics``: (B, J, 3, 3), (J, 3) -> (B, J, 3, 3), (B, J, 3)."""
    nj = rotations.shape[1]
    rs = [rotations[:, 0]]
    ps = [rest_joints[0].expand(rotations.shape[0], 3)]
    for j in range(1, nj):
        p = parents[j]
        rs.append(rs[p] @ rotations[:, j])
        ps.append(ps[p] + rs[p] @ (rest_joints[j] - rest_joints[p]))
    return torch.stack(rs, 1), torch.stack(ps, 1)


def blend_skinning_torch(vertices, weights, world_r, world_p, rest_joints):
    """Torch twin of ``blend_skinning``: -> (B, V, 3)."""
    offset = world_p - torch.einsum("bjik,jk->bji", world_r, rest_joints)
    r_blend = torch.einsum("vj,bjik->bvik", weights, world_r)
    t_blend = torch.einsum("vj,bji->bvi", weights, offset)
    v = vertices.expand(world_r.shape[0], *vertices.shape[-2:])
    return torch.einsum("bvik,bvk->bvi", r_blend, v) + t_blend


def forward_torch(rig, params: HandParams, with_vertices: bool = True, vertex_stride: int = 1) -> HandOutput:
    """Pose the rig (torch, batched, differentiable). ``with_vertices=False`` skips skinning
    (vertices = None), which is all inverse kinematics needs; ``vertex_stride`` > 1 skins only
    every stride-th vertex (vertices (B, ceil(V / stride), 3), the same values as
    ``vertices[:, ::stride]`` of a full pass; the faces then do not index them)."""
    if not params.is_torch:
        params = params.to_torch()
    return forward_rotations_torch(rig, local_rotations_torch(params), params.transl, params.scale, with_vertices,
                                   vertex_stride)


def forward_rotations_torch(rig, rotations: torch.Tensor, transl: torch.Tensor, scale: torch.Tensor,
                            with_vertices: bool = True, vertex_stride: int = 1) -> HandOutput:
    """Pose the rig from local rotation matrices (B, 16, 3, 3), transl (B, 3), scale (B,);
    ``vertex_stride`` as in :func:`forward_torch`."""
    buf = _rig_tensors(rig, rotations.dtype, str(rotations.device))
    world_r, world_p = forward_kinematics_torch(rotations, buf["joints"])
    tip_r = world_r[:, _TIP_PARENTS]
    tips = world_p[:, _TIP_PARENTS] + torch.einsum("btik,tk->bti", tip_r, buf["tips_local"])
    s = scale[:, None, None]
    t = transl[:, None, :]
    joints = s * world_p + t
    keypoints = torch.cat([joints, s * tips + t], 1)[:, _KEYPOINT_INDEX]
    bottom = torch.zeros(*world_r.shape[:2], 1, 4, dtype=rotations.dtype, device=rotations.device)
    bottom[..., 0, 3] = 1.0
    transforms = torch.cat([torch.cat([world_r, joints[..., None]], -1), bottom], -2)
    verts = None
    if with_vertices:
        step = max(int(vertex_stride), 1)
        verts = s * blend_skinning_torch(buf["vertices"][::step], buf["weights"][::step], world_r, world_p, buf["joints"]) + t
    return HandOutput(verts, joints, keypoints, transforms, buf["faces"])
