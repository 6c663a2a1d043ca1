"""Grasp energies: typed pure torch functions, batched over B candidate grasps.

The grasp optimiser (:mod:`photohoi_bench.datagen.synthesis`) minimises, per candidate,

    E = w_dis E_dis + w_pen E_pen + w_cpen E_cpen + w_spen E_spen + w_joint E_joint + w_fc E_fc
        + w_table E_table + w_avoid E_avoid

with the terms below. The first five follow DexGraspNet (Wang et al., "DexGraspNet: A
Large-Scale Robotic Dexterous Grasp Dataset for General Objects Based on Simulation", ICRA 2023,
Sec. III-B: E = E_fc + w_dis E_dis + w_pen E_pen + w_spen E_spen + w_joints E_joints, with
w_dis = 100, w_pen = 100, w_spen = 10, w_joints = 1 in their units); the last two are the
tabletop and task-conditioning terms of this project. Lengths are metres.

- ``E_dis`` (:func:`contact_distance_energy`): the chosen contact anchors of the rig (fingertip
  pads, phalanx pads, palm centre; ``rig.anchors``) are pulled onto the surface of the
  *task-target parts*: per anchor ``|sdf(x)| + relu(d_part(x) - tol_part)``, where ``sdf`` is the
  object's signed distance grid and ``d_part`` the distance to the nearest sample point of the
  target parts (``tol_part`` = their sample spacing, so a point on the part surface costs 0).
  Mean over the candidate's active anchors. Weight ``w_dis = 300`` (3x DexGraspNet's: ours is a
  mean over anchors, theirs a sum over 4 contact points). Candidates placed across an antipodal
  pair (:mod:`~photohoi_bench.datagen.pairs`) replace the term of their thumb and index tips by the
  distance to the pair's points, which fixes where they touch instead of only that they touch.
- ``E_pen`` (:func:`penetration_energy`): sum over hand vertices of the depth inside the object,
  ``relu(-sdf(v))``. Weight ``w_pen = 100`` (DexGraspNet; theirs sums object points inside
  the hand, ours hand vertices inside the object, which the SDF grid gives directly).
- ``E_cpen`` (:func:`capsule_penetration_energy`): the simulator collides the rig's capsules,
  not its skinned surface, and the palm capsules stand out of the skin by several millimetres;
  so the capsules' depth inside the object, ``relu(r - sdf(axis point))`` at 5 points along each
  capsule axis, is penalised too. Weight ``w_cpen = 100`` (as ``w_pen``). The data engine
  measures it against the object's CoACD hulls (the simulator's own geometry, halfspace
  distance) rather than the mesh's SDF, whose cavities (cups, bowls) the hulls fill.
- ``E_spen`` (:func:`self_penetration_energy`): sum of capsule-pair penetration depths of the
  rig's self-collision capsules (``hand.self_penetration_torch``). Weight ``w_spen = 100``
  (10x DexGraspNet's: our capsules are thinner than their mesh spheres, so overlaps are smaller
  for the same interpenetration).
- ``E_joint`` (:func:`joint_limit_energy`): sum of the (linear) violations of the rig's
  (twist, spread, bend) limit boxes, radians. Weight ``w_joint = 1`` (DexGraspNet); the optimiser
  also projects the angles back into the box after every step, so it is 0 at the end.
- ``E_fc`` (:func:`force_closure_energy`): DexGraspNet's differentiable force-closure
  surrogate ``|| G c ||_2`` with unit contact forces along the inward surface normals: the
  residual wrench of equal normal forces at the active anchors, force part ``|| sum_i n_i ||``
  plus torque part ``|| sum_i (x_i - o) x n_i || / rho`` (o = object centre, rho = its bounding
  radius, which makes the torque part unitless). Normals are the SDF gradient at the anchors
  (central differences on the grid, differentiable, so the force part pulls contacts round to
  opposing sides). Weight ``w_fc = 5`` (DexGraspNet: 1; ours ramps in from 0 over the first half
  of the steps, and at 1 it did not overcome E_dis on our shapes).
- ``E_table`` (:func:`table_energy`): every object stands on its support (z = 0 in the canonical
  frame), so hand vertices below ``clearance`` (2 mm) are penalised, ``sum relu(clearance - z)``.
  Weight ``w_table = 100``. This is also what makes "place" grasps leave the bottom free.
- ``E_avoid`` (:func:`avoid_energy`): task conditioning by parts: hand vertices closer than
  ``margin`` (1 cm) to the sample points of the parts the action must leave free (the bottom for
  place, the opening for pour, the free part for hand-over, the working end for use; see
  :mod:`photohoi_bench.objects.affordance`) are pushed away, ``sum relu(margin - d)``. Weight
  ``w_avoid = 100``.

Every function returns a (B,) tensor and is differentiable w.r.t. its tensor inputs.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch

__all__ = [
    "EnergyWeights", "TERM_NAMES", "avoid_energy", "capsule_penetration_energy", "contact_distance_energy", "force_closure_energy",
    "joint_limit_energy", "nearest_distance", "penetration_energy", "self_penetration_energy",
    "table_energy", "total_energy",
]

TERM_NAMES = ("dis", "pen", "cpen", "spen", "joint", "fc", "table", "avoid")


@dataclass(frozen=True)
class EnergyWeights:
    """Weights of the energy terms (module docstring says where each value comes from)."""

    dis: float = 300.0
    pen: float = 100.0
    cpen: float = 100.0
    spen: float = 100.0
    joint: float = 1.0
    fc: float = 5.0
    table: float = 100.0
    avoid: float = 100.0

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def nearest_distance(points: torch.Tensor, targets: torch.Tensor, chunk: int = 4096) -> torch.Tensor:
    """Distance of each point to its nearest target point.

    points (B, N, 3), targets (T, 3) -> (B, N); T = 0 gives +inf. Differentiable w.r.t. points.
    """
    if targets.shape[0] == 0:
        return torch.full(points.shape[:2], float("inf"), dtype=points.dtype, device=points.device)
    b, n, _ = points.shape
    flat = points.reshape(-1, 3)
    out = [torch.cdist(flat[i:i + chunk], targets).min(dim=1).values for i in range(0, flat.shape[0], chunk)]
    return torch.cat(out).reshape(b, n)


def contact_distance_energy(sdf_at_anchors: torch.Tensor, part_distance: torch.Tensor, active: torch.Tensor,
                            part_tolerance: float, target_distance: torch.Tensor | None = None,
                            assigned: torch.Tensor | None = None) -> torch.Tensor:
    """E_dis: mean over active anchors of ``|sdf| + relu(d_part - tol)`` (m), or, for anchors with
    an assigned target point (an antipodal pair's, :mod:`~photohoi_bench.datagen.pairs`), of the
    distance to that point.

    sdf_at_anchors (B, A), part_distance (B, A), active (B, A) bool/0-1; target_distance (B, A)
    and assigned (B, A) bool, both or neither -> (B,).
    """
    per = sdf_at_anchors.abs() + torch.relu(part_distance - part_tolerance)
    if assigned is not None:
        per = torch.where(assigned, target_distance, per)
    w = active.to(per.dtype)
    return (per * w).sum(-1) / w.sum(-1).clamp_min(1.0)


def penetration_energy(sdf_at_vertices: torch.Tensor) -> torch.Tensor:
    """E_pen: summed depth (m) of the hand vertices inside the object. (B, V) -> (B,)."""
    return torch.relu(-sdf_at_vertices).sum(-1)


def capsule_penetration_energy(sdf_at_axis: torch.Tensor, radius: torch.Tensor) -> torch.Tensor:
    """E_cpen: summed depth (m) of the collision capsules inside the object.

    sdf_at_axis (B, N) object SDF at points along the capsule axes, radius (B, N) -> (B,).
    """
    return torch.relu(radius - sdf_at_axis).sum(-1)


def self_penetration_energy(pair_depths: torch.Tensor) -> torch.Tensor:
    """E_spen: summed capsule-pair penetration (m). (B, P) -> (B,)."""
    return pair_depths.sum(-1)


def joint_limit_energy(euler: torch.Tensor, limits: torch.Tensor) -> torch.Tensor:
    """E_joint: summed violation (rad) of the limit boxes. euler (B, 15, 3), limits (15, 3, 2) -> (B,)."""
    return (torch.relu(limits[..., 0] - euler) + torch.relu(euler - limits[..., 1])).sum(dim=(-1, -2))


def force_closure_energy(points: torch.Tensor, normals: torch.Tensor, active: torch.Tensor, centre: torch.Tensor,
                         radius: float) -> torch.Tensor:
    """E_fc: ``|| sum n_i || + || sum (x_i - o) x n_i || / rho`` over active anchors (unitless).

    points (B, A, 3) m, normals (B, A, 3) unit outward normals, active (B, A), centre (3,),
    radius rho (m) -> (B,). (The inward force direction is -n; the sign does not change the norm.)
    """
    w = active.to(points.dtype)[..., None]
    force = (normals * w).sum(1)
    torque = (torch.cross(points - centre, normals, dim=-1) * w).sum(1) / radius
    eps = 1e-12
    return ((force * force).sum(-1) + eps).sqrt() + ((torque * torque).sum(-1) + eps).sqrt()


def table_energy(z: torch.Tensor, clearance: float) -> torch.Tensor:
    """E_table: summed depth (m) of hand vertices below ``clearance``. z (B, V) -> (B,)."""
    return torch.relu(clearance - z).sum(-1)


def avoid_energy(distance_to_avoid: torch.Tensor, margin: float) -> torch.Tensor:
    """E_avoid: summed intrusion (m) of hand vertices into the ``margin`` band of parts to leave
    free. distance_to_avoid (B, V') (+inf where there is nothing to avoid) -> (B,)."""
    return torch.relu(margin - distance_to_avoid).sum(-1)


def total_energy(terms: dict[str, torch.Tensor], weights: EnergyWeights) -> torch.Tensor:
    """Weighted sum of the (B,) terms named in :data:`TERM_NAMES` (missing ones count 0) -> (B,)."""
    w = weights.to_dict()
    out = None
    for name in TERM_NAMES:
        if name in terms:
            part = w[name] * terms[name]
            out = part if out is None else out + part
    if out is None:
        raise ValueError("total_energy: no terms")
    return out
