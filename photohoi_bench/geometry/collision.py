"""Collision, distance and penetration queries on sets of convex hulls (python-fcl).

An object is a :class:`ConvexSet`: convex hulls (e.g. from
:func:`~photohoi_bench.geometry.convex.convex_decomposition`) in the object frame plus a rigid
pose (4x4, metres). Which engine answers which query, and why:

- **Collision (bool)**: fcl convex-convex GJK (libccd). Checked against an exact
  Minkowski-difference oracle on random hull pairs.
- **Distance** (separated objects): fcl BVH triangle-mesh distance on the hull surfaces. For
  disjoint convex solids the surface distance *is* the solid distance, and the BVH path uses
  exact triangle-triangle distances. fcl 0.7's convex-convex GJK *distance* is not used: it
  stalls on degenerate configurations, e.g. it reports 0.937 m for two unit cubes 2 m apart
  with one turned 45 degrees about z (true: 0.793 m). Touching or overlapping objects have
  distance 0.
- **Penetration depth**: exact minimum translational distance of each colliding hull pair,
  computed as the distance from the origin to the boundary of the Minkowski difference
  ``A - B`` (qhull on all vertex differences). fcl's libccd depth is not used (it is an
  MPR estimate, off by up to ~50% on random hull pairs), and BVH mesh-mesh pairs are never used
  for depth (fcl's mesh-mesh "penetration depth" is a per-triangle value without meaning for
  solids). The depth of two objects is the largest pairwise hull depth: the union's true
  separating distance can be larger when several hull pairs overlap.

:class:`CollisionWorld` wraps fcl's ``DynamicAABBTreeCollisionManager`` for many named objects
and returns colliding pairs of names (hulls of the same object never collide with each other).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import fcl
import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError

from photohoi_bench.core.errors import MeshError

logger = logging.getLogger(__name__)

__all__ = [
    "ConvexSet",
    "CollisionWorld",
    "distance",
    "in_collision",
    "penetration_depth",
    "convex_pair_depth",
]

_SOLVER = fcl.GJKSolverType.GST_LIBCCD
_EYE3 = np.eye(3)
_ORTHO_TOL = 1e-6 + 1e-5 * _EYE3  # np.allclose(R^T R, I, atol=1e-6) with its default rtol


def _check_pose(pose: np.ndarray, what: str) -> np.ndarray:
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise ValueError(f"{what}: expected a finite (4, 4) rigid transform, got shape {pose.shape}")
    r = pose[:3, :3]
    # max |R^T R - I| and the determinant's sign, without allclose's per-call overhead (this
    # runs for every pose of every frame of the judge's sweeps)
    if not (np.abs(r.T @ r - _EYE3) <= _ORTHO_TOL).all() or np.linalg.det(r) < 0:
        raise ValueError(f"{what}: rotation block is not a proper rotation (no scale/shear allowed)")
    return pose


def _fcl_transform(pose: np.ndarray) -> fcl.Transform:
    return fcl.Transform(pose[:3, :3], pose[:3, 3])


def _fcl_convex(vertices: np.ndarray, faces: np.ndarray) -> fcl.Convex:
    flat = np.hstack([np.full((len(faces), 1), 3, dtype=np.int64), faces]).ravel()
    return fcl.Convex(np.ascontiguousarray(vertices, np.float64), len(faces), flat)


def _fcl_bvh(vertices: np.ndarray, faces: np.ndarray) -> fcl.BVHModel:
    bvh = fcl.BVHModel()
    bvh.beginModel(len(vertices), len(faces))
    bvh.addSubModel(np.ascontiguousarray(vertices, np.float64), np.ascontiguousarray(faces, np.int64))
    bvh.endModel()
    return bvh


@dataclass(eq=False)
class ConvexSet:
    """Convex hulls of one rigid object in its own frame, with a current pose.

    Attributes:
        hull_vertices: per hull, (n_i, 3) float64 vertices in the object frame (m).
        hull_faces: per hull, (m_i, 3) int64 outward-oriented triangles.
        name: object name (used by :class:`CollisionWorld`).
        pose: (4, 4) float64 object-to-world rigid transform.
    """

    hull_vertices: list[np.ndarray]
    hull_faces: list[np.ndarray]
    name: str = "object"
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    convex: list[fcl.Convex] = field(init=False, repr=False)
    bvh: list[fcl.BVHModel] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if len(self.hull_vertices) == 0 or len(self.hull_vertices) != len(self.hull_faces):
            raise MeshError(f"{self.name}: expected >= 1 hull with matching vertices and faces")
        self.hull_vertices = [np.asarray(v, dtype=np.float64).reshape(-1, 3) for v in self.hull_vertices]
        self.hull_faces = [np.asarray(f, dtype=np.int64).reshape(-1, 3) for f in self.hull_faces]
        for i, v in enumerate(self.hull_vertices):
            if len(v) < 4 or not np.all(np.isfinite(v)):
                raise MeshError(f"{self.name}: hull {i} needs >= 4 finite vertices, got {len(v)}")
        self.pose = _check_pose(self.pose, f"{self.name}.pose")
        self.convex = [_fcl_convex(v, f) for v, f in zip(self.hull_vertices, self.hull_faces)]
        self.bvh = [_fcl_bvh(v, f) for v, f in zip(self.hull_vertices, self.hull_faces)]
        # bounding sphere per hull (object frame) for cheap pair culling
        self._centres = np.array([v.mean(axis=0) for v in self.hull_vertices])
        self._radii = np.array(
            [np.linalg.norm(v - c, axis=1).max() for v, c in zip(self.hull_vertices, self._centres)]
        )

    @classmethod
    def from_hulls(
        cls, hulls: list[trimesh.Trimesh], name: str = "object", pose: np.ndarray | None = None
    ) -> "ConvexSet":
        """Build from convex ``trimesh.Trimesh`` hulls (each is re-hulled to be safe)."""
        verts, faces = [], []
        for h in hulls:
            hull = trimesh.convex.convex_hull(np.asarray(h.vertices))
            verts.append(np.asarray(hull.vertices))
            faces.append(np.asarray(hull.faces))
        return cls(verts, faces, name=name, pose=np.eye(4) if pose is None else pose)

    @classmethod
    def from_mesh(
        cls, mesh: trimesh.Trimesh, name: str = "object", pose: np.ndarray | None = None, **coacd_kwargs
    ) -> "ConvexSet":
        """Decompose ``mesh`` with CoACD (cached) and build the set."""
        from photohoi_bench.geometry.convex import convex_decomposition

        hulls = convex_decomposition(mesh, name=name, **coacd_kwargs)
        return cls.from_hulls(hulls, name=name, pose=pose)

    def __len__(self) -> int:
        return len(self.hull_vertices)

    def set_pose(self, pose: np.ndarray) -> None:
        self.pose = _check_pose(pose, f"{self.name}.pose")

    def world_vertices(self, i: int, pose: np.ndarray | None = None) -> np.ndarray:
        """(n_i, 3) vertices of hull ``i`` in the world frame."""
        p = self.pose if pose is None else pose
        return self.hull_vertices[i] @ p[:3, :3].T + p[:3, 3]

    def _world_spheres(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._centres @ pose[:3, :3].T + pose[:3, 3], self._radii


def _pose_or_own(s: ConvexSet, pose: np.ndarray | None, what: str) -> np.ndarray:
    return s.pose if pose is None else _check_pose(pose, what)


def _hull_pairs(
    a: ConvexSet, pa: np.ndarray, b: ConvexSet, pb: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All hull index pairs (i, j) and the lower bound on their distance from bounding spheres."""
    ca, ra = a._world_spheres(pa)
    cb, rb = b._world_spheres(pb)
    gap = np.linalg.norm(ca[:, None] - cb[None], axis=2) - ra[:, None] - rb[None]
    i, j = np.meshgrid(np.arange(len(a)), np.arange(len(b)), indexing="ij")
    return i.ravel(), j.ravel(), gap.ravel()


def _collide_pair(a: ConvexSet, i: int, ta: fcl.Transform, b: ConvexSet, j: int, tb: fcl.Transform) -> bool:
    oa = fcl.CollisionObject(a.convex[i], ta)
    ob = fcl.CollisionObject(b.convex[j], tb)
    req = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False, gjk_solver_type=_SOLVER)
    return bool(fcl.collide(oa, ob, req, fcl.CollisionResult()))


def in_collision(
    a: ConvexSet, pose_a: np.ndarray | None, b: ConvexSet, pose_b: np.ndarray | None
) -> bool:
    """Whether the objects overlap or touch (any hull pair). ``None`` pose = the set's own."""
    pa = _pose_or_own(a, pose_a, "pose_a")
    pb = _pose_or_own(b, pose_b, "pose_b")
    ta, tb = _fcl_transform(pa), _fcl_transform(pb)
    ii, jj, gap = _hull_pairs(a, pa, b, pb)
    for i, j in zip(ii[gap <= 0], jj[gap <= 0]):
        if _collide_pair(a, int(i), ta, b, int(j), tb):
            return True
    return False


def distance(
    a: ConvexSet, pose_a: np.ndarray | None, b: ConvexSet, pose_b: np.ndarray | None
) -> float:
    """Minimum distance (m) between the hull unions; 0 when touching or overlapping."""
    pa = _pose_or_own(a, pose_a, "pose_a")
    pb = _pose_or_own(b, pose_b, "pose_b")
    if in_collision(a, pa, b, pb):
        return 0.0
    ta, tb = _fcl_transform(pa), _fcl_transform(pb)
    ii, jj, gap = _hull_pairs(a, pa, b, pb)
    best = np.inf
    for k in np.argsort(gap):
        if gap[k] >= best:  # remaining pairs cannot be closer
            break
        oa = fcl.CollisionObject(a.bvh[int(ii[k])], ta)
        ob = fcl.CollisionObject(b.bvh[int(jj[k])], tb)
        d = fcl.distance(oa, ob, fcl.DistanceRequest(), fcl.DistanceResult())
        best = min(best, max(float(d), 0.0))
    return float(best)


def convex_pair_depth(va: np.ndarray, vb: np.ndarray) -> tuple[float, np.ndarray]:
    """Exact penetration depth of two convex polytopes given by world vertices (n, 3), (m, 3).

    Returns (depth, direction): translating B by ``depth * direction`` separates them (depth 0
    and a zero direction when they are disjoint or only touch). The Minkowski difference
    ``A - B`` contains the origin iff they overlap; the depth is the distance from the origin to
    its nearest facet plane. Cost: qhull on ``n * m`` points, about 5 ms for two 128-vertex
    hulls (CoACD's ``max_ch_vertex`` default here) and about 1.5 s for two 642-vertex hulls.
    """
    diff = (va[:, None, :] - vb[None, :, :]).reshape(-1, 3)
    try:
        hull = ConvexHull(diff)
    except QhullError:  # flat input: no interior, no depth
        return 0.0, np.zeros(3)
    offsets = hull.equations[:, 3]  # n . x + offset <= 0 inside; origin distance = -offset
    k = int(np.argmax(offsets))
    depth = -float(offsets[k])
    if depth <= 0:
        return 0.0, np.zeros(3)
    # translating B by t shifts A - B by -t: t = depth * (outward facet normal) puts the origin
    # on that facet
    return depth, hull.equations[k, :3].copy()


def penetration_depth(
    a: ConvexSet, pose_a: np.ndarray | None, b: ConvexSet, pose_b: np.ndarray | None
) -> float:
    """Largest exact penetration depth (m) over colliding hull pairs; 0 when disjoint."""
    pa = _pose_or_own(a, pose_a, "pose_a")
    pb = _pose_or_own(b, pose_b, "pose_b")
    ta, tb = _fcl_transform(pa), _fcl_transform(pb)
    ii, jj, gap = _hull_pairs(a, pa, b, pb)
    best = 0.0
    for i, j in zip(ii[gap <= 0], jj[gap <= 0]):
        i, j = int(i), int(j)
        if not _collide_pair(a, i, ta, b, j, tb):
            continue
        depth, _ = convex_pair_depth(a.world_vertices(i, pa), b.world_vertices(j, pb))
        best = max(best, depth)
    return best


class CollisionWorld:
    """Many named :class:`ConvexSet` objects in one fcl dynamic AABB tree (broadphase)."""

    def __init__(self) -> None:
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        self._objects: dict[str, list[fcl.CollisionObject]] = {}
        self._sets: dict[str, ConvexSet] = {}
        self._owner: dict[int, str] = {}  # id of an fcl geometry -> object name
        self._geoms: dict[str, list[fcl.Convex]] = {}  # kept alive so the ids stay unique
        self._dirty = True

    def __contains__(self, name: str) -> bool:
        return name in self._objects

    @property
    def names(self) -> list[str]:
        return list(self._objects)

    def add(self, obj: ConvexSet, pose: np.ndarray | None = None, name: str | None = None) -> None:
        """Register ``obj`` under ``name`` (default ``obj.name``) at ``pose`` (default its own)."""
        name = obj.name if name is None else name
        if name in self._objects:
            raise KeyError(f"CollisionWorld: an object named {name!r} is already registered")
        pose = _pose_or_own(obj, pose, f"{name}.pose")
        tf = _fcl_transform(pose)
        # fresh geometries per registration: the owner lookup goes by geometry identity
        geoms = [_fcl_convex(v, f) for v, f in zip(obj.hull_vertices, obj.hull_faces)]
        objs = [fcl.CollisionObject(g, tf) for g in geoms]
        for g in geoms:
            self._owner[id(g)] = name
        self._objects[name] = objs
        self._sets[name] = obj
        self._geoms[name] = geoms
        self._manager.registerObjects(objs)
        self._dirty = True

    def remove(self, name: str) -> None:
        if name not in self._objects:
            raise KeyError(f"CollisionWorld: no object named {name!r}; have {self.names}")
        for o in self._objects.pop(name):
            self._manager.unregisterObject(o)
        for g in self._geoms.pop(name):
            self._owner.pop(id(g), None)
        self._sets.pop(name)
        self._dirty = True

    def set_pose(self, name: str, pose: np.ndarray) -> None:
        if name not in self._objects:
            raise KeyError(f"CollisionWorld: no object named {name!r}; have {self.names}")
        tf = _fcl_transform(_check_pose(pose, f"{name}.pose"))
        for o in self._objects[name]:
            o.setTransform(tf)
        self._dirty = True

    def colliding_pairs(self) -> list[tuple[str, str]]:
        """Sorted, de-duplicated ``(name_a, name_b)`` pairs (``name_a < name_b``) that collide."""
        if self._dirty:
            self._manager.update()
            self._dirty = False
        n_hulls = sum(len(v) for v in self._objects.values())
        req = fcl.CollisionRequest(
            num_max_contacts=max(1, n_hulls * n_hulls), enable_contact=False, gjk_solver_type=_SOLVER
        )
        data = fcl.CollisionData(request=req)
        self._manager.collide(data, fcl.defaultCollisionCallback)
        pairs = set()
        for c in data.result.contacts:
            na, nb = self._owner.get(id(c.o1)), self._owner.get(id(c.o2))
            if na is None or nb is None or na == nb:
                continue
            pairs.add((min(na, nb), max(na, nb)))
        return sorted(pairs)
