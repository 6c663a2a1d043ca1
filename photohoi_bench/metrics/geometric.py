"""Geometric measures of a kinematic hand-object sequence: IV, ID, CR and SP.

All measures are computed on watertight meshes (the rig's closed skinned surface, the object's
library mesh) on K evenly spaced frames of the contact phases, then averaged over those frames.
Inside this module every quantity is SI (m, m^3, fractions); only the reported values of
:class:`GeometricMeasures` (``iv_cm3``, ``id_mm``, ``cr_percent``, ``sp_mm``) are converted.

Definitions (literature in ``reference/peers.md``, "Metric definitions in the literature"):

- **Frames**: ``K = CONTACT_FRAMES_K = 15`` frames evenly spaced (``linspace``, rounded) over the
  grasp + manipulation phases, as DiffH2O's 15 evenly spaced frames; all frames of the span if it
  is shorter than K; the whole sequence if it has neither phase.
- **IV** (interpenetration volume, cm^3). Default ``method="voxel5mm"`` (DiffH2O / GraspTTA):
  the object is voxelised once at ``IV_VOXEL_PITCH_M = 5 mm`` in its own frame (cell centres on
  the lattice ``bbox_min + pitch * (i + 1/2)`` that lie inside the object mesh); per frame, the
  centres inside the hand mesh are counted and multiplied by pitch^3 (so the smallest non-zero
  value is 0.125 cm^3). This counts the object's FILLED volume (registry id ``iv_cm3``).
  ``method="shell5mm"`` is the definition GraspTTA's ``intersect_vox`` published (and the code
  copied from it, DiffH2O's among them): the points of trimesh's ``obj_mesh.voxelized(pitch)``
  WITHOUT ``.fill()``, i.e. the centres of the cells the object's SURFACE passes through
  (lattice at integer multiples of the pitch in the object frame), counted inside the hand
  mesh x pitch^3 (registry id ``iv_shell_cm3``). A hand that sinks deeper than one pitch into
  the object adds filled voxels but no shell ones, so the two differ most for deep penetration.
  ``method="grid1mm"`` (HALO / ContactGen): a ``IV_FINE_PITCH_M = 1 mm``
  lattice over the intersection of the two bounding boxes (object frame), counting points inside
  both meshes. Mean over frames. ``IV_METHODS`` names each with its source.
- **ID** (interpenetration depth, mm): per frame the largest depth of a hand vertex inside the
  object, read from the object's cached SDF grid (``SDF_PITCH_M = 2 mm``; exact distances within
  6 mm of the surface, see :mod:`photohoi_bench.geometry.sdf`), 0 without penetration (DiffH2O,
  GraspTTA). Mean over frames.
- **CR** (contact ratio, %): per frame the share of hand vertices with object SDF
  <= ``CONTACT_THRESHOLD_M = 5 mm`` (within 5 mm of the surface or inside), mean over frames
  (``cr_percent``, the decoupled value). ``cr_coupled_percent`` is DiffH2O's variant: a frame
  scores its contact share only if it penetrates (some hand vertex deeper than
  ``PENETRATION_EPS_M = 0.1 mm``, a margin for SDF interpolation noise), else 0; mean over all K
  frames. The coupled value rewards penetration, so the decoupled one is the headline figure.
- **SP** (self-penetration, mm): per frame the largest penetration depth
  ``max(0, r_a + r_b - dist(segment_a, segment_b))`` over the rig's self-collision capsule pairs
  that are not on the same or on parent/child segments (:func:`photohoi_bench.hand.collision
  .self_penetration`), mean over frames. 0 for the flat hand, about 10 mm for a full fist.

Inside tests against the hand mesh use embree (one scene per frame, two ray directions voted;
points where they disagree get the exact winding number). The object side never needs a ray
test after :func:`prepare_object`: its voxel centres are precomputed and its SDF is cached.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from typing import Literal

import numpy as np
import trimesh

from photohoi_bench.core.errors import MeshError, SchemaError
from photohoi_bench.core.types import HOISequence, Scene, SceneObject
from photohoi_bench.geometry.mesh_io import is_watertight, mesh_digest
from photohoi_bench.geometry.sdf import SDFGrid, build_sdf, inside_mesh, winding_number

logger = logging.getLogger(__name__)

__all__ = [
    "CONTACT_FRAMES_K",
    "CONTACT_THRESHOLD_M",
    "GeometricMeasures",
    "DEFAULT_IV_METHOD",
    "IV_FINE_PITCH_M",
    "IV_METHODS",
    "IV_VOXEL_PITCH_M",
    "IVMethod",
    "MeasureObject",
    "PENETRATION_EPS_M",
    "SDF_PITCH_M",
    "contact_frames",
    "contact_ratio",
    "contact_ratio_coupled_percent",
    "contact_ratio_percent",
    "hand_surface",
    "interpenetration_depth",
    "interpenetration_depth_mm",
    "interpenetration_volume",
    "interpenetration_volume_cm3",
    "interpenetration_volume_shell_cm3",
    "measure_frames",
    "measure_sequence",
    "points_inside_closed_mesh",
    "prepare_object",
    "prepare_scene_object",
    "self_penetration_depth",
    "self_penetration_mm",
]

#: frames measured per sequence (DiffH2O: 15 evenly spaced frames)
CONTACT_FRAMES_K = 15
#: phases whose frames are measured (the hand is meant to touch the object there)
CONTACT_PHASES = ("grasp", "manipulation")
#: IV default voxel pitch (DiffH2O / GraspTTA: 5 mm object voxels)
IV_VOXEL_PITCH_M = 0.005
#: IV option lattice pitch (HALO: 1 mm grid over the bounding-box intersection)
IV_FINE_PITCH_M = 0.001
#: CR: a hand vertex is in contact within 5 mm of the object surface (DiffH2O, GraspTTA)
CONTACT_THRESHOLD_M = 0.005
#: a frame "penetrates" (DiffH2O's coupled CR) when some vertex is deeper than this: absorbs the
#: trilinear interpolation noise of the SDF for a hand merely touching the surface
PENETRATION_EPS_M = 1e-4
#: object SDF grid pitch; its exact band (3 pitches = 6 mm) covers the 5 mm contact threshold
SDF_PITCH_M = 0.002
#: SDF grid margin around the object bbox: queries within it are exact, beyond it upper bounds
SDF_PADDING_M = 0.01
#: the 1 mm lattice may not exceed this many points per frame (memory guard)
MAX_FINE_POINTS = 4_000_000

IVMethod = Literal["voxel5mm", "shell5mm", "grid1mm"]
#: every IV method with what it counts and whose published numbers use it
IV_METHODS: dict[str, str] = {
    "voxel5mm": "filled 5 mm object voxels (cell centres inside the object) inside the hand; ours (the protocol's iv_cm3)",
    "shell5mm": "GraspTTA's published intersect_vox: trimesh voxelized(5 mm).points without .fill() (the object's "
                "surface shell) inside the hand",
    "grid1mm": "HALO / ContactGen: 1 mm lattice over the bounding-box intersection, points inside both meshes",
}
DEFAULT_IV_METHOD = "voxel5mm"

# Ray directions for the hand inside test: generic (no lattice alignment), the third is spare.
_RAYS = np.array(
    [
        [0.4395064455, 0.617598629942, 0.652231566745],
        [-0.7071067812, 0.1414213562, 0.6928203230],
    ]
)
_RAYS = _RAYS / np.linalg.norm(_RAYS, axis=1, keepdims=True)
_RAY_STEP = 1e-6  # m: step past a hit triangle (float32 coordinates of a hand-sized scene)
_MAX_HITS = 64


# ----------------------------------------------------------------------------------------------
# the prepared object
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class MeasureObject:
    """An object prepared for the geometric measures, in its own (object) frame.

    Attributes:
        mesh: watertight ``trimesh.Trimesh`` (m), object frame.
        sdf: cached signed distance grid of ``mesh`` (m, negative inside).
        voxel_centres: (M, 3) float64 centres of the ``voxel_pitch`` cells inside ``mesh``.
        voxel_pitch: IV voxel pitch (m).
        name: for messages.
    """

    mesh: trimesh.Trimesh
    sdf: SDFGrid
    voxel_centres: np.ndarray
    voxel_pitch: float
    name: str = "object"

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) object-frame bounding box."""
        return np.asarray(self.mesh.bounds, dtype=np.float64)

    def inside(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: points (N, 3, object frame) inside the object.

        The SDF sign decides points farther than one SDF pitch from the surface (the trilinear
        interpolant cannot flip sign there); the rest get the exact ray/winding test.
        """
        points = np.asarray(points, dtype=np.float64)
        d = self.sdf.query(points)
        out = d < 0
        near = np.flatnonzero(np.abs(d) < self.sdf.pitch)
        if len(near):
            out[near] = points_inside_closed_mesh(self.mesh.vertices, self.mesh.faces, points[near])
        return out


def _voxel_centres(mesh: trimesh.Trimesh, pitch: float) -> np.ndarray:
    lo, hi = np.asarray(mesh.bounds, dtype=np.float64)
    counts = np.maximum(np.ceil((hi - lo) / pitch).astype(np.int64), 1)
    # centre the lattice on the bbox so that the cells straddle it symmetrically
    start = (lo + hi) / 2 - pitch * counts / 2 + pitch / 2
    axes = [start[d] + pitch * np.arange(counts[d]) for d in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return pts[inside_mesh(mesh, pts)]


_PREPARED: dict[tuple, MeasureObject] = {}
_PREPARED_MAX = 64


def prepare_object(
    mesh: trimesh.Trimesh,
    *,
    sdf_pitch: float = SDF_PITCH_M,
    voxel_pitch: float = IV_VOXEL_PITCH_M,
    cache_dir: str | os.PathLike | None = None,
    name: str = "object",
) -> MeasureObject:
    """Prepare a watertight object mesh (object frame, m) once for all measures.

    Builds (or loads from the disk cache) the SDF grid and voxelises the object at
    ``voxel_pitch``. Results are memoised per mesh content, so calling this again for the same
    object is cheap.

    Raises:
        MeshError: the mesh is not watertight.
    """
    if not is_watertight(np.asarray(mesh.faces)):
        raise MeshError(f"{name}: geometric measures need a watertight object mesh")
    if not (voxel_pitch > 0 and sdf_pitch > 0):
        raise ValueError(f"pitches must be positive, got voxel {voxel_pitch}, sdf {sdf_pitch}")
    key = (mesh_digest(mesh), float(sdf_pitch), float(voxel_pitch), None if cache_dir is None else str(cache_dir))
    hit = _PREPARED.get(key)
    if hit is not None:
        return hit
    mesh = trimesh.Trimesh(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces), process=False)
    sdf = build_sdf(mesh, pitch=sdf_pitch, padding=max(SDF_PADDING_M, 3 * sdf_pitch), cache_dir=cache_dir, name=name)
    centres = _voxel_centres(mesh, voxel_pitch)
    centres.setflags(write=False)
    logger.debug("%s: %d IV voxels at %.1f mm", name, len(centres), voxel_pitch * 1e3)
    prepared = MeasureObject(mesh=mesh, sdf=sdf, voxel_centres=centres, voxel_pitch=float(voxel_pitch), name=name)
    if len(_PREPARED) >= _PREPARED_MAX:
        _PREPARED.pop(next(iter(_PREPARED)))
    _PREPARED[key] = prepared
    return prepared


def prepare_scene_object(obj: SceneObject, **kwargs) -> MeasureObject:
    """:func:`prepare_object` for a scene object: its library mesh scaled by the pose's scale.

    The object frame is then the scaled canonical frame, so a world pose is the rotation and
    translation of ``obj.pose`` (or of an object trajectory) without the scale.
    """
    from photohoi_bench.objects import object_geometry

    mesh = object_geometry(obj.object_id, obj.params).mesh.copy()
    if obj.pose.scale != 1.0:
        mesh.apply_scale(obj.pose.scale)
    return prepare_object(mesh, name=kwargs.pop("name", obj.instance_id), **kwargs)


_SHELL: dict[tuple, np.ndarray] = {}


def shell_voxel_points(obj: MeasureObject) -> np.ndarray:
    """(S, 3) the points of trimesh's ``obj.mesh.voxelized(obj.voxel_pitch)`` (no ``.fill()``):
    the centres of the surface-shell cells, GraspTTA's IV points (memoised per mesh and pitch;
    trimesh's subdivision voxeliser takes a few tenths of a second per object)."""
    key = (mesh_digest(obj.mesh), float(obj.voxel_pitch))
    pts = _SHELL.get(key)
    if pts is None:
        pts = np.asarray(obj.mesh.voxelized(pitch=obj.voxel_pitch).points, dtype=np.float64)
        pts.setflags(write=False)
        if len(_SHELL) >= _PREPARED_MAX:
            _SHELL.pop(next(iter(_SHELL)))
        _SHELL[key] = pts
    return pts


# ----------------------------------------------------------------------------------------------
# inside tests against the (per-frame) hand mesh
# ----------------------------------------------------------------------------------------------
def _ray_parity(scene, tri: np.ndarray, normals: np.ndarray, points: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Odd crossing count (N,) of rays from points (N, 3) along ``direction`` (scene frame).

    embree reports the first triangle hit; the hit distance comes from that triangle's plane in
    float64 and the ray restarts just past it until it leaves the mesh.
    """
    org = points.copy()
    dirs32 = np.broadcast_to(direction.astype(np.float32), points.shape)
    count = np.zeros(len(points), dtype=np.int64)
    last = np.full(len(points), -1, dtype=np.int64)
    live = np.arange(len(points))
    dn = normals @ direction  # (F,) cosine between the ray and each triangle normal
    for _ in range(_MAX_HITS):
        prim = np.asarray(scene.run(org[live].astype(np.float32), np.ascontiguousarray(dirs32[: len(live)])), dtype=np.int64)
        hit = prim != -1
        if not hit.any():
            break
        live, prim = live[hit], prim[hit]
        fresh = prim != last[live]  # a ray re-reporting the same triangle is stuck on it
        count[live[fresh]] += 1
        last[live] = prim
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.einsum("ij,ij->i", tri[prim, 0] - org[live], normals[prim]) / dn[prim]
        t = np.where(np.isfinite(t), np.maximum(t, 0.0), 0.0)
        org[live] = org[live] + direction * (t + _RAY_STEP)[:, None]
    return count % 2 == 1


def points_inside_closed_mesh(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) bool: points (N, 3) inside the closed surface (vertices (V, 3), faces (F, 3)).

    Embree ray parity along two generic directions; points where the two disagree (a ray
    grazing an edge) get the exact generalised winding number. Only points inside the mesh's
    bounding box are cast.
    """
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    points = np.asarray(points, dtype=np.float64)
    result = np.zeros(len(points), dtype=bool)
    if len(points) == 0:
        return result
    vertices = np.asarray(vertices, dtype=np.float64)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    cand = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1))
    if len(cand) == 0:
        return result
    scene = rtcore_scene.EmbreeScene()
    # coordinates relative to the bbox corner keep float32 precision at any world position
    TriangleMesh(scene=scene, vertices=(vertices - lo).astype(np.float32), indices=np.asarray(faces, dtype=np.int32))
    p = points[cand] - lo
    tri = (vertices - lo)[np.asarray(faces)]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    a = _ray_parity(scene, tri, normals, p, _RAYS[0])
    b = _ray_parity(scene, tri, normals, p, _RAYS[1])
    inside = a.copy()
    undecided = np.flatnonzero(a != b)
    if len(undecided):
        inside[undecided] = winding_number(vertices - lo, np.asarray(faces), p[undecided]) > 0.5
    result[cand] = inside
    return result


# ----------------------------------------------------------------------------------------------
# per-frame measures (pure functions on arrays)
# ----------------------------------------------------------------------------------------------
def _as_frames(hand_vertices: np.ndarray) -> np.ndarray:
    v = np.asarray(hand_vertices, dtype=np.float64)
    if v.ndim == 2:
        v = v[None]
    if v.ndim != 3 or v.shape[-1] != 3:
        raise SchemaError(f"hand_vertices: expected (K, V, 3) metres, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise SchemaError("hand_vertices: contains NaN or inf")
    return v


def _as_poses(object_poses: np.ndarray | None, k: int) -> np.ndarray:
    if object_poses is None:
        return np.broadcast_to(np.eye(4), (k, 4, 4))
    p = np.asarray(object_poses, dtype=np.float64)
    if p.ndim == 2:
        p = np.broadcast_to(p, (k, 4, 4))
    if p.shape != (k, 4, 4):
        raise SchemaError(f"object_poses: expected ({k}, 4, 4) rigid transforms, got shape {p.shape}")
    return p


def _to_object_frame(hand_vertices: np.ndarray, object_poses: np.ndarray | None) -> np.ndarray:
    """World hand vertices (K, V, 3) -> object frame (K, V, 3): x_obj = R^T (x - t)."""
    v = _as_frames(hand_vertices)
    p = _as_poses(object_poses, len(v))
    return np.einsum("kvi,kij->kvj", v - p[:, None, :3, 3], p[:, :3, :3])


def _hand_sdf(obj: MeasureObject, v_obj: np.ndarray) -> np.ndarray:
    k, n = v_obj.shape[:2]
    return obj.sdf.query(v_obj.reshape(-1, 3)).reshape(k, n)


def interpenetration_depth(hand_vertices: np.ndarray, obj: MeasureObject, object_poses: np.ndarray | None = None) -> np.ndarray:
    """ID per frame (K,) in metres: the largest depth of a hand vertex inside the object.

    Args:
        hand_vertices: (K, V, 3) world hand vertices (or (V, 3) for one frame).
        obj: the prepared object.
        object_poses: (K, 4, 4) object-to-world rigid transforms; None = identity.
    """
    d = _hand_sdf(obj, _to_object_frame(hand_vertices, object_poses))
    return np.maximum(-d.min(axis=1), 0.0)


def contact_ratio(
    hand_vertices: np.ndarray,
    obj: MeasureObject,
    object_poses: np.ndarray | None = None,
    *,
    threshold: float = CONTACT_THRESHOLD_M,
) -> np.ndarray:
    """Contact share per frame (K,) in [0, 1]: hand vertices with object SDF <= ``threshold``."""
    d = _hand_sdf(obj, _to_object_frame(hand_vertices, object_poses))
    return (d <= threshold).mean(axis=1)


def _hand_candidates(centres: np.ndarray, v_obj: np.ndarray) -> np.ndarray:
    """Indices of the points inside the hand's bounding box (the only ones that can be inside)."""
    lo, hi = v_obj.min(axis=0), v_obj.max(axis=0)
    return np.flatnonzero(np.all((centres >= lo) & (centres <= hi), axis=1))


def interpenetration_volume(
    hand_vertices: np.ndarray,
    hand_faces: np.ndarray,
    obj: MeasureObject,
    object_poses: np.ndarray | None = None,
    *,
    method: IVMethod = "voxel5mm",
) -> np.ndarray:
    """IV per frame (K,) in m^3: the volume shared by the hand and the object.

    Args:
        hand_vertices: (K, V, 3) world hand vertices (a closed surface per frame).
        hand_faces: (F, 3) triangles shared by all frames, outward winding.
        obj: the prepared object.
        object_poses: (K, 4, 4) object-to-world rigid transforms; None = identity.
        method: ``"voxel5mm"`` (filled object voxel centres inside the hand x pitch^3),
            ``"shell5mm"`` (GraspTTA: surface-shell voxel points inside the hand x pitch^3) or
            ``"grid1mm"`` (a 1 mm lattice over the bbox intersection, points inside both).
    """
    v_obj = _to_object_frame(hand_vertices, object_poses)
    return _iv_frames(v_obj, _as_faces(hand_faces), obj, _hand_sdf(obj, v_obj), method)


def _as_faces(hand_faces: np.ndarray) -> np.ndarray:
    faces = np.asarray(hand_faces, dtype=np.int64)
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise SchemaError(f"hand_faces: expected (F, 3) triangles, got shape {faces.shape}")
    return faces


def _surfaces_apart(v_obj: np.ndarray, faces: np.ndarray, d: np.ndarray, obj: MeasureObject) -> bool:
    """Whether no hand triangle can reach into the object (then the surfaces do not cross).

    Every point of a triangle lies within (longest edge) / sqrt(3) of one of its corners, and the
    SDF is 1-Lipschitz, so a triangle whose corners all have SDF above that (plus one SDF pitch
    for interpolation error) lies outside the object.
    """
    if d.min() <= obj.sdf.pitch:  # touching or inside: cannot be certified apart
        return False
    tri = v_obj[faces]
    longest = np.linalg.norm(tri[:, [1, 2, 0]] - tri, axis=2).max(axis=1)
    return bool(np.all(d[faces].min(axis=1) > longest / np.sqrt(3.0) + obj.sdf.pitch))


def _iv_frames(v_obj: np.ndarray, faces: np.ndarray, obj: MeasureObject, d: np.ndarray, method: str) -> np.ndarray:
    """IV (K,) m^3 from object-frame hand vertices (K, V, 3) and their object SDF (K, V)."""
    if method not in IV_METHODS:
        raise ValueError(f"method: expected one of {sorted(IV_METHODS)}, got {method!r}")
    out = np.zeros(len(v_obj))
    lo_o, hi_o = obj.bounds
    for k, vk in enumerate(v_obj):
        lo_h, hi_h = vk.min(axis=0), vk.max(axis=0)
        if np.any(lo_h > hi_o) or np.any(hi_h < lo_o):
            continue  # disjoint boxes
        if _surfaces_apart(vk, faces, d[k], obj):
            # no crossing and the hand is not inside the object (its vertices are outside):
            # the volumes overlap only if the whole object is inside the hand
            enclosed = bool(np.all(lo_o >= lo_h) and np.all(hi_o <= hi_h)) and bool(
                points_inside_closed_mesh(vk, faces, np.asarray(obj.mesh.vertices[:1]))[0]
            )
            if not enclosed:
                continue
        if method in ("voxel5mm", "shell5mm"):
            centres = obj.voxel_centres if method == "voxel5mm" else shell_voxel_points(obj)
            idx = _hand_candidates(centres, vk)
            if len(idx):
                out[k] = np.count_nonzero(points_inside_closed_mesh(vk, faces, centres[idx])) * obj.voxel_pitch**3
        else:
            out[k] = _fine_grid_volume(vk, faces, obj)
    return out


def _fine_grid_volume(v_obj: np.ndarray, faces: np.ndarray, obj: MeasureObject) -> float:
    lo = np.maximum(v_obj.min(axis=0), obj.bounds[0])
    hi = np.minimum(v_obj.max(axis=0), obj.bounds[1])
    if np.any(hi <= lo):
        return 0.0
    pitch = IV_FINE_PITCH_M
    counts = np.maximum(np.floor((hi - lo) / pitch).astype(np.int64), 1)
    if int(np.prod(counts)) > MAX_FINE_POINTS:
        raise ValueError(f"grid1mm: {int(np.prod(counts))} lattice points exceed {MAX_FINE_POINTS}")
    axes = [lo[d] + pitch * (np.arange(counts[d]) + 0.5) for d in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    pts = pts[obj.inside(pts)]
    if len(pts) == 0:
        return 0.0
    idx = _hand_candidates(pts, v_obj)
    if len(idx) == 0:
        return 0.0
    return float(np.count_nonzero(points_inside_closed_mesh(v_obj, faces, pts[idx]))) * pitch**3


def self_penetration_depth(rig, params) -> np.ndarray:
    """SP per frame (K,) in metres: the deepest non-adjacent capsule-pair penetration.

    Args:
        rig: a :class:`~photohoi_bench.hand.rig.HandRig`.
        params: :class:`~photohoi_bench.hand.params.HandParams` with batch K.
    """
    from photohoi_bench.hand.collision import self_penetration

    depth = self_penetration(rig, params)  # (K, P)
    return depth.max(axis=1) if depth.shape[1] else np.zeros(len(depth))


# ----------------------------------------------------------------------------------------------
# scalar wrappers (the registry's callables): mean over frames, reported units
# ----------------------------------------------------------------------------------------------
def interpenetration_volume_cm3(hand_vertices, hand_faces, obj: MeasureObject, object_poses=None, *, method: IVMethod = "voxel5mm") -> float:
    """Mean IV over the given frames, cm^3."""
    return float(interpenetration_volume(hand_vertices, hand_faces, obj, object_poses, method=method).mean() * 1e6)


def interpenetration_volume_shell_cm3(hand_vertices, hand_faces, obj: MeasureObject, object_poses=None) -> float:
    """Mean IV over the given frames, cm^3, by GraspTTA's published definition (``shell5mm``)."""
    return interpenetration_volume_cm3(hand_vertices, hand_faces, obj, object_poses, method="shell5mm")


def interpenetration_depth_mm(hand_vertices, obj: MeasureObject, object_poses=None) -> float:
    """Mean ID over the given frames, mm."""
    return float(interpenetration_depth(hand_vertices, obj, object_poses).mean() * 1e3)


def contact_ratio_percent(hand_vertices, obj: MeasureObject, object_poses=None) -> float:
    """Mean decoupled CR over the given frames, %."""
    return float(contact_ratio(hand_vertices, obj, object_poses).mean() * 100)


def contact_ratio_coupled_percent(hand_vertices, obj: MeasureObject, object_poses=None) -> float:
    """DiffH2O's penetration-coupled CR over the given frames, % (non-penetrating frames score 0)."""
    v_obj = _to_object_frame(hand_vertices, object_poses)
    d = _hand_sdf(obj, v_obj)
    share = (d <= CONTACT_THRESHOLD_M).mean(axis=1)
    return float(np.where(-d.min(axis=1) > PENETRATION_EPS_M, share, 0.0).mean() * 100)


def self_penetration_mm(rig, params) -> float:
    """Mean SP over the frames of ``params``, mm."""
    return float(self_penetration_depth(rig, params).mean() * 1e3)


# ----------------------------------------------------------------------------------------------
# all measures at once
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GeometricMeasures:
    """IV, ID, CR and SP of K frames (per-frame arrays in SI; reported values as properties).

    Attributes:
        frames: (K,) int64 sequence frame indices measured (empty = ad-hoc frames).
        iv_m3: (K,) interpenetration volume per frame, m^3.
        id_m: (K,) interpenetration depth per frame, m.
        contact_share: (K,) share of hand vertices within the contact threshold.
        penetrating: (K,) bool, some hand vertex deeper than ``PENETRATION_EPS_M``.
        sp_m: (K,) self-penetration per frame, m (NaN if not computed).
        iv_method: a key of ``IV_METHODS`` ("voxel5mm", "shell5mm" or "grid1mm").
        iv_pitch_m: the pitch IV used.
    """

    frames: np.ndarray
    iv_m3: np.ndarray
    id_m: np.ndarray
    contact_share: np.ndarray
    penetrating: np.ndarray
    sp_m: np.ndarray
    iv_method: str = "voxel5mm"
    iv_pitch_m: float = IV_VOXEL_PITCH_M

    @property
    def iv_cm3(self) -> float:
        return float(np.mean(self.iv_m3) * 1e6) if len(self.iv_m3) else float("nan")

    @property
    def id_mm(self) -> float:
        return float(np.mean(self.id_m) * 1e3) if len(self.id_m) else float("nan")

    @property
    def cr_percent(self) -> float:
        return float(np.mean(self.contact_share) * 100) if len(self.contact_share) else float("nan")

    @property
    def cr_coupled_percent(self) -> float:
        if not len(self.contact_share):
            return float("nan")
        return float(np.mean(np.where(self.penetrating, self.contact_share, 0.0)) * 100)

    @property
    def sp_mm(self) -> float:
        return float(np.mean(self.sp_m) * 1e3) if len(self.sp_m) else float("nan")

    def reported(self) -> dict[str, float]:
        """The registry-named values in reported units."""
        return {
            "iv_cm3": self.iv_cm3,
            "id_mm": self.id_mm,
            "cr_percent": self.cr_percent,
            "cr_coupled_percent": self.cr_coupled_percent,
            "sp_mm": self.sp_mm,
        }

    def to_dict(self) -> dict:
        return {
            **self.reported(),
            "frames": [int(f) for f in self.frames],
            "iv_method": self.iv_method,
            "iv_pitch_m": self.iv_pitch_m,
            "contact_threshold_m": CONTACT_THRESHOLD_M,
        }


def measure_frames(
    hand_vertices: np.ndarray,
    hand_faces: np.ndarray,
    obj: MeasureObject,
    object_poses: np.ndarray | None = None,
    *,
    sp_m: np.ndarray | None = None,
    iv_method: IVMethod = "voxel5mm",
    frames: np.ndarray | None = None,
) -> GeometricMeasures:
    """IV, ID and CR of K frames (one SDF query for all frames); SP passed in if known.

    Shapes: hand_vertices (K, V, 3) world, hand_faces (F, 3), object_poses (K, 4, 4) or None,
    sp_m (K,) metres.
    """
    v_obj = _to_object_frame(hand_vertices, object_poses)
    d = _hand_sdf(obj, v_obj)
    depth = np.maximum(-d.min(axis=1), 0.0)
    share = (d <= CONTACT_THRESHOLD_M).mean(axis=1)
    iv = _iv_frames(v_obj, _as_faces(hand_faces), obj, d, iv_method)
    k = len(v_obj)
    sp = np.full(k, np.nan) if sp_m is None else np.asarray(sp_m, dtype=np.float64).reshape(k)
    return GeometricMeasures(
        frames=np.asarray(frames if frames is not None else np.arange(k), dtype=np.int64),
        iv_m3=iv,
        id_m=depth,
        contact_share=share,
        penetrating=-d.min(axis=1) > PENETRATION_EPS_M,
        sp_m=sp,
        iv_method=iv_method,
        iv_pitch_m=IV_FINE_PITCH_M if iv_method == "grid1mm" else obj.voxel_pitch,
    )


def contact_frames(sequence: HOISequence, k: int = CONTACT_FRAMES_K) -> np.ndarray:
    """(<= k,) int64 frame indices evenly spaced over the grasp + manipulation phases."""
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    spans = [p for p in sequence.phases if p.name in CONTACT_PHASES]
    if spans:
        start, end = min(p.start for p in spans), max(p.end for p in spans)
    else:
        start, end = 0, sequence.num_frames
    if end - start <= k:
        return np.arange(start, end, dtype=np.int64)
    return np.unique(np.round(np.linspace(start, end - 1, k)).astype(np.int64))


def hand_surface(sequence: HOISequence, frames: np.ndarray, rig=None):
    """Posed hand at ``frames``: world vertices (K, V, 3), faces (F, 3), SP depth (K,) m.

    The rig defaults to the sequence hand's own (`hand.rig.rig_for` of its side and shape); the
    sequence's ``scale`` is the per-sample scale of ``forward``. SP reuses the forward pass.
    """
    from photohoi_bench.hand import forward, make_params
    from photohoi_bench.hand.rig import rig_for

    hand = sequence.hand
    rig = rig_for(hand.side, 1.0, hand.shape) if rig is None else rig
    frames = np.asarray(frames, dtype=np.int64)
    scale = np.full(len(frames), float(hand.scale))
    params = make_params(
        hand_pose=hand.hand_pose[frames],
        global_orient=hand.global_orient[frames],
        transl=hand.transl[frames],
        scale=scale,
    )
    out = forward(rig, params)
    return out.vertices, np.asarray(rig.faces), _self_penetration_from_output(rig, out, scale)


def _self_penetration_from_output(rig, out, scale: np.ndarray) -> np.ndarray:
    """SP (K,) m from a forward pass: the capsule maths of ``hand.collision.posed_capsules``
    (capsules move rigidly with their joint frame, scaled about the wrist)."""
    from photohoi_bench.hand.collision import collision_pairs, segment_distance

    pairs = collision_pairs(rig)
    if len(pairs) == 0:
        return np.zeros(len(scale))
    joint = np.array([c.joint for c in rig.capsules])
    start = np.stack([c.start for c in rig.capsules]) - rig.joints[joint]
    end = np.stack([c.end for c in rig.capsules]) - rig.joints[joint]
    radius = np.array([c.radius for c in rig.capsules])[None] * scale[:, None]
    rot = out.joint_transforms[:, joint, :3, :3]
    origin = out.joints[:, joint]
    s = scale[:, None, None]
    ps = origin + s * np.einsum("kcij,cj->kci", rot, start)
    pe = origin + s * np.einsum("kcij,cj->kci", rot, end)
    i, j = pairs[:, 0], pairs[:, 1]
    dist = segment_distance(ps[:, i], pe[:, i], ps[:, j], pe[:, j])
    return np.maximum(radius[:, i] + radius[:, j] - dist, 0.0).max(axis=1)


def object_poses_at(sequence: HOISequence, frames: np.ndarray) -> np.ndarray:
    """(K, 4, 4) planned object-to-world rigid poses at ``frames``."""
    traj = sequence.object_trajectory
    frames = np.asarray(frames, dtype=np.int64)
    poses = np.tile(np.eye(4), (len(frames), 1, 1))
    poses[:, :3, :3] = traj.rotation_matrices[frames]
    poses[:, :3, 3] = traj.positions[frames]
    return poses


def measure_sequence(
    sequence: HOISequence,
    obj: MeasureObject | Scene,
    *,
    k: int = CONTACT_FRAMES_K,
    iv_method: IVMethod = "voxel5mm",
    rig=None,
) -> GeometricMeasures:
    """IV, ID, CR and SP of a kinematic sequence on its K contact frames.

    Args:
        sequence: the method's output. Its object trajectory gives the object pose per frame
            (rotation and translation of the scaled canonical object frame).
        obj: the interaction object prepared with :func:`prepare_scene_object`, or the Scene
            (the object is then prepared from it; cached per mesh).
        k: frames to measure (default 15).
        iv_method: see :func:`interpenetration_volume`.
        rig: the hand rig (default: the project's rig of the sequence's side).
    """
    if isinstance(obj, Scene):
        obj = prepare_scene_object(obj.object(sequence.task.interaction_object))
    frames = contact_frames(sequence, k)
    verts, faces, sp = hand_surface(sequence, frames, rig)
    return measure_frames(verts, faces, obj, object_poses_at(sequence, frames), sp_m=sp,
                          iv_method=iv_method, frames=frames)
