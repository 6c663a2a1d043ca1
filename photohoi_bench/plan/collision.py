"""The planner's view of the recovered scene: convex hulls per object, the support plane, and
collision checks of a moving object, pose by pose and swept along a continuous motion.

Geometry. Every scene object becomes a :class:`Body`: its convex hulls in the object frame with
the scale folded in (fcl poses are rigid), its world pose, its world mesh and anchors.
Receptacles (mug, cup, bowl, plate, tray, bin, ...: anything with a cavity or a support surface)
are decomposed with CoACD (:data:`PLANNER_COACD`, cached on disk by
:func:`~photohoi_bench.geometry.convex.convex_decomposition`) so that their cavity stays free;
every other object is its single convex hull (conservative). The support (the table) is not an
fcl body: it is the plane of Eq. support_plane, and "the object penetrates the support" is "a
hull vertex lies more than :data:`SUPPORT_PENETRATION_TOL_M` below it".

Pose check (:meth:`PlanningScene.pose_collisions`): fcl GJK on hull pairs after a bounding-sphere
cull. The goal the object comes to rest on/in is checked on its exact mesh instead (its hulls
bulge into a curved cavity), with the object raised by :data:`RESTING_CONTACT_TOL_M` along the
support normal: resting contact with it is allowed, any lateral overlap is not.

Swept check (:meth:`PlanningScene.sweep_collisions`): the frames, plus sub-frame samples on the
same continuous curve. Between two samples every point of the object moves at most
``|dp| + r_max * |dtheta|`` (r_max: the object's radius about its origin). An interval is safe
without sub-samples when that bound is below the clearance lower bound at its start (bounding
sphere gaps: conservative advancement); otherwise it is sampled at the step
``SWEEP_STEP_FRACTION * min(thinnest obstacle hull, thinnest moving hull)``, at least
:data:`MIN_SWEEP_STEP_M`, so that an obstacle thinner than a frame's displacement cannot slip
between samples.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass, field

import fcl
import numpy as np
import trimesh

from photohoi_bench.core.types import Scene, SceneObject, SupportSurface
from photohoi_bench.geometry.collision import ConvexSet
from photohoi_bench.plan.trajectory import PathCurve

logger = logging.getLogger(__name__)

__all__ = ["Body", "PlanningScene", "Collision", "PLANNER_COACD", "hull_min_width", "hulls_collide"]

#: CoACD settings of the planner's receptacle hulls (coarser and faster than the physics ones)
PLANNER_COACD = dict(threshold=0.08, max_convex_hull=16, resolution=300, mcts_nodes=10, mcts_iterations=40, mcts_max_depth=2)
#: allowed penetration of the support plane (m): numerical slack of resting poses
SUPPORT_PENETRATION_TOL_M = 5e-4
#: resting contact with the goal: the goal is checked with the object raised this much (m)
RESTING_CONTACT_TOL_M = 3e-3
#: sub-frame step as a fraction of the thinnest hull width
SWEEP_STEP_FRACTION = 0.5
#: smallest sub-frame step (m), bounding the cost near very thin hulls
MIN_SWEEP_STEP_M = 1e-3
#: safety factor on the chord-based displacement bound of a frame interval
DISPLACEMENT_SAFETY = 1.25


_GJK = fcl.GJKSolverType.GST_LIBCCD


def hulls_collide(a: ConvexSet, pose_a: np.ndarray, b: ConvexSet, pose_b: np.ndarray) -> bool:
    """Whether two hull sets at rigid poses (4, 4) overlap or touch (fcl GJK after a sphere cull).

    Same answer as :func:`photohoi_bench.geometry.collision.in_collision`, without its pose
    validation (the planner builds its poses from orthonormal rotations), which dominated the
    cost of a planning query.
    """
    ca = a._centres @ pose_a[:3, :3].T + pose_a[:3, 3]
    cb = b._centres @ pose_b[:3, :3].T + pose_b[:3, 3]
    gap = np.linalg.norm(ca[:, None] - cb[None], axis=2) - a._radii[:, None] - b._radii[None]
    ii, jj = np.nonzero(gap <= 0)
    if len(ii) == 0:
        return False
    ta = fcl.Transform(pose_a[:3, :3], pose_a[:3, 3])
    tb = fcl.Transform(pose_b[:3, :3], pose_b[:3, 3])
    req = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False, gjk_solver_type=_GJK)
    for i, j in zip(ii[np.argsort(gap[ii, jj])], jj[np.argsort(gap[ii, jj])]):
        if fcl.collide(fcl.CollisionObject(a.convex[int(i)], ta), fcl.CollisionObject(b.convex[int(j)], tb), req, fcl.CollisionResult()):
            return True
    return False


def hull_min_width(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Minimum width (m) of a convex hull over its face normals. vertices (V, 3), faces (F, 3)."""
    v = np.asarray(vertices)
    tri = v[np.asarray(faces)]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    n = n[norm > 1e-12] / norm[norm > 1e-12, None]
    proj = v @ n.T
    return float((proj.max(axis=0) - proj.min(axis=0)).min())


@functools.lru_cache(maxsize=128)
def _canonical_hulls(object_id: str, params_key: tuple, cache_dir: str | None) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    from photohoi_bench.geometry.convex import convex_decomposition
    from photohoi_bench.objects import build_object, get_object

    geo = build_object(object_id, dict(params_key))
    model = get_object(object_id)
    if model.receptacle:
        hulls = convex_decomposition(geo.mesh, cache_dir=cache_dir, name=object_id, **PLANNER_COACD)
    else:
        hulls = [geo.mesh.convex_hull]
    return tuple((np.asarray(h.vertices, dtype=np.float64), np.asarray(h.faces, dtype=np.int64)) for h in hulls)


@dataclass(eq=False)
class Body:
    """One rigid object for planning.

    ``hulls``: ConvexSet in the *scaled* object frame (x_world = R x + t); ``pose`` (4, 4) rigid;
    ``mesh``: world-frame trimesh; ``local_vertices``: (V, 3) scaled object-frame mesh vertices;
    ``anchors``: name -> (3,) scaled object-frame points; ``min_width``: thinnest hull (m);
    ``radius``: max distance of a hull vertex from the object origin (m).
    """

    name: str
    hulls: ConvexSet
    pose: np.ndarray
    mesh: trimesh.Trimesh
    local_vertices: np.ndarray
    anchors: dict[str, np.ndarray] = field(default_factory=dict)
    object_id: str = ""
    receptacle: bool = False
    placement_relations: tuple[str, ...] = ()
    keep_upright: bool = False
    min_width: float = 0.0
    radius: float = 0.0
    cache: dict = field(default_factory=dict, repr=False)  # derived planning data (footprint, cavity)

    @property
    def hull_points(self) -> np.ndarray:
        """(N, 3) all hull vertices in the object frame."""
        return np.vstack(self.hulls.hull_vertices)

    def halfspaces(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per hull (normals (K, 3), offsets (K,)) with n . x <= d inside, object frame."""
        if "halfspaces" not in self.cache:
            out = []
            for v, f in zip(self.hulls.hull_vertices, self.hulls.hull_faces):
                tri = v[f]
                n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
                norm = np.linalg.norm(n, axis=1)
                keep = norm > 1e-12
                n = n[keep] / norm[keep, None]
                out.append((n, np.einsum("ij,ij->i", n, tri[keep, 0])))
            self.cache["halfspaces"] = out
        return self.cache["halfspaces"]

    def world_hull_points(self, pose: np.ndarray | None = None) -> np.ndarray:
        p = self.pose if pose is None else pose
        return self.hull_points @ p[:3, :3].T + p[:3, 3]


def body_from_object(obj: SceneObject, cache_dir: str | None = None) -> Body:
    """Build the planning body of a scene object (hulls cached on disk and in memory)."""
    from photohoi_bench.objects import build_object, get_object

    s = obj.pose.scale
    hulls = _canonical_hulls(obj.object_id, tuple(sorted(obj.params.items())), None if cache_dir is None else str(cache_dir))
    verts = [v * s for v, _ in hulls]
    faces = [f for _, f in hulls]
    pose = obj.pose.rigid.matrix
    cs = ConvexSet(verts, faces, name=obj.instance_id, pose=pose)
    geo = build_object(obj.object_id, obj.params)
    model = get_object(obj.object_id)
    local = np.asarray(geo.mesh.vertices) * s
    mesh = trimesh.Trimesh(local @ pose[:3, :3].T + pose[:3, 3], geo.mesh.faces, process=False)
    return Body(
        name=obj.instance_id,
        hulls=cs,
        pose=pose,
        mesh=mesh,
        local_vertices=local,
        anchors={k: np.asarray(v) * s for k, v in geo.anchors.items()},
        object_id=obj.object_id,
        receptacle=model.receptacle,
        placement_relations=tuple(model.placement_relations),
        keep_upright=model.keep_upright,
        min_width=min(hull_min_width(v, f) for v, f in zip(verts, faces)),
        radius=float(np.linalg.norm(np.vstack(verts), axis=1).max()),
    )


def body_from_hulls(name: str, hulls: list[trimesh.Trimesh]) -> Body:
    """An extra obstacle (tests, user geometry) from world-frame convex hulls (identity pose)."""
    cs = ConvexSet.from_hulls(hulls, name=name)
    mesh = trimesh.util.concatenate([h.copy() for h in hulls])
    verts = np.vstack(cs.hull_vertices)
    return Body(
        name=name,
        hulls=cs,
        pose=np.eye(4),
        mesh=mesh,
        local_vertices=np.asarray(mesh.vertices),
        min_width=min(hull_min_width(v, f) for v, f in zip(cs.hull_vertices, cs.hull_faces)),
        radius=float(np.linalg.norm(verts, axis=1).max()),
    )


@dataclass(frozen=True)
class Collision:
    """A collision found by a check: the other body (or the support) and the fractional frame."""

    other: str
    frame: float


class PlanningScene:
    """Bodies of a recovered scene plus its support plane (normal ``up``, top at ``plane_point``)."""

    def __init__(self, support: SupportSurface, bodies: dict[str, Body]) -> None:
        self.support = support
        self.bodies = dict(bodies)
        self.up = np.asarray(support.normal, dtype=np.float64)
        self.plane_point = support.plane_point

    @classmethod
    def from_scene(cls, scene: Scene, cache_dir: str | None = None) -> PlanningScene:
        return cls(scene.support, {o.instance_id: body_from_object(o, cache_dir) for o in scene.objects})

    def add_obstacle(self, name: str, hulls: list[trimesh.Trimesh]) -> Body:
        """Add a static obstacle given by world-frame convex hulls."""
        if name in self.bodies:
            raise KeyError(f"PlanningScene: a body named {name!r} exists already")
        body = body_from_hulls(name, hulls)
        self.bodies[name] = body
        return body

    def height_above_support(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) -> (N,) signed distance to the support plane (Eq. support_plane)."""
        return (np.asarray(points) - self.plane_point) @ self.up

    def others(self, moving: str, ignore: tuple[str, ...] = ()) -> list[Body]:
        return [b for n, b in self.bodies.items() if n != moving and n not in ignore]

    # -- pose checks -------------------------------------------------------------------------
    def pose_collisions(
        self, moving: Body, pose: np.ndarray, *, resting_on: str | None = None, ignore: tuple[str, ...] = (), first_only: bool = True
    ) -> list[str]:
        """Names of what the moving body at ``pose`` (4, 4) collides with ("support" for the table)."""
        hits: list[str] = []
        pts = moving.world_hull_points(pose)
        if self.height_above_support(pts).min() < -SUPPORT_PENETRATION_TOL_M:
            hits.append("support")
            if first_only:
                return hits
        centre = pose[:3, 3]
        for other in self.others(moving.name, ignore):
            if np.linalg.norm(centre - other.pose[:3, 3]) > moving.radius + other.radius:
                continue
            if other.name == resting_on:
                if self._resting_contact_violated(moving, pose, other):
                    hits.append(other.name)
                    if first_only:
                        return hits
                continue
            if hulls_collide(moving.hulls, pose, other.hulls, other.pose):
                hits.append(other.name)
                if first_only:
                    return hits
        return hits

    def _resting_contact_violated(self, moving: Body, pose: np.ndarray, goal: Body) -> bool:
        """Penetration of the goal the object rests on/in, on the goal's exact mesh.

        The goal's CoACD hulls bulge into curved cavities (a bowl) by up to the decomposition
        threshold, so resting contact is judged on its mesh: no moving hull vertex, raised by
        RESTING_CONTACT_TOL_M, lies inside the goal's mesh, and no goal mesh vertex, lowered by
        it, lies inside a moving hull.
        """
        tol = RESTING_CONTACT_TOL_M * self.up
        pts = moving.world_hull_points(pose) + tol
        lo, hi = goal.mesh.bounds
        near = np.all((pts >= lo) & (pts <= hi), axis=1)
        if np.any(near) and np.any(goal.mesh.ray.contains_points(pts[near])):
            return True
        verts = np.asarray(goal.mesh.vertices) - tol
        q = (verts - pose[:3, 3]) @ pose[:3, :3]  # into the moving object's frame
        blo, bhi = moving.hull_points.min(axis=0), moving.hull_points.max(axis=0)
        q = q[np.all((q >= blo) & (q <= bhi), axis=1)]
        if len(q) == 0:
            return False
        for normals, offsets in moving.halfspaces():
            if np.any(np.all(q @ normals.T <= offsets - 1e-9, axis=1)):
                return True
        return False

    def clearance_lower_bound(self, moving: Body, pose: np.ndarray, obstacles: list[Body]) -> float:
        """A lower bound (m, >= 0) on the distance of the moving body to ``obstacles`` (hull spheres)."""
        if not obstacles:
            return np.inf
        cm, rm = moving.hulls._world_spheres(pose)
        best = np.inf
        for other in obstacles:
            co, ro = other.hulls._world_spheres(other.pose)
            gap = np.linalg.norm(cm[:, None] - co[None], axis=2) - rm[:, None] - ro[None]
            best = min(best, float(gap.min()))
        return max(best, 0.0)

    # -- swept checks ------------------------------------------------------------------------
    def sweep_step(self, moving: Body, obstacles: list[Body]) -> float:
        """Sub-frame step (m of point displacement) from the thinnest hull widths."""
        widths = [moving.min_width] + [b.min_width for b in obstacles]
        return max(MIN_SWEEP_STEP_M, SWEEP_STEP_FRACTION * min(widths))

    def sweep_collisions(
        self,
        moving: Body,
        curve: PathCurve,
        *,
        resting_on: str | None = None,
        ignore: tuple[str, ...] = (),
        skip_start: bool = True,
    ) -> Collision | None:
        """The first collision of the moving body along ``curve`` (frames + sub-frame samples), or None.

        ``skip_start``: the start pose is the recovered one and is not checked (it touches the
        support and, when the scene is tight, its neighbours).
        """
        obstacles = self.others(moving.name, ignore)
        step = self.sweep_step(moving, obstacles)
        s_frames = np.arange(curve.num_frames, dtype=np.float64)
        pos = curve.positions_at(s_frames)
        rot = curve.rotations_at(s_frames)
        # per-interval bound on any point's displacement
        dp = np.linalg.norm(np.diff(pos, axis=0), axis=1)
        rel = np.einsum("nji,njk->nik", rot[:-1], rot[1:])
        dtheta = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0))
        disp = DISPLACEMENT_SAFETY * (dp + moving.radius * dtheta)
        # a start that rests in contact: leave it before checking (first frames are skipped while
        # they stay within the resting tolerance of the start)
        start_frame = 1 if skip_start else 0

        def check(s: float, p: np.ndarray, r: np.ndarray) -> Collision | None:
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = r, p
            hits = self.pose_collisions(moving, pose, resting_on=resting_on, ignore=ignore)
            return Collision(hits[0], s) if hits else None

        for k in range(start_frame, curve.num_frames):
            hit = check(float(k), pos[k], rot[k])
            if hit is not None and not (skip_start and self._start_contact(moving, pos, rot, k)):
                return hit
            if k == curve.num_frames - 1:
                break
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = rot[k], pos[k]
            if disp[k] <= self.clearance_lower_bound(moving, pose, obstacles):
                continue
            n_sub = int(np.ceil(disp[k] / step))
            if n_sub <= 1:
                continue
            s_sub = k + np.arange(1, n_sub) / n_sub
            p_sub, r_sub = curve.positions_at(s_sub), curve.rotations_at(s_sub)
            for s, p, r in zip(s_sub, p_sub, r_sub):
                hit = check(float(s), p, r)
                if hit is not None and not (skip_start and self._start_contact(moving, pos, rot, k)):
                    return hit
        return None

    def _start_contact(self, moving: Body, pos: np.ndarray, rot: np.ndarray, k: int) -> bool:
        """Whether frame k is still within resting-contact distance of the start pose."""
        return bool(np.linalg.norm(pos[k] - pos[0]) <= RESTING_CONTACT_TOL_M)
