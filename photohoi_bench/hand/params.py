"""Hand parameters with MANO's meaning, their conversions and the joint limits.

Naming: ``foo`` works on numpy arrays, ``foo_torch`` on torch tensors (differentiable).

- ``global_orient`` (B, 3): axis-angle of the wrist in the world.
- ``hand_pose`` (B, 45): axis-angle of joints 1..15 (MANO order), each the joint's rotation
  relative to its parent in the parent-aligned axes of the flat hand (identity rest frame per
  joint, as MANO with ``flat_hand_mean=True``): zeros = flat hand.
- ``transl`` (B, 3): world translation of the wrist joint (metres).
- ``scale`` (B,): hand size factor on top of the rig's own scale (1 = the rig as built).

Per-joint Euler angles (B, 15, 3) are (twist, spread, bend) in each joint's anatomical frame A
(``rig.frames``): ``R = A @ euler_to_matrix(angles, rig.euler_sequence) @ A.T``; the limits
(``rig.limits``) are boxes on those angles.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand.constants import NUM_JOINTS

NUM_POSE = 3 * (NUM_JOINTS - 1)
# axis-angle sign flip of a rotation reflected across x = 0: M R M has axis (x, -y, -z)
_MIRROR_AA = np.array([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class HandParams:
    """MANO-style parameters of B hands; fields are all numpy arrays or all torch tensors.

    global_orient (B, 3) axis-angle; hand_pose (B, 45) axis-angle of joints 1..15;
    transl (B, 3) metres; scale (B,) size factor.
    """

    global_orient: Any
    hand_pose: Any
    transl: Any
    scale: Any

    @property
    def batch_size(self) -> int:
        return int(self.hand_pose.shape[0])

    @property
    def is_torch(self) -> bool:
        return isinstance(self.hand_pose, torch.Tensor)

    def to_numpy(self) -> "HandParams":
        conv = lambda x: x.detach().cpu().numpy().astype(np.float64) if isinstance(x, torch.Tensor) else np.asarray(x, np.float64)
        return HandParams(*(conv(getattr(self, f)) for f in ("global_orient", "hand_pose", "transl", "scale")))

    def to_torch(self, dtype: torch.dtype = torch.float64, device: str | torch.device = "cpu") -> "HandParams":
        conv = lambda x: torch.as_tensor(x, dtype=dtype, device=device)
        return HandParams(*(conv(getattr(self, f)) for f in ("global_orient", "hand_pose", "transl", "scale")))

    def to_dict(self) -> dict:
        p = self.to_numpy()
        return {"global_orient": p.global_orient.tolist(), "hand_pose": p.hand_pose.tolist(),
                "transl": p.transl.tolist(), "scale": p.scale.tolist()}

    @staticmethod
    def from_dict(d: dict) -> "HandParams":
        try:
            return make_params(np.asarray(d["hand_pose"]), np.asarray(d["global_orient"]),
                               np.asarray(d["transl"]), np.asarray(d["scale"]))
        except KeyError as e:
            raise SchemaError(f"HandParams: missing field {e.args[0]!r}") from None


def make_params(hand_pose=None, global_orient=None, transl=None, scale=None, batch_size: int | None = None) -> HandParams:
    """Build validated params (numpy if hand_pose is numpy or None, torch if a tensor).

    Missing fields default to zeros (scale to ones); a 1-D input is treated as batch 1.
    """
    given = [x for x in (hand_pose, global_orient, transl, scale) if x is not None]
    use_torch = any(isinstance(x, torch.Tensor) for x in given)
    ref = next((x for x in given if isinstance(x, torch.Tensor)), None)
    if use_torch:
        dtype, device = ref.dtype, ref.device
        asarr = lambda x: torch.as_tensor(x, dtype=dtype, device=device)
        zeros = lambda *s: torch.zeros(*s, dtype=dtype, device=device)
        ones = lambda *s: torch.ones(*s, dtype=dtype, device=device)
    else:
        asarr = lambda x: np.asarray(x, dtype=np.float64)
        zeros, ones = (lambda *s: np.zeros(s)), (lambda *s: np.ones(s))

    def batched(x, width, name):
        x = asarr(x)
        if x.ndim == 1:
            x = x[None]
        if x.ndim != 2 or x.shape[1] != width:
            raise SchemaError(f"{name}: expected shape (B, {width}), got {tuple(x.shape)}")
        return x

    if batch_size is None:
        batch_size = 1
        for x, w in ((hand_pose, NUM_POSE), (global_orient, 3), (transl, 3)):
            if x is not None:
                batch_size = batched(x, w, "param").shape[0]
                break
        else:
            if scale is not None and np.ndim(scale) == 1:
                batch_size = len(scale)
    hp = batched(hand_pose, NUM_POSE, "hand_pose") if hand_pose is not None else zeros(batch_size, NUM_POSE)
    go = batched(global_orient, 3, "global_orient") if global_orient is not None else zeros(batch_size, 3)
    tr = batched(transl, 3, "transl") if transl is not None else zeros(batch_size, 3)
    if scale is None:
        sc = ones(batch_size)
    else:
        sc = asarr(scale)
        sc = sc.reshape(-1) if sc.ndim else sc.reshape(1)
        if sc.shape[0] == 1 and batch_size > 1:
            sc = sc.expand(batch_size) if use_torch else np.repeat(sc, batch_size)
    for name, x in (("hand_pose", hp), ("global_orient", go), ("transl", tr), ("scale", sc)):
        if x.shape[0] != batch_size:
            raise SchemaError(f"{name}: batch size {x.shape[0]} does not match {batch_size}")
    return HandParams(go, hp, tr, sc)


# ---- rotations per joint -----------------------------------------------------------------


def local_rotations(params: HandParams) -> np.ndarray:
    """(B, 16, 3, 3) joint rotations relative to the parent (row 0 = global orientation)."""
    aa = np.concatenate([params.global_orient[:, None], params.hand_pose.reshape(-1, NUM_JOINTS - 1, 3)], 1)
    return rot.axis_angle_to_matrix(aa)


def local_rotations_torch(params: HandParams) -> torch.Tensor:
    """(B, 16, 3, 3) joint rotations relative to the parent (row 0 = global orientation)."""
    aa = torch.cat([params.global_orient[:, None], params.hand_pose.reshape(-1, NUM_JOINTS - 1, 3)], 1)
    return rot.axis_angle_to_matrix_torch(aa)


def params_to_rot6d(params: HandParams) -> np.ndarray:
    """(B, 16, 6) rot6d (first two columns) of the global and the 15 joint rotations."""
    return rot.matrix_to_rot6d(local_rotations(params))


def params_to_rot6d_torch(params: HandParams) -> torch.Tensor:
    """(B, 16, 6) rot6d (first two columns) of the global and the 15 joint rotations."""
    return rot.matrix_to_rot6d_torch(local_rotations_torch(params))


def rot6d_to_params(rot6d: np.ndarray, transl=None, scale=None) -> HandParams:
    """(B, 16, 6) -> HandParams (axis-angle)."""
    rot6d = np.asarray(rot6d, dtype=np.float64)
    if rot6d.ndim != 3 or rot6d.shape[1:] != (NUM_JOINTS, 6):
        raise SchemaError(f"rot6d: expected shape (B, 16, 6), got {rot6d.shape}")
    aa = rot.matrix_to_axis_angle(rot.rot6d_to_matrix(rot6d))
    return make_params(aa[:, 1:].reshape(-1, NUM_POSE), aa[:, 0], transl, scale)


def rot6d_to_params_torch(rot6d: torch.Tensor, transl=None, scale=None) -> HandParams:
    """(B, 16, 6) -> HandParams (axis-angle), differentiable."""
    if rot6d.ndim != 3 or tuple(rot6d.shape[1:]) != (NUM_JOINTS, 6):
        raise SchemaError(f"rot6d: expected shape (B, 16, 6), got {tuple(rot6d.shape)}")
    aa = rot.matrix_to_axis_angle_torch(rot.rot6d_to_matrix_torch(rot6d))
    return make_params(aa[:, 1:].reshape(-1, NUM_POSE), aa[:, 0], transl, scale)


def hand_pose_to_euler(rig, hand_pose: np.ndarray) -> np.ndarray:
    """(B, 45) axis-angle -> (B, 15, 3) (twist, spread, bend) per joint 1..15, radians."""
    r = rot.axis_angle_to_matrix(np.asarray(hand_pose, np.float64).reshape(-1, NUM_JOINTS - 1, 3))
    a = rig.frames[1:]
    return rot.matrix_to_euler(np.swapaxes(a, -1, -2) @ r @ a, rig.euler_sequence)


def euler_to_local_rotations(rig, euler: np.ndarray) -> np.ndarray:
    """(B, 15, 3) (twist, spread, bend) -> (B, 15, 3, 3) joint rotations relative to the parent."""
    euler = np.asarray(euler, np.float64)
    if euler.ndim != 3 or euler.shape[1:] != (NUM_JOINTS - 1, 3):
        raise SchemaError(f"euler: expected shape (B, 15, 3), got {euler.shape}")
    a = rig.frames[1:]
    return a @ rot.euler_to_matrix(euler, rig.euler_sequence) @ np.swapaxes(a, -1, -2)


def euler_to_hand_pose(rig, euler: np.ndarray) -> np.ndarray:
    """(B, 15, 3) (twist, spread, bend) -> (B, 45) axis-angle."""
    return rot.matrix_to_axis_angle(euler_to_local_rotations(rig, euler)).reshape(-1, NUM_POSE)


@functools.lru_cache(maxsize=32)
def _frames_torch(rig, dtype: torch.dtype, device: str) -> torch.Tensor:
    return torch.as_tensor(np.array(rig.frames[1:]), dtype=dtype, device=device)


@functools.lru_cache(maxsize=32)
def _limits_torch(rig, dtype: torch.dtype, device: str) -> torch.Tensor:
    return torch.as_tensor(np.array(rig.limits[1:]), dtype=dtype, device=device)


def hand_pose_to_euler_torch(rig, hand_pose: torch.Tensor) -> torch.Tensor:
    """(B, 45) -> (B, 15, 3), differentiable."""
    a = _frames_torch(rig, hand_pose.dtype, str(hand_pose.device))
    r = rot.axis_angle_to_matrix_torch(hand_pose.reshape(-1, NUM_JOINTS - 1, 3))
    return rot.matrix_to_euler_torch(a.transpose(-1, -2) @ r @ a, rig.euler_sequence)


def euler_to_local_rotations_torch(rig, euler: torch.Tensor) -> torch.Tensor:
    """(B, 15, 3) -> (B, 15, 3, 3) joint rotations relative to the parent, differentiable (the
    matrices :func:`euler_to_hand_pose_torch` converts to axis-angle; posing from them directly
    skips that round trip)."""
    a = _frames_torch(rig, euler.dtype, str(euler.device))
    return a @ rot.euler_to_matrix_torch(euler, rig.euler_sequence) @ a.transpose(-1, -2)


def euler_to_hand_pose_torch(rig, euler: torch.Tensor) -> torch.Tensor:
    """(B, 15, 3) -> (B, 45), differentiable."""
    return rot.matrix_to_axis_angle_torch(euler_to_local_rotations_torch(rig, euler)).reshape(-1, NUM_POSE)


# ---- limits ------------------------------------------------------------------------------


def clamp(rig, params: HandParams) -> HandParams:
    """Project every joint's (twist, spread, bend) into the rig's limits (numpy or torch)."""
    if params.is_torch:
        lim = _limits_torch(rig, params.hand_pose.dtype, str(params.hand_pose.device))
        e = hand_pose_to_euler_torch(rig, params.hand_pose)
        e = torch.maximum(torch.minimum(e, lim[..., 1]), lim[..., 0])
        hp = euler_to_hand_pose_torch(rig, e)
    else:
        e = np.clip(hand_pose_to_euler(rig, params.hand_pose), rig.limits[1:, :, 0], rig.limits[1:, :, 1])
        hp = euler_to_hand_pose(rig, e)
    return HandParams(params.global_orient, hp, params.transl, params.scale)


def limit_violation(rig, hand_pose: np.ndarray) -> np.ndarray:
    """(B, 45) -> (B, 15, 3) radians outside the limits (0 inside)."""
    e = hand_pose_to_euler(rig, hand_pose)
    lo, hi = rig.limits[1:, :, 0], rig.limits[1:, :, 1]
    return np.maximum(lo - e, 0.0) + np.maximum(e - hi, 0.0)


def limit_penalty_torch(rig, hand_pose: torch.Tensor) -> torch.Tensor:
    """(B, 45) -> (B,) sum of squared violations (rad^2) of the joint limits; differentiable."""
    lim = _limits_torch(rig, hand_pose.dtype, str(hand_pose.device))
    e = hand_pose_to_euler_torch(rig, hand_pose)
    over = torch.relu(lim[..., 0] - e) + torch.relu(e - lim[..., 1])
    return (over * over).sum(dim=(-1, -2))


def limit_penalty(rig, hand_pose: np.ndarray) -> np.ndarray:
    """(B, 45) -> (B,) numpy twin of ``limit_penalty_torch``."""
    v = limit_violation(rig, hand_pose)
    return (v * v).sum(axis=(-1, -2))


def sample_pose_within_limits(rig, rng: np.random.Generator, batch_size: int = 1, margin: float = 0.0) -> np.ndarray:
    """(B, 45) hand poses with Euler angles uniform inside the limits shrunk by ``margin`` (rad)."""
    mid = rig.limits[1:].mean(-1)
    lo = np.minimum(rig.limits[1:, :, 0] + margin, mid)
    hi = np.maximum(rig.limits[1:, :, 1] - margin, mid)
    e = rng.uniform(lo, hi, size=(batch_size, NUM_JOINTS - 1, 3))
    return euler_to_hand_pose(rig, e)


def mirror_params(params: HandParams) -> HandParams:
    """Params of the mirror-image hand (right <-> left) across the x = 0 plane."""
    if params.is_torch:
        m = torch.as_tensor(_MIRROR_AA, dtype=params.hand_pose.dtype, device=params.hand_pose.device)
        tm = torch.as_tensor([-1.0, 1.0, 1.0], dtype=m.dtype, device=m.device)
        hp = (params.hand_pose.reshape(-1, NUM_JOINTS - 1, 3) * m).reshape(-1, NUM_POSE)
    else:
        m, tm = _MIRROR_AA, np.array([-1.0, 1.0, 1.0])
        hp = (params.hand_pose.reshape(-1, NUM_JOINTS - 1, 3) * m).reshape(-1, NUM_POSE)
    return HandParams(params.global_orient * m, hp, params.transl * tm, params.scale)
