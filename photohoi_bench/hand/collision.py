"""Self-collision of the hand: one capsule per phalanx plus palm capsules.

Pairs on the same segment or on parent/child segments (``rig.ignore_pairs``) are never tested:
they always touch at the shared joint. Penetration depth of a pair is
``max(0, r_a + r_b - dist(segment_a, segment_b))`` (metres).
"""

from __future__ import annotations

import functools

import numpy as np
import torch

from photohoi_bench.hand.kinematics import forward, forward_torch
from photohoi_bench.hand.params import HandParams


@functools.lru_cache(maxsize=16)
def collision_pairs(rig) -> np.ndarray:
    """(P, 2) capsule index pairs that are tested (all pairs minus ``rig.ignore_pairs``)."""
    n = len(rig.capsules)
    ignore = set(rig.ignore_pairs)
    pairs = [(i, k) for i in range(n) for k in range(i + 1, n) if (i, k) not in ignore]
    out = np.array(pairs, dtype=np.int64)
    out.setflags(write=False)
    return out


def _capsule_arrays(rig):
    joint = np.array([c.joint for c in rig.capsules])
    start = np.stack([c.start for c in rig.capsules])
    end = np.stack([c.end for c in rig.capsules])
    radius = np.array([c.radius for c in rig.capsules])
    return joint, start, end, radius


def segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distance between segments p1-q1 and p2-q2, all (..., 3) -> (...,).

    Closest points by clamped parameters (Ericson, Real-Time Collision Detection, 2005, 5.1.9);
    segments must have non-zero length.
    """
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.sum(d1 * d1, -1)
    e = np.sum(d2 * d2, -1)
    f = np.sum(d2 * r, -1)
    c = np.sum(d1 * r, -1)
    b = np.sum(d1 * d2, -1)
    denom = a * e - b * b
    parallel = denom < 1e-12 * a * e
    s = np.where(parallel, 0.0, np.clip((b * f - c * e) / np.where(parallel, 1.0, denom), 0.0, 1.0))
    t = (b * s + f) / e
    s = np.where(t < 0.0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    diff = (p1 + s[..., None] * d1) - (p2 + t[..., None] * d2)
    return np.linalg.norm(diff, axis=-1)


def segment_distance_torch(p1, q1, p2, q2, eps: float = 1e-12) -> torch.Tensor:
    """Torch twin of ``segment_distance`` (differentiable; eps keeps the norm's gradient finite)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = (d1 * d1).sum(-1)
    e = (d2 * d2).sum(-1)
    f = (d2 * r).sum(-1)
    c = (d1 * r).sum(-1)
    b = (d1 * d2).sum(-1)
    denom = a * e - b * b
    parallel = denom < 1e-12 * a * e
    s = torch.where(parallel, torch.zeros_like(a), ((b * f - c * e) / torch.where(parallel, torch.ones_like(denom), denom)).clamp(0.0, 1.0))
    t = (b * s + f) / e
    s = torch.where(t < 0.0, (-c / a).clamp(0.0, 1.0), torch.where(t > 1.0, ((b - c) / a).clamp(0.0, 1.0), s))
    t = t.clamp(0.0, 1.0)
    diff = (p1 + s[..., None] * d1) - (p2 + t[..., None] * d2)
    return ((diff * diff).sum(-1) + eps).sqrt()


def posed_capsules(rig, params: HandParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World capsules: start (B, C, 3), end (B, C, 3), radius (B, C) (scaled by params.scale)."""
    out = forward(rig, params)
    joint, start, end, radius = _capsule_arrays(rig)
    rot = out.joint_transforms[:, joint, :3, :3]
    origin = out.joints[:, joint]
    s = params.to_numpy().scale[:, None, None]
    rest = rig.joints[joint]
    ps = origin + s * np.einsum("bcik,ck->bci", rot, start - rest)
    pe = origin + s * np.einsum("bcik,ck->bci", rot, end - rest)
    return ps, pe, radius[None] * s[..., 0]


def self_penetration(rig, params: HandParams) -> np.ndarray:
    """(B, P) penetration depth (m) of every tested capsule pair (``collision_pairs(rig)``)."""
    ps, pe, rad = posed_capsules(rig, params)
    pairs = collision_pairs(rig)
    i, k = pairs[:, 0], pairs[:, 1]
    dist = segment_distance(ps[:, i], pe[:, i], ps[:, k], pe[:, k])
    return np.maximum(rad[:, i] + rad[:, k] - dist, 0.0)


@functools.lru_cache(maxsize=16)
def _capsule_tensors(rig, dtype: torch.dtype, device: str):
    joint, start, end, radius = _capsule_arrays(rig)
    conv = lambda a: torch.as_tensor(a, dtype=dtype, device=device)
    pairs = torch.as_tensor(np.array(collision_pairs(rig)), device=device)
    return torch.as_tensor(joint, device=device), conv(start), conv(end), conv(radius), conv(rig.joints[joint]), pairs


def self_penetration_torch(rig, params: HandParams) -> torch.Tensor:
    """(B, P) differentiable penetration depth (m) of the tested capsule pairs."""
    if not params.is_torch:
        params = params.to_torch()
    ref = params.hand_pose
    joint, start, end, radius, rest, pairs = _capsule_tensors(rig, ref.dtype, str(ref.device))
    out = forward_torch(rig, params, with_vertices=False)
    rot = out.joint_transforms[:, joint, :3, :3]
    origin = out.joints[:, joint]
    s = params.scale[:, None, None]
    ps = origin + s * torch.einsum("bcik,ck->bci", rot, start - rest)
    pe = origin + s * torch.einsum("bcik,ck->bci", rot, end - rest)
    rad = radius[None] * s[..., 0]
    i, k = pairs[:, 0], pairs[:, 1]
    dist = segment_distance_torch(ps[:, i], pe[:, i], ps[:, k], pe[:, k])
    return torch.relu(rad[:, i] + rad[:, k] - dist)


#: points per capsule axis of :func:`capsule_points_torch`
AXIS_SAMPLES = 5


def capsule_points_torch(rig, out, scale: torch.Tensor, samples: int = AXIS_SAMPLES) -> tuple[torch.Tensor, torch.Tensor]:
    """Points along the axes of the rig's collision capsules (the geometry the simulator
    collides) and their radii: (B, C * samples, 3), (B, C * samples)."""
    joint, start, end, radius, rest, _ = _capsule_tensors(rig, out.joints.dtype, str(out.joints.device))
    rot_ = out.joint_transforms[:, joint, :3, :3]
    origin = out.joints[:, joint]
    s = scale[:, None, None]
    ps = origin + s * torch.einsum("bcik,ck->bci", rot_, start - rest)
    pe = origin + s * torch.einsum("bcik,ck->bci", rot_, end - rest)
    t = torch.linspace(0.0, 1.0, samples, dtype=ps.dtype)
    pts = ps[:, :, None] + (pe - ps)[:, :, None] * t[None, None, :, None]
    rad = (radius[None, :, None] * s).expand(-1, -1, samples)
    b = pts.shape[0]
    return pts.reshape(b, -1, 3), rad.reshape(b, -1)
