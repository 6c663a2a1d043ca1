"""Differentiable contact / penetration optimisation of the rig against convex hulls (torch).

Used by ``graspd-ref`` (the whole method: Grasp'D's differentiable contact-rich optimisation of
the articulation and the wrist, no learned prior) and by ``openhoi-ref`` (a short physical
refinement of a sampled grasp). Batched over B candidates, world frame, SI units; the object is
its convex hulls (the cached CoACD pieces the methods see), the support is a halfspace.

Energy per candidate (weights :class:`RefineWeights`):

- ``contact``: mean over the rig's 21 contact anchors (fingertips, phalanx pads, palm centre) of
  the unsigned distance to the hull union, ``|sdf|`` (halfspace distance: exact inside, a lower
  bound outside near edges): every anchor is pulled onto the surface, Grasp'D's "contact-rich"
  objective (many contacts rather than a few fingertips);
- ``pen``: depth of the collision capsules in the object, ``sum relu(r - sdf(axis point))``;
- ``table``: depth of the capsules below the support top, ``sum relu(top + r - z)``;
- ``spen``: the rig's capsule self-penetration (``hand.self_penetration_torch``), summed;
- ``joint``: linear violation of the (twist, spread, bend) limit boxes; the angles are also
  projected into the boxes after every step.

Adam on (Euler angles, a wrist rotation increment (axis-angle), wrist position). The hulls'
signed distance (halfspace distance of ``hand.grasping.hull_sdf``) is tabulated once per object on
a grid (:class:`HullField`, ``FIELD_PITCH_M``) in the object's frame and interpolated trilinearly
(differentiable); outside the grid the distance to the grid is added. Evaluating every hull's
planes at every step was 40x slower.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import numpy as np
import torch

from photohoi_bench.hand.collision import capsule_points_torch
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import euler_to_hand_pose_torch, forward_torch, make_params, self_penetration_torch

__all__ = ["FIELD_PITCH_M", "HullField", "RefineResult", "RefineWeights", "hull_field", "object_field", "refine_grasps"]

FIELD_PITCH_M = 0.005
FIELD_MARGIN_M = 0.04
FIELD_MAX_CELLS = 64


@dataclass(frozen=True)
class RefineWeights:
    """Energy weights (module docstring) and the optimiser's settings."""

    contact: float = 400.0  # 100 left the anchors 18 mm off on average, 400: 13 mm (4 protocol scenes, energy only)
    pen: float = 300.0
    table: float = 300.0
    spen: float = 30.0
    joint: float = 1.0
    lr_euler: float = 0.03
    lr_rot: float = 0.02
    lr_pos: float = 0.002

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class RefineResult:
    """Optimised candidates: euler (B, 15, 3) rad, wrist_rotation (B, 3, 3), wrist_position (B, 3) m,
    energy (B,) final total, terms name -> (B,) final values."""

    euler: np.ndarray
    wrist_rotation: np.ndarray
    wrist_position: np.ndarray
    energy: np.ndarray
    terms: dict


@dataclass(frozen=True)
class HullField:
    """The hulls' signed distance tabulated on a grid in the object's frame.

    values (D, H, W) float64 metres indexed [z, y, x]; lo (3,) and hi (3,) the grid's corners (m);
    rotation (3, 3) / position (3,): the object's pose (object -> world).
    """

    values: torch.Tensor
    lo: np.ndarray
    hi: np.ndarray
    rotation: np.ndarray
    position: np.ndarray

    def at_pose(self, rotation: np.ndarray, position: np.ndarray) -> "HullField":
        return HullField(self.values, self.lo, self.hi, np.array(rotation, np.float64), np.array(position, np.float64))

    def __call__(self, points: torch.Tensor) -> torch.Tensor:
        """(..., 3) world points -> (...,) signed distance (differentiable)."""
        r = torch.as_tensor(self.rotation, dtype=points.dtype)
        local = (points - torch.as_tensor(self.position, dtype=points.dtype)) @ r
        lo = torch.as_tensor(self.lo, dtype=points.dtype)
        hi = torch.as_tensor(self.hi, dtype=points.dtype)
        inside = torch.minimum(torch.maximum(local, lo), hi)
        outside = (local - inside).norm(dim=-1)
        g = (2.0 * (inside - lo) / (hi - lo) - 1.0).reshape(1, 1, 1, -1, 3)
        v = torch.nn.functional.grid_sample(self.values[None, None].to(points.dtype), g, mode="bilinear",
                                            padding_mode="border", align_corners=True)
        return v.reshape(points.shape[:-1]) + outside


def hull_field(hull_vertices: list[np.ndarray], hull_faces, pitch: float = FIELD_PITCH_M) -> HullField:
    """The :class:`HullField` of hulls given in the object's own frame (identity pose)."""
    from photohoi_bench.hand.grasping import hull_bounds, hull_planes, hull_sdf

    allv = np.vstack(hull_vertices)
    lo, hi = allv.min(0) - FIELD_MARGIN_M, allv.max(0) + FIELD_MARGIN_M
    n = np.clip(np.ceil((hi - lo) / pitch).astype(int) + 1, 8, FIELD_MAX_CELLS)
    axes = [np.linspace(lo[i], hi[i], n[i]) for i in range(3)]
    zz, yy, xx = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    pts = np.stack([xx, yy, zz], -1).reshape(-1, 3)
    planes = hull_planes(hull_vertices, hull_faces)
    bounds = hull_bounds(planes, [np.asarray(v).mean(axis=0) for v in hull_vertices])  # exact, only faster
    vals = hull_sdf(pts, planes, bounds).reshape(n[2], n[1], n[0])
    return HullField(torch.as_tensor(vals, dtype=torch.float64), lo, hi, np.eye(3), np.zeros(3))


def _anchor_buffers(rig) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Rest positions (A, 3), skinning weights (A, 16) of the contact anchors; rest joints (16, 3)."""
    ids = np.array([int(v[0]) for v in rig.anchors.values()])
    conv = lambda a: torch.as_tensor(np.array(a), dtype=torch.float64)
    return conv(rig.vertices[ids]), conv(rig.weights[ids]), conv(rig.joints)


def _skin_anchors(buffers, out) -> torch.Tensor:
    """(B, A, 3) posed anchors: linear blend skinning of the anchor vertices only (the full skin,
    1,483 vertices, is what made a step slow)."""
    verts, weights, rest = buffers
    world_r = out.joint_transforms[:, :, :3, :3]
    local = verts[None, :, None, :] - rest[None, None]  # (1, A, J, 3)
    posed = torch.einsum("bjik,bajk->baji", world_r, local.expand(world_r.shape[0], -1, -1, -1)) + out.joints[:, None]
    return (weights[None, :, :, None] * posed).sum(2)


def _energy(rig, euler, aa, r_init, pos, field: HullField, top, w: RefineWeights, lim, buffers):
    r = r_init @ rot.axis_angle_to_matrix_torch(aa)
    params = make_params(euler_to_hand_pose_torch(rig, euler), rot.matrix_to_axis_angle_torch(r), pos)
    out = forward_torch(rig, params, with_vertices=False)
    anchors = _skin_anchors(buffers, out)
    caps, radius = capsule_points_torch(rig, out, params.scale)
    d_anchor = field(anchors)
    d_caps = field(caps)
    terms = {
        "contact": d_anchor.abs().mean(1),
        "pen": torch.relu(radius - d_caps).sum(1),
        "table": torch.relu(top + radius - caps[..., 2]).sum(1),
        "spen": self_penetration_torch(rig, params).sum(1),
        "joint": (torch.relu(lim[None, ..., 0] - euler) + torch.relu(euler - lim[None, ..., 1])).sum((1, 2)),
    }
    total = sum(getattr(w, k) * v for k, v in terms.items())
    return total, terms, r


def refine_grasps(rig, euler: np.ndarray, wrist_rotation: np.ndarray, wrist_position: np.ndarray,
                  field: HullField, support_top: float, *, steps: int,
                  weights: RefineWeights | None = None) -> RefineResult:
    """Minimise the module's energy from B initial grasps (euler (B, 15, 3), rotations (B, 3, 3),
    positions (B, 3)) against the object's ``field`` (posed) and the support top for ``steps``
    Adam steps; deterministic (no randomness)."""
    weights = weights or RefineWeights()
    buffers = _anchor_buffers(rig)
    lim = torch.as_tensor(np.array(rig.limits[1:]), dtype=torch.float64)
    e = torch.tensor(np.asarray(euler, np.float64), requires_grad=True)
    aa = torch.zeros(len(e), 3, dtype=torch.float64, requires_grad=True)
    r0 = torch.as_tensor(np.asarray(wrist_rotation, np.float64))
    p = torch.tensor(np.asarray(wrist_position, np.float64), requires_grad=True)
    opt = torch.optim.Adam([{"params": [e], "lr": weights.lr_euler}, {"params": [aa], "lr": weights.lr_rot},
                            {"params": [p], "lr": weights.lr_pos}])
    for _ in range(steps):
        opt.zero_grad()
        total, _, _ = _energy(rig, e, aa, r0, p, field, support_top, weights, lim, buffers)
        total.sum().backward()
        opt.step()
        with torch.no_grad():
            e.copy_(torch.maximum(torch.minimum(e, lim[None, ..., 1]), lim[None, ..., 0]))
    with torch.no_grad():
        total, terms, r = _energy(rig, e, aa, r0, p, field, support_top, weights, lim, buffers)
    return RefineResult(euler=e.detach().numpy().copy(), wrist_rotation=r.numpy().copy(),
                        wrist_position=p.detach().numpy().copy(), energy=total.numpy().copy(),
                        terms={k: v.numpy().copy() for k, v in terms.items()})


@functools.lru_cache(maxsize=64)
def _object_field(object_id: str, params_key: tuple, scale: float) -> HullField:
    from photohoi_bench.methods.motion import canonical_hulls

    verts, faces = canonical_hulls(object_id, params_key)
    return hull_field([v * scale for v in verts], faces)


def object_field(obj, rotation: np.ndarray, position: np.ndarray) -> HullField:
    """The :class:`HullField` of a scene object's hulls (its scale) at the given pose (cached per object)."""
    return _object_field(obj.object_id, tuple(sorted((obj.params or {}).items())), float(obj.pose.scale)).at_pose(rotation, position)
