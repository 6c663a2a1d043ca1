"""Pure-geometry power grasps of the rig against an object's convex hulls (no physics).

Shared by the judge's scripted controls (:mod:`photohoi_bench.sim.controls`) and the harness's
reference method ``heuristic-grasp-v1`` (:mod:`photohoi_bench.methods.heuristic`), which may not
import ``sim/``. Everything here works on arrays: the object is given as convex hulls in the world
frame (vertices (n_i, 3), faces (m_i, 3)), the hand is the rig's collision capsules.

The grasp (GraspIt-style "auto-grasp"):

- :func:`approach_axis`: horizontal, along the object's thinner horizontal axis, from the goal's
  side (so that carrying moves the hand away from where the object stood);
- :func:`grasp_frame`: palm (-y) facing along the approach axis, fingers horizontal, thumb up;
- :func:`place_power_grasp`: the wrist so that the palm is ``PALM_GAP`` off the object's near face,
  the object's centre ``GRASP_BEHIND_MCP`` behind the MCP line, the fingers' band centred on the
  object's mid-height and the lowest capsule ``TABLE_CLEARANCE`` above the support;
- :func:`close_fingers`: every finger (and the thumb) bends joint by joint, proximal first,
  until its capsules touch the hulls (signed distance to the halfspaces of the hull union).

Timing helpers: :func:`min_jerk` time scaling, :func:`bezier` cubic curves and
:func:`carry_duration` (a min-jerk traversal timed for a peak acceleration). SI units.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand.constants import FINGER_JOINTS, NUM_JOINTS
from photohoi_bench.hand.kinematics import forward_kinematics
from photohoi_bench.hand.params import euler_to_hand_pose, local_rotations, make_params

__all__ = [
    "APPROACH_DISTANCE", "CAPSULE_SAMPLES", "GRASP_BEHIND_MCP", "MAX_GRASP_DEPTH", "MIN_GRASP_X", "PALM_GAP",
    "SCAN_STEPS", "TABLE_CLEARANCE", "approach_axis", "bezier", "carry_duration", "close_fingers", "grasp_frame",
    "HullBounds", "hull_bounds", "hull_planes", "hull_sdf", "min_jerk", "place_power_grasp", "place_wrist", "posed_capsules",
]

# Geometry of the grasp (m, rad).
APPROACH_DISTANCE = 0.10  # pre-grasp stand-off along the approach axis
PALM_GAP = 0.001  # palm surface to the object's near face
GRASP_BEHIND_MCP = 0.025  # the object's centre sits this far behind the MCP line (towards the wrist)
MIN_GRASP_X = 0.035  # the object's centre along the fingers is never closer to the wrist
TABLE_CLEARANCE = 0.006  # lowest hand capsule above the table top
MAX_GRASP_DEPTH = 0.075  # thicker objects (along the approach axis) cannot be wrapped
SCAN_STEPS = 121  # closure candidates per joint
CAPSULE_SAMPLES = 7  # points per capsule axis in the distance test
# Bend limits used by the closure (within the rig's limits: MCP 90, PIP 100, DIP 90 deg).
_BEND_MAX = {0: np.deg2rad(90.0), 1: np.deg2rad(100.0), 2: np.deg2rad(90.0)}
_THUMB_BEND_MAX = (np.deg2rad(40.0), np.deg2rad(80.0), np.deg2rad(80.0))
_MCP_JOINTS = (1, 4, 7, 10)  # index, middle, ring, pinky MCP (MANO order)


# ---- timing ----------------------------------------------------------------------------------


def min_jerk(s: np.ndarray) -> np.ndarray:
    """Min-jerk time scaling 10 s^3 - 15 s^4 + 6 s^5 on [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


def bezier(p0, p1, p2, p3, s: np.ndarray) -> np.ndarray:
    """Cubic Bezier (3,) control points at parameters s (n,) -> (n, 3)."""
    s = np.asarray(s)[:, None]
    return (1 - s) ** 3 * p0 + 3 * (1 - s) ** 2 * s * p1 + 3 * (1 - s) * s * s * p2 + s**3 * p3


def carry_duration(controls: tuple, peak_acceleration: float, samples: int = 2001) -> float:
    """Duration (s) of a min-jerk traversal of the Bezier ``controls`` whose peak acceleration
    magnitude is ``peak_acceleration`` (m/s^2): acceleration scales as 1 / duration^2."""
    tau = np.linspace(0.0, 1.0, samples)
    p = bezier(*controls, min_jerk(tau))
    h = tau[1] - tau[0]
    acc = (p[2:] - 2 * p[1:-1] + p[:-2]) / h**2
    peak_unit = float(np.linalg.norm(acc, axis=1).max())
    return max(np.sqrt(peak_unit / peak_acceleration), 0.2)


# ---- distances -------------------------------------------------------------------------------


def hull_planes(hull_vertices: Sequence[np.ndarray], hull_faces: Sequence[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Halfspaces (normals (K, 3), offsets (K,)) of each convex hull (vertices (n, 3), faces (m, 3))."""
    import trimesh

    from photohoi_bench.geometry.convex import hull_halfspaces

    return [hull_halfspaces(trimesh.Trimesh(v, f, process=False)) for v, f in zip(hull_vertices, hull_faces)]


@dataclass(frozen=True)
class HullBounds:
    """Per hull of a halfspace list, a lower bound of its halfspace distance far from it:
    ``h(p) = max_k n_k . p - o_k >= kappa |p - c| - r`` with any centre ``c``,
    ``r = max_k o_k - n_k . c`` and ``kappa = min over unit u of max_k n_k . u`` (the distance
    from the origin to the boundary of the normals' convex hull; 0 where that is degenerate,
    which disables the bound). centres (H, 3), radii (H,), kappa (H,)."""

    centres: np.ndarray
    radii: np.ndarray
    kappa: np.ndarray


def hull_bounds(planes: Sequence[tuple[np.ndarray, np.ndarray]], centres: Sequence[np.ndarray | None]) -> HullBounds:
    """The :class:`HullBounds` of ``planes``, each about its given centre (None: unbounded,
    e.g. a support slab)."""
    from scipy.spatial import ConvexHull, QhullError

    cs, rs, ks = [], [], []
    for (n, off), c in zip(planes, centres):
        n = np.asarray(n, dtype=np.float64)
        kappa, radius, centre = 0.0, np.inf, np.zeros(3)
        if c is not None and len(n) >= 4:
            centre = np.asarray(c, dtype=np.float64)
            radius = float((np.asarray(off) - n @ centre).max())
            try:
                kappa = float(max(-ConvexHull(n).equations[:, 3].max(), 0.0))
            except QhullError:  # normals on a plane: no bound
                kappa = 0.0
        cs.append(centre)
        rs.append(radius)
        ks.append(kappa)
    return HullBounds(np.array(cs).reshape(-1, 3), np.array(rs), np.array(ks))


def hull_sdf(points: np.ndarray, planes: list[tuple[np.ndarray, np.ndarray]], bounds: HullBounds | None = None
             ) -> np.ndarray:
    """Signed distance (N,) of points (N, 3) to a union of convex hulls given as halfspaces
    (normals (K, 3), offsets (K,)): exact inside, a lower bound outside near edges and corners
    (max of the face-plane distances), which only makes the closure stop a little early there.

    With ``bounds`` (:func:`hull_bounds`) a hull is skipped at the points where its lower bound
    already exceeds the smallest distance found so far: the same values, at a fraction of the
    cost when most hulls are far from most points."""
    # points as (3, N) so that each hull's (K, N) plane distances reduce along contiguous
    # memory: about 2x faster than (N, K) blocks, and than one product over all hulls at once
    # (a (N, sum K) buffer spills the cache)
    pts = np.asarray(points, dtype=np.float64)
    pts_t = np.ascontiguousarray(pts.T)
    d = np.full(pts_t.shape[1], np.inf)
    for i in range(0, len(pts), _SDF_CHUNK):  # blocks of points bound the (planes, points) buffers
        block = slice(i, i + _SDF_CHUNK)
        if bounds is None:
            for n, off in planes:
                np.minimum(d[block], (n @ pts_t[:, block] - off[:, None]).max(axis=0), out=d[block])
        else:
            d[block] = _bounded_sdf(pts[block], pts_t[:, block], planes, bounds)
    return d


#: points per block of :func:`hull_sdf` (a hull of 1,000 planes on 100k points is 0.8 GB at once)
_SDF_CHUNK = 16384


def _bounded_sdf(pts: np.ndarray, pts_t: np.ndarray, planes, bounds: HullBounds) -> np.ndarray:
    d = np.full(len(pts), np.inf)
    # |p - c| per axis, summed x + y + z as linalg.norm sums them (the same values, without its
    # (N, H, 3) temporaries: 2-6x faster)
    dx, dy, dz = (pts_t[a][:, None] - bounds.centres[None, :, a] for a in range(3))
    lower = bounds.kappa[None] * np.sqrt(dx * dx + dy * dy + dz * dz) - bounds.radii[None]
    # unbounded pieces first, then the nearest: the running minimum then culls the most
    order = np.lexsort((lower.min(axis=0) if len(pts) else np.zeros(len(planes)), bounds.kappa > 0))
    for h in order:
        n, off = planes[h]
        if bounds.kappa[h] <= 0:
            np.minimum(d, (n @ pts_t - off[:, None]).max(axis=0), out=d)
            continue
        idx = np.flatnonzero(lower[:, h] < d)
        if len(idx) and len(n) > _PROBE_MIN_PLANES:
            # the max over a few well-spread planes is a lower bound of the max over all of them:
            # points where it already reaches d cannot gain from this hull
            probe = _probe_planes(n)
            idx = idx[(n[probe] @ pts_t[:, idx] - off[probe, None]).max(axis=0) < d[idx]]
        if len(idx):
            d[idx] = np.minimum(d[idx], (n @ pts_t[:, idx] - off[:, None]).max(axis=0))
    return d


def _probe_planes(normals: np.ndarray) -> np.ndarray:
    """The indices of :func:`_bounded_sdf`'s probe planes among a hull's ``normals`` (K, 3),
    computed once per normals array: a scene's halfspaces are built once and queried hundreds of
    times (the cache holds the array, so that its id is not reused while cached)."""
    hit = _PROBE_CACHE.get(id(normals))
    if hit is not None and hit[0] is normals:
        return hit[1]
    if len(_PROBE_CACHE) >= _PROBE_CACHE_SIZE:
        _PROBE_CACHE.clear()
    probe = np.unique(np.argmax(normals @ _PROBE_DIRECTIONS.T, axis=0))
    _PROBE_CACHE[id(normals)] = (normals, probe)
    return probe


_PROBE_CACHE: dict[int, tuple[np.ndarray, np.ndarray]] = {}
_PROBE_CACHE_SIZE = 4096
#: the probe planes of :func:`_bounded_sdf`: per hull, the face most aligned with each of the
#: 6 axis and 8 diagonal directions (hulls with fewer planes are evaluated whole)
_PROBE_DIRECTIONS = np.array([[x, y, z] for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)
                              if abs(x) + abs(y) + abs(z) in (1, 3)], dtype=np.float64)
_PROBE_MIN_PLANES = 32


@functools.lru_cache(maxsize=8)
def _capsule_axes(rig) -> tuple[np.ndarray, np.ndarray]:
    """Each capsule's bone (C,) and its axis samples (C, CAPSULE_SAMPLES, 3) in the bone's frame."""
    s = np.linspace(0.0, 1.0, CAPSULE_SAMPLES)
    bones = np.array([cap.joint for cap in rig.capsules])
    axes = np.stack([cap.start[None] * (1 - s[:, None]) + cap.end[None] * s[:, None] - rig.joints[cap.joint]
                     for cap in rig.capsules])
    return bones, axes


def posed_capsules(rig, euler: np.ndarray) -> np.ndarray:
    """Capsule axis samples in the hand frame: euler (B, 15, 3) -> (B, C, CAPSULE_SAMPLES, 3)."""
    return _capsules_from_local(rig, _local_matrices(rig, euler))


def _local_matrices(rig, euler: np.ndarray) -> np.ndarray:
    """(B, 16, 3, 3) the joint rotations :func:`posed_capsules` poses euler (B, 15, 3) with: by
    way of the axis-angle HandParams (row 0 the wrist's identity)."""
    return local_rotations(make_params(euler_to_hand_pose(rig, euler)))


def _joint_local_matrices(rig, jid: int, angles: np.ndarray) -> np.ndarray:
    """(B, 3, 3) ``_local_matrices(rig, euler)[:, jid]`` for joint ``jid`` at the (twist, spread,
    bend) angles (B, 3), whatever the other joints: the same per-joint operations
    (``hand.params.euler_to_local_rotations``, then axis-angle and back), for one joint."""
    a = rig.frames[jid]
    m = a @ rot.euler_to_matrix(angles, rig.euler_sequence) @ np.swapaxes(a, -1, -2)
    return rot.axis_angle_to_matrix(rot.matrix_to_axis_angle(m))


def _capsules_from_local(rig, local: np.ndarray) -> np.ndarray:
    """:func:`posed_capsules` from the joint rotations ``local`` (B, 16, 3, 3)."""
    world_r, world_p = forward_kinematics(local, rig.joints)
    bones, axes = _capsule_axes(rig)
    # R @ axis for all capsules at once, summed over k = 0, 1, 2 in order as the per-capsule
    # einsum did (the same values at half its cost: tests/test_photohoi_v8_speed.py)
    r = world_r[:, bones][:, :, None]  # (B, C, 1, 3, 3)
    a = axes[None, :, :, None, :]  # (1, C, S, 1, 3)
    return world_p[:, bones, None, :] + (r[..., 0] * a[..., 0] + r[..., 1] * a[..., 1] + r[..., 2] * a[..., 2])


def _radii(rig) -> np.ndarray:
    return np.array([c.radius for c in rig.capsules])


def _hand_distance(rig, euler, wrist_r, wrist_t, planes, capsule_mask=None) -> np.ndarray:
    """(B,) smallest signed distance from the selected capsules' surfaces to the object."""
    return _capsule_distance(rig, posed_capsules(rig, euler), wrist_r, wrist_t, planes, capsule_mask)


def _capsule_distance(rig, pts: np.ndarray, wrist_r, wrist_t, planes, capsule_mask=None) -> np.ndarray:
    """:func:`_hand_distance` of the posed capsule samples ``pts`` (B, C, S, 3)."""
    if capsule_mask is not None:
        pts = pts[:, capsule_mask]
        radii = _radii(rig)[capsule_mask]
    else:
        radii = _radii(rig)
    world = pts @ wrist_r.T + wrist_t
    b, c, s, _ = world.shape
    d = hull_sdf(world.reshape(-1, 3), planes).reshape(b, c, s).min(2) - radii[None]
    return d.min(1)


# ---- the grasp -------------------------------------------------------------------------------


def close_fingers(rig, wrist_r: np.ndarray, wrist_t: np.ndarray, planes, margin: float = 0.0,
                  self_contact: bool = False) -> np.ndarray:
    """Euler angles (15, 3) of a hand closed onto the object: every finger (and the thumb) bends
    joint by joint, proximal first, until the capsules from that joint outwards come within
    ``margin`` of the object (or the joint's bend limit).

    ``self_contact``: a digit also stops where those capsules touch the hand itself: a finger the
    palm, the thumb (closed last) the palm or a finger. Without it a digit that misses the object
    curls to its limit through the palm, and the thumb through the fingers (10-17 mm of capsule
    overlap on the protocol's wraps, the SP measure's "full fist")."""
    euler = np.zeros((NUM_JOINTS - 1, 3))
    cap_joint = np.array([c.joint for c in rig.capsules])
    for finger, joints in FINGER_JOINTS.items():
        limits = _THUMB_BEND_MAX if finger == "thumb" else tuple(_BEND_MAX[k] for k in range(3))
        obstacles = None
        if self_contact:  # what this digit may not pass through: the palm, and for the thumb every finger too
            obstacles = np.flatnonzero(~np.isin(cap_joint, joints) if finger == "thumb" else cap_joint == 0)
        for k, jid in enumerate(joints):
            mask = np.isin(cap_joint, joints[k:])
            lo = max(0.0, float(rig.limits[jid, 2, 0]))
            hi = min(limits[k], float(rig.limits[jid, 2, 1]))
            cand = np.linspace(lo, hi, SCAN_STEPS)
            pairs = _self_pairs(rig, np.flatnonzero(mask), obstacles) if self_contact else None
            first = _first_contact(rig, euler, jid, cand, wrist_r, wrist_t, planes, mask, margin, pairs)
            euler[jid - 1, 2] = cand[max(first - 1, 0)] if first is not None else hi
    return euler


def _self_pairs(rig, moving: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """(P, 2) capsule index pairs (a moving capsule, an obstacle capsule) that the rig tests for
    self-penetration (``rig.ignore_pairs``, the jointed neighbours, left out)."""
    ignore = set(rig.ignore_pairs)
    pairs = [(a, b) for a in moving.tolist() for b in obstacles.tolist() if (min(a, b), max(a, b)) not in ignore]
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def _capsule_gaps(rig, pts: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(B,) smallest surface gap (m; < 0: overlap) of the capsule ``pairs`` (P, 2) of the hand
    whose posed capsule samples are ``pts`` (B, C, S, 3) (the first and last samples are a
    capsule's ends); +inf without pairs."""
    from photohoi_bench.hand.collision import segment_distance

    if len(pairs) == 0:
        return np.full(len(pts), np.inf)
    i, k = pairs[:, 0], pairs[:, 1]
    r = _radii(rig)
    d = segment_distance(pts[:, i, 0], pts[:, i, -1], pts[:, k, 0], pts[:, k, -1]) - r[i] - r[k]
    return d.min(1)


#: closure candidates evaluated at once by :func:`close_fingers`' scan, which stops at the first
#: chunk with a contact (each candidate's distance does not depend on its batch: the same result
#: as the whole scan at once, at about half the cost where a digit touches halfway)
SCAN_CHUNK = 16


def _first_contact(rig, euler: np.ndarray, jid: int, cand: np.ndarray, wrist_r, wrist_t, planes, mask, margin,
                   self_pairs: np.ndarray | None = None) -> int | None:
    """The index of the first bend in ``cand`` of joint ``jid`` (the rest of the hand at
    ``euler``) whose selected capsules come within ``margin`` of the hulls (or, given
    ``self_pairs``, where one of those capsule pairs touches); None if none does."""
    # posed all at once, the rest of the hand converted once and joint jid per candidate: a
    # candidate's capsules do not depend on its batch (tests/test_photohoi_v8_speed.py); the
    # distances, which cost arithmetic, go chunk by chunk
    angles = np.repeat(euler[None, jid - 1], len(cand), 0)
    angles[:, 2] = cand
    local = np.repeat(_local_matrices(rig, euler[None]), len(cand), 0)
    local[:, jid] = _joint_local_matrices(rig, jid, angles)
    posed = _capsules_from_local(rig, local)
    for start in range(0, len(cand), SCAN_CHUNK):
        pts = posed[start:start + SCAN_CHUNK]
        touch = _capsule_distance(rig, pts, wrist_r, wrist_t, planes, mask) <= margin
        if self_pairs is not None:
            touch |= _capsule_gaps(rig, pts, self_pairs) <= 0.0
        hit = np.flatnonzero(touch)
        if len(hit):
            return start + int(hit[0])
    return None


def grasp_frame(approach: np.ndarray) -> np.ndarray:
    """Wrist rotation (3, 3) for a horizontal approach direction: palm (-y) along ``approach``,
    hand z down (thumb up), x = y cross z (the fingers' axis, signed by the rig's side)."""
    a = approach / np.linalg.norm(approach)
    z = np.array([0.0, 0.0, -1.0])
    y = -a
    return np.stack([np.cross(y, z), y, z], axis=1)


def approach_axis(world_vertices: np.ndarray, object_rotation: np.ndarray, object_position: np.ndarray,
                  target_position) -> np.ndarray:
    """The horizontal unit approach direction (3,): along the thinner of the object's two
    horizontal axes (world footprint of ``world_vertices`` (N, 3)), pointing from the hand to the
    object, with the hand on the goal's side of the object."""
    r_obj = np.asarray(object_rotation, dtype=np.float64)
    t_obj = np.asarray(object_position, dtype=np.float64)
    axes = [r_obj[:, 0], r_obj[:, 1]]
    axes = [np.array([a[0], a[1], 0.0]) / max(np.linalg.norm(a[:2]), 1e-9) for a in axes]
    widths = [np.ptp(world_vertices @ a) for a in axes]
    a = axes[int(np.argmin(widths))]
    # the hand sits on the goal's side, so that carrying moves it away from the start
    # (an offset hand then never sweeps through the object it missed)
    toward_goal = np.asarray(target_position, dtype=np.float64)[:2] - t_obj[:2]
    if np.dot(a[:2], toward_goal) > 0 or (np.linalg.norm(toward_goal) < 1e-6 and a[1] < 0):
        a = -a
    return a


def place_wrist(a: np.ndarray, b: np.ndarray, along_a: float, along_b: float, z: float) -> np.ndarray:
    """The point with horizontal coordinates (along_a, along_b) on the (a, b) axes and height z."""
    p = along_a * a + along_b * b
    p[2] = z
    return p


def place_power_grasp(rig, world_vertices: np.ndarray, approach: np.ndarray, support_top: float, *,
                      name: str = "object", max_depth: float = MAX_GRASP_DEPTH) -> tuple[np.ndarray, np.ndarray]:
    """Wrist rotation (3, 3) and position (3,) of the side power grasp of an object whose hull
    vertices are ``world_vertices`` (N, 3), approached along the horizontal unit ``approach``.

    Raises :class:`SchemaError` when the object is thicker than ``max_depth`` (default
    ``MAX_GRASP_DEPTH``) along the approach axis (the power grasp cannot wrap it).
    """
    a = np.asarray(approach, dtype=np.float64)
    sign = rig.mirror_sign
    wrist_r = grasp_frame(a)
    b = wrist_r[:, 0] * sign  # the fingers' direction in the world
    depth = float(np.ptp(world_vertices @ a))
    if depth > max_depth:
        raise SchemaError(f"{name}: {depth * 100:.1f} cm thick along the approach axis; the scripted power grasp "
                          f"wraps at most {max_depth * 100:.1f} cm")
    lo, hi = world_vertices.min(0), world_vertices.max(0)
    # wrist placement in the object's horizontal cross-section (hand frame: palm at y = 0)
    palm_half = max(c.radius for c in rig.capsules if c.joint == 0)
    mcp_x = float(np.mean([rig.joints[j][0] * sign for j in _MCP_JOINTS]))
    x_c = max(mcp_x - GRASP_BEHIND_MCP, MIN_GRASP_X)
    near = float((world_vertices @ a).min())  # the near face along a
    mid_b = float(0.5 * ((world_vertices @ b).min() + (world_vertices @ b).max()))
    # height: the four fingers' band (hand z is world down) centred on the object's mid-height,
    # the lowest hand point TABLE_CLEARANCE above the table (which wins for short objects)
    caps0 = posed_capsules(rig, np.zeros((1, NUM_JOINTS - 1, 3)))[0]
    radii = _radii(rig)
    fingers = np.array([c.joint not in FINGER_JOINTS["thumb"] for c in rig.capsules])
    z_lo = float((caps0[..., 2] + radii[:, None]).max())  # hand z of the lowest world point
    z_f_hi = float((caps0[fingers][..., 2] - radii[fingers, None]).min())  # the fingers' highest world point
    z_centre = 0.5 * (z_lo + z_f_hi)
    wrist_z = max(0.5 * (lo[2] + hi[2]) + z_centre, support_top + z_lo + TABLE_CLEARANCE)
    wrist_t = place_wrist(a, b, near - (palm_half + PALM_GAP), mid_b - x_c, wrist_z)
    return wrist_r, wrist_t
