"""Procedural watertight hand surface, skinning weights and contact anchors.

The rest surface is the boolean union (manifold3d) of a palm slab (convex hull of spheres of
half the palm thickness) and one capsule per finger segment, so it is closed (also at the wrist)
and a single volume. Skinning weights are rigid to the nearest segment except within a blend
band around each joint, where they fade linearly-smooth from parent to child along the child's
rest axis (a standard procedural tube-skinning scheme).
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.core.errors import MeshError
from photohoi_bench.hand.constants import BONE_END, FINGER_JOINTS, NUM_JOINTS, PARENTS, TIP_PARENT_JOINTS

# Sphere resolution of the capsules and the palm hull (segments around a great circle).
CAPSULE_SEGMENTS = 16
PALM_SEGMENTS = 16
# Half-width of the skinning blend band around a joint, as a fraction of the child's radius.
BLEND_HALF_WIDTH = 0.8
# Longest edge of the palm hull before the union (m).
PALM_EDGE_LENGTH = 0.011


def capsule_ends(joints: np.ndarray, tips: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(16, 3) far end of each segment's capsule axis: the child joint, or for a last segment
    the tip pulled back by the radius so that the capsule's surface ends at the fingertip."""
    ends = np.concatenate([joints, tips], 0)[list(BONE_END)].copy()
    for k, jid in enumerate(TIP_PARENT_JOINTS):
        d = tips[k] - joints[jid]
        ends[jid] = tips[k] - radii[jid] * d / np.linalg.norm(d)
    return ends


def _capsule(manifold3d, p0: np.ndarray, p1: np.ndarray, radius: float, segments: int):
    s0 = manifold3d.Manifold.sphere(radius, segments).translate(tuple(p0))
    s1 = manifold3d.Manifold.sphere(radius, segments).translate(tuple(p1))
    return manifold3d.Manifold.batch_hull([s0, s1])


def build_surface(
    joints: np.ndarray, tips: np.ndarray, radii: np.ndarray, palm_centres: np.ndarray, palm_radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """Union of palm hull and segment capsules.

    joints (16, 3), tips (5, 3), radii (16,), palm_centres (P, 3) -> vertices (V, 3), faces (F, 3)
    with outward (counter-clockwise) winding.
    """
    import manifold3d

    ends = capsule_ends(joints, tips, radii)
    palm = manifold3d.Manifold.batch_hull(
        [manifold3d.Manifold.sphere(palm_radius, PALM_SEGMENTS).translate(tuple(c)) for c in palm_centres]
    )
    # split the hull's long flat faces so the palm deforms smoothly next to the knuckles
    parts = [palm.refine_to_length(PALM_EDGE_LENGTH)]
    for jid in range(1, NUM_JOINTS):
        parts.append(_capsule(manifold3d, joints[jid], ends[jid], float(radii[jid]), CAPSULE_SEGMENTS))
    solid = manifold3d.Manifold.batch_boolean(parts, manifold3d.OpType.Add)
    mesh = solid.to_mesh()
    vertices = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    faces = np.asarray(mesh.tri_verts, dtype=np.int64)
    if len(faces) == 0:
        raise MeshError("hand surface: the boolean union produced an empty mesh")
    return vertices, faces


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from points (N, 3) to segment a-b, and the unclamped axial coordinate (m)."""
    d = b - a
    length = np.linalg.norm(d)
    u = d / length
    s = (points - a) @ u
    closest = a + np.clip(s, 0.0, length)[:, None] * u
    return np.linalg.norm(points - closest, axis=1), s


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def skinning_weights(
    vertices: np.ndarray,
    joints: np.ndarray,
    tips: np.ndarray,
    radii: np.ndarray,
    palm_centres: np.ndarray,
    palm_radius: float,
) -> np.ndarray:
    """(V, 16) LBS weights, rows sum to 1, at most two non-zero per vertex.

    Each vertex belongs to the segment whose surface is nearest (the palm is its sphere hull,
    approximated by the distance to the nearest of the palm's hull segments). Near a joint, a
    vertex blends with the adjacent segment across the joint, by a smoothstep of its axial
    coordinate along the child's rest axis over +-BLEND_HALF_WIDTH * child radius.
    """
    ends = capsule_ends(joints, tips, radii)
    n = len(vertices)
    surface_dist = np.full((n, NUM_JOINTS), np.inf)
    axial = np.zeros((n, NUM_JOINTS))
    # palm: distance to the polygon of hull centres, by the nearest of its pairwise segments
    palm_d = np.full(n, np.inf)
    for i in range(len(palm_centres)):
        for k in range(i + 1, len(palm_centres)):
            dist, _ = _segment_distance(vertices, palm_centres[i], palm_centres[k])
            palm_d = np.minimum(palm_d, dist)
    surface_dist[:, 0] = palm_d - palm_radius
    for jid in range(1, NUM_JOINTS):
        dist, s = _segment_distance(vertices, joints[jid], ends[jid])
        surface_dist[:, jid] = dist - radii[jid]
        axial[:, jid] = s
    owner = np.argmin(surface_dist, axis=1)

    weights = np.zeros((n, NUM_JOINTS))
    children = {j: [c for c in range(NUM_JOINTS) if PARENTS[c] == j] for j in range(NUM_JOINTS)}
    for v in range(n):
        j = owner[v]
        # the joint whose band this vertex may lie in: its own proximal joint, or a child's
        candidates = []
        if PARENTS[j] >= 0:
            candidates.append(j)
        candidates += children[j]
        best_child, best_gap = None, np.inf
        for c in candidates:
            half = BLEND_HALF_WIDTH * radii[c]
            if abs(axial[v, c]) < half and surface_dist[v, c] < best_gap:
                best_child, best_gap = c, surface_dist[v, c]
        if best_child is None or (best_child != j and best_gap > 0.5 * radii[best_child]):
            weights[v, j] = 1.0
            continue
        c = best_child
        half = BLEND_HALF_WIDTH * radii[c]
        w_child = float(_smoothstep(np.array((axial[v, c] + half) / (2.0 * half))))
        weights[v, c] += w_child
        weights[v, PARENTS[c]] += 1.0 - w_child
    return weights


def contact_anchors(vertices: np.ndarray, joints: np.ndarray, tips: np.ndarray) -> dict[str, np.ndarray]:
    """Vertex ids of contact anchors on the rest surface (palmar side, -y).

    ``<finger>_tip``: the vertex nearest the pad just below the fingertip; ``<finger><k>_pad``
    (k = 1..3): the most palmar vertex near the middle of each segment; ``palm_centre``: the most
    palmar vertex near the centre of the palm. Returns name -> (1,) int64 array.
    """
    ends = np.concatenate([joints, tips], 0)
    anchors: dict[str, np.ndarray] = {}

    def palmar_near(point: np.ndarray, radius: float) -> int:
        near = np.linalg.norm(vertices - point, axis=1) < radius
        if not np.any(near):
            return int(np.argmin(np.linalg.norm(vertices - point, axis=1)))
        ids = np.nonzero(near)[0]
        return int(ids[np.argmin(vertices[ids, 1])])

    tip_names = ("thumb", "index", "middle", "ring", "pinky")
    for k, name in enumerate(tip_names):
        last = TIP_PARENT_JOINTS[k]
        d = tips[k] - joints[last]
        d = d / np.linalg.norm(d)
        # fingertip pad: palmar side, ~4 mm short of the tip
        anchors[f"{name}_tip"] = np.array([palmar_near(tips[k] - 0.004 * d, 0.006)])
    for name, jids in FINGER_JOINTS.items():
        for k, jid in enumerate(jids, start=1):
            mid = 0.5 * (joints[jid] + ends[BONE_END[jid]])
            anchors[f"{name}{k}_pad"] = np.array([palmar_near(mid, 0.012)])
    # The palm is ~26 mm thick, so no vertex lies within 12 mm of a point on its mid-plane: search
    # a 12 mm cylinder through the palm (distance in x-z only) and take its most palmar vertex.
    palm_centre_xz = np.array([0.055, 0.004])
    in_cylinder = np.flatnonzero(np.linalg.norm(vertices[:, [0, 2]] - palm_centre_xz, axis=1) < 0.012)
    anchors["palm_centre"] = np.array([int(in_cylinder[np.argmin(vertices[in_cylinder, 1])])])
    return anchors
