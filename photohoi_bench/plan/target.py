"""Start and target poses of the interaction object (paper Eq. object_initial_target_pose).

``T_0 = ObjPose(S, o_int)`` is the recovered pose; ``T_1 = TargetPose(S, o_int, o_goal, r)`` is
found in three steps:

1. **Nominal position** from the goal and the relation (:func:`nominal_position`):

   - ``on``: over the goal's top-surface centre (its ``cavity_floor`` anchor, else its bbox centre);
   - ``in``: over the centre of the goal's cavity (``cavity_floor``);
   - ``next_to``: beside the goal on the side facing the object's start, footprints
     :data:`NEXT_TO_GAP_M` apart;
   - ``left_of`` / ``right_of`` / ``in_front_of`` / ``behind``: beside the goal along the camera's
     right / forward axis projected onto the support plane (front = towards the camera),
     footprints :data:`DIRECTIONAL_GAP_M` apart;
   - ``lifted`` (pick up): :data:`LIFT_HEIGHT_M` above the start along the support normal;
   - ``push``: the relation's position, resting on the support (the object slides).

2. **Support adjustment**: the object rests on whatever lies under its hull vertices, the goal's
   surface (ray cast from above: a cavity floor, a plate top, a rim) or the support plane
   (:func:`rest_height`), so it neither floats nor penetrates.

3. **Collision-free placement**: candidates on rings of :data:`CANDIDATE_RING_STEP_M` around the
   nominal position (nearest first) and the orientation candidates below are tried until one is
   collision-free, on the table, and satisfies the relation (:func:`relation_holds`).

Orientation rules: the target keeps the start rotation (so an upright cup or bottle stays
upright and every object keeps its yaw), unless the relation needs another: for ``in``, yaw
offsets of :data:`YAW_STEP_DEG` are tried (a long object aligned with a bin's diagonal), and
if the object still does not fit through the cavity opening and is not a keep-upright object it
is stood up with its long (canonical x) axis along the support normal, working end up (a spoon
in a mug).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from photohoi_bench.core.errors import PlanningError
from photohoi_bench.core.types import Camera, RigidPose, Scene, TaskSpec
from photohoi_bench.plan.collision import RESTING_CONTACT_TOL_M, Body, PlanningScene

logger = logging.getLogger(__name__)

__all__ = [
    "TargetPose",
    "object_start_pose",
    "target_pose",
    "nominal_position",
    "rest_height",
    "relation_holds",
    "camera_directions",
    "LIFT_HEIGHT_M",
]

#: pick up / lift: held height above the start (m)
LIFT_HEIGHT_M = 0.15
#: next_to: gap between the footprints (m)
NEXT_TO_GAP_M = 0.03
#: left/right/front/behind: gap between the footprints along the direction (m)
DIRECTIONAL_GAP_M = 0.04
#: next_to holds up to this footprint gap (m)
NEXT_TO_MAX_GAP_M = 0.12
#: directional relations hold within this angle of the direction (deg)
DIRECTIONAL_CONE_DEG = 60.0
#: candidate rings: radial step (m), count, samples per ring
CANDIDATE_RING_STEP_M = 0.015
CANDIDATE_RINGS = 12
CANDIDATE_PER_RING = 12
#: yaw offsets tried for "in" (deg)
YAW_STEP_DEG = 15.0
#: clearance between an object and the cavity wall at the opening (m)
CAVITY_MARGIN_M = 0.002
#: margin from the table edge (m)
TABLE_EDGE_MARGIN_M = 0.01
#: raise steps tried when only the goal's (bulging) hulls block a resting pose (m)
REST_RAISE_STEPS_M = (0.001, 0.002, 0.004, 0.006)
#: "on": the object's footprint may be at most this many times the goal's footprint area
GOAL_AREA_RATIO = 2.0
#: cavity opening rays
CAVITY_RAYS = 36

_UP_RELATIONS = ("on", "in")
_DIRECTIONAL = ("left_of", "right_of", "in_front_of", "behind")


@dataclass(frozen=True)
class TargetPose:
    """The support-adjusted target pose T_1 = (R_1, t_1) and how it was found.

    ``resting_on``: the goal it rests on/in (None: the support or held in the air);
    ``nominal``: (3,) the nominal position before the collision-free search; ``candidates_tried``.
    """

    rotation_matrix: np.ndarray
    translation: np.ndarray
    relation: str
    resting_on: str | None
    nominal: np.ndarray
    candidates_tried: int
    orientation_rule: str

    @property
    def matrix(self) -> np.ndarray:
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = self.rotation_matrix, self.translation
        return m

    @property
    def pose(self) -> RigidPose:
        return RigidPose(self.rotation_matrix, self.translation)

    def to_dict(self) -> dict:
        return {
            "translation": self.translation.tolist(),
            "rotation_matrix": self.rotation_matrix.tolist(),
            "relation": self.relation,
            "resting_on": self.resting_on,
            "nominal": self.nominal.tolist(),
            "candidates_tried": self.candidates_tried,
            "orientation_rule": self.orientation_rule,
        }


def object_start_pose(scene: Scene, instance_id: str) -> RigidPose:
    """T_0 = ObjPose(S, o_int) (Eq. object_initial_target_pose): the recovered rigid pose."""
    return scene.object(instance_id).pose.rigid


def camera_directions(camera: Camera, up: np.ndarray) -> dict[str, np.ndarray]:
    """Unit directions in the support plane for the camera-frame relations: name -> (3,)."""
    up = np.asarray(up, dtype=np.float64)

    def flat(v):
        v = v - np.dot(v, up) * up
        return v / np.linalg.norm(v)

    right = flat(camera.pose.rotation_matrix[:, 0])
    forward = flat(camera.pose.rotation_matrix[:, 2])
    return {"right_of": right, "left_of": -right, "behind": forward, "in_front_of": -forward}


def _support_fn(points: np.ndarray, origin: np.ndarray, d: np.ndarray) -> float:
    """max_k (p_k - origin) . d for (N, 3) points: the extent along d (m)."""
    return float(((points - origin) @ d).max())


def _rot_about(axis: np.ndarray, angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def rest_height(pscene: PlanningScene, moving: Body, rotation: np.ndarray, xy_position: np.ndarray, goal: Body | None) -> float:
    """Height (along up) of the origin at which the object rests on the goal or the support.

    rotation (3, 3), xy_position (3,) (its component along ``up`` is ignored). Each hull vertex
    drops along -up onto the goal's mesh (first hit from above) or the support plane; the origin
    height is ``max_k (surface_k - offset_k)``.
    """
    up = pscene.up
    local = moving.hull_points @ rotation.T
    base = np.asarray(xy_position, dtype=np.float64)
    base = base - np.dot(base - pscene.plane_point, up) * up  # onto the plane
    pts = base + local - np.outer(local @ up, up)  # vertex footprints on the plane
    surface = np.zeros(len(pts))  # heights above the plane
    if goal is not None:
        top = float(pscene.height_above_support(goal.mesh.vertices).max()) + 0.05
        origins = pts + top * up
        dirs = np.tile(-up, (len(pts), 1))
        locs, idx, _ = goal.mesh.ray.intersects_location(origins, dirs, multiple_hits=False)
        if len(idx):
            surface[idx] = np.maximum(surface[idx], pscene.height_above_support(locs))
    offsets = local @ up
    return float((surface - offsets).max())


def _cavity_radii(pscene: PlanningScene, goal: Body) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Cavity opening of a receptacle: (centre (3,), ray directions (K, 3), inner radii (K,))."""
    if "cavity" not in goal.cache:
        goal.cache["cavity"] = _cavity_rays(pscene, goal)
    return goal.cache["cavity"]


def _cavity_rays(pscene: PlanningScene, goal: Body):
    if "cavity_floor" not in goal.anchors or "rim_top" not in goal.anchors:
        return None
    floor = goal.pose[:3, :3] @ goal.anchors["cavity_floor"] + goal.pose[:3, 3]
    rim = goal.pose[:3, :3] @ goal.anchors["rim_top"] + goal.pose[:3, 3]
    depth = float(np.dot(rim - floor, pscene.up))
    centre = floor + 0.75 * depth * pscene.up
    u = np.cross(pscene.up, [1.0, 0.0, 0.0])
    if np.linalg.norm(u) < 1e-6:
        u = np.cross(pscene.up, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(pscene.up, u)
    ang = np.linspace(0, 2 * np.pi, CAVITY_RAYS, endpoint=False)
    dirs = np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v
    locs, idx, _ = goal.mesh.ray.intersects_location(np.tile(centre, (CAVITY_RAYS, 1)), dirs, multiple_hits=False)
    radii = np.full(CAVITY_RAYS, 0.0)
    radii[idx] = np.linalg.norm(locs - centre, axis=1)
    return centre, dirs, radii


def _fits_cavity(points_xy: np.ndarray, cavity) -> bool:
    """Whether (N, 3) points (on the plane through the cavity centre) lie inside the opening."""
    centre, dirs, radii = cavity
    q = points_xy - centre
    r = np.linalg.norm(q, axis=1)
    ang = np.arctan2(q @ np.cross(_up_of(dirs), dirs[0]), q @ dirs[0])
    step = 2 * np.pi / len(radii)
    f = (np.mod(ang, 2 * np.pi)) / step
    k0 = np.floor(f).astype(int) % len(radii)
    k1 = (k0 + 1) % len(radii)
    lim = np.minimum(radii[k0], radii[k1])  # conservative between two rays
    return bool(np.all(r <= lim - CAVITY_MARGIN_M))


def _up_of(dirs: np.ndarray) -> np.ndarray:
    n = np.cross(dirs[0], dirs[len(dirs) // 4])
    return n / np.linalg.norm(n)


def _footprint_contains(goal: Body, pscene: PlanningScene, point: np.ndarray) -> bool:
    """Whether ``point`` lies over the goal's footprint (convex hull of its plane projection)."""
    from scipy.spatial import ConvexHull

    basis = _plane_basis(pscene.up)
    eq = goal.cache.get("footprint_halfspaces")
    if eq is None:
        q = (goal.world_hull_points() - pscene.plane_point) @ basis.T
        eq = goal.cache["footprint_halfspaces"] = ConvexHull(q).equations
    q = (np.asarray(point) - pscene.plane_point) @ basis.T
    return bool(np.all(eq[:, :2] @ q + eq[:, 2] <= 1e-9))


def _plane_basis(up: np.ndarray) -> np.ndarray:
    u = np.cross(up, [1.0, 0.0, 0.0])
    if np.linalg.norm(u) < 1e-6:
        u = np.cross(up, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(up, u)])


def _footprint_area(points: np.ndarray, pscene: PlanningScene) -> float:
    from scipy.spatial import ConvexHull

    q = (points - pscene.plane_point) @ _plane_basis(pscene.up).T
    return float(ConvexHull(q).volume)


def nominal_position(
    pscene: PlanningScene, moving: Body, rotation: np.ndarray, task: TaskSpec, camera: Camera
) -> np.ndarray:
    """The nominal target position (3,) of the relation, on the support plane (height ignored)."""
    start = moving.pose[:3, 3]
    up = pscene.up
    if task.relation == "lifted":
        return start + LIFT_HEIGHT_M * up
    goal = pscene.bodies[task.goal_object]
    g_origin = goal.pose[:3, 3]
    if task.relation in _UP_RELATIONS:
        if "cavity_floor" in goal.anchors:
            return goal.pose[:3, :3] @ goal.anchors["cavity_floor"] + g_origin
        return goal.mesh.bounds.mean(axis=0)
    obj_pts = moving.hull_points @ rotation.T  # relative to the object's origin
    goal_pts = goal.world_hull_points()
    if task.relation == "next_to":
        d = start - g_origin
        d = d - np.dot(d, up) * up
        if np.linalg.norm(d) < 1e-6:
            d = camera_directions(camera, up)["right_of"]
        d = d / np.linalg.norm(d)
        gap = NEXT_TO_GAP_M
    else:
        d = camera_directions(camera, up)[task.relation]
        gap = DIRECTIONAL_GAP_M
    dist = _support_fn(goal_pts, g_origin, d) + _support_fn(obj_pts, np.zeros(3), -d) + gap
    return _clamp_to_table(pscene, g_origin + dist * d, obj_pts)


def _clamp_to_table(pscene: PlanningScene, position: np.ndarray, rel_points: np.ndarray) -> np.ndarray:
    """Shift ``position`` (3,) in x, y so that the footprint ``position + rel_points`` lies on the table."""
    sup = pscene.support
    half = sup.size / 2 - TABLE_EDGE_MARGIN_M - 1e-4
    lo = position[:2] + rel_points[:, :2].min(axis=0)
    hi = position[:2] + rel_points[:, :2].max(axis=0)
    shift = np.maximum(sup.center_xy - half - lo, 0.0) + np.minimum(sup.center_xy + half - hi, 0.0)
    out = position.copy()
    out[:2] += shift
    return out


def relation_holds(
    pscene: PlanningScene, moving: Body, pose: np.ndarray, task: TaskSpec, camera: Camera, start_pose: np.ndarray | None = None
) -> bool:
    """Whether the object at ``pose`` (4, 4) satisfies the task's relation geometrically.

    - on: the object's origin is over the goal's footprint and its lowest point rests within
      :data:`~photohoi_bench.plan.collision.RESTING_CONTACT_TOL_M` + 6 mm of the goal's surface,
      above the support;
    - in: every hull vertex is over the cavity opening's plane region and the object's lowest
      point lies below the goal's rim;
    - next_to: footprints do not overlap and are at most :data:`NEXT_TO_MAX_GAP_M` apart
      (gap measured along the centre line);
    - directional: the object's origin lies beyond the goal's footprint along the camera
      direction (footprints may overlap in that direction's extent only if they do not
      collide), within :data:`DIRECTIONAL_CONE_DEG` of it;
    - lifted: the object is >= 0.9 x :data:`LIFT_HEIGHT_M` above its start.
    """
    up = pscene.up
    pts = moving.world_hull_points(pose)
    pos = pose[:3, 3]
    if task.relation == "lifted":
        if start_pose is None:
            start_pose = moving.pose
        return bool(np.dot(pos - start_pose[:3, 3], up) >= 0.9 * LIFT_HEIGHT_M)
    goal = pscene.bodies[task.goal_object]
    g_origin = goal.pose[:3, 3]
    low = float(pscene.height_above_support(pts).min())
    if task.relation == "on":
        if not _footprint_contains(goal, pscene, pos):
            return False
        surf = rest_height(pscene, moving, pose[:3, :3], pos, goal)
        return bool(low > 1e-3 and abs(float(np.dot(pos - pscene.plane_point, up)) - surf) <= RESTING_CONTACT_TOL_M + 0.006)
    if task.relation == "in":
        rim = goal.pose[:3, :3] @ goal.anchors.get("rim_top", goal.mesh.bounds[1] - g_origin) + g_origin
        cavity = _cavity_radii(pscene, goal)
        if cavity is None:
            return False
        centre = cavity[0]
        flat = pts - np.outer((pts - centre) @ up, up)
        return bool(_fits_cavity(flat, (centre, cavity[1], cavity[2] + CAVITY_MARGIN_M)) and low < float(pscene.height_above_support(rim[None])[0]))
    d_vec = pos - g_origin
    d_vec = d_vec - np.dot(d_vec, up) * up
    if task.relation == "next_to":
        d = d_vec / max(np.linalg.norm(d_vec), 1e-9)
        gap = -(_support_fn(goal.world_hull_points(), g_origin, d) + _support_fn(pts, pos, -d)) + np.linalg.norm(d_vec)
        return bool(0.0 <= gap <= NEXT_TO_MAX_GAP_M)
    d = camera_directions(camera, up)[task.relation]
    along = float(np.dot(d_vec, d))
    separated = along >= _support_fn(goal.world_hull_points(), g_origin, d) - 1e-6
    angle = np.degrees(np.arccos(np.clip(along / max(np.linalg.norm(d_vec), 1e-9), -1, 1)))
    return bool(separated and angle <= DIRECTIONAL_CONE_DEG)


def _orientation_candidates(pscene: PlanningScene, moving: Body, task: TaskSpec, goal: Body | None) -> list[tuple[np.ndarray, str]]:
    r0 = moving.pose[:3, :3]
    out = [(r0, "keep start rotation")]
    if task.relation != "in" or task.action == "push":
        return out
    up = pscene.up
    for k in range(1, int(180 / YAW_STEP_DEG)):
        for sign in (1, -1):
            ang = np.radians(sign * k * YAW_STEP_DEG)
            if sign < 0 and k * YAW_STEP_DEG >= 90:
                continue
            out.append((_rot_about(up, ang) @ r0, f"yaw {np.degrees(ang):+.0f} deg to fit the cavity"))
    if not moving.keep_upright:
        # stand up: canonical x (long axis, working end +x) along up, keep the start yaw
        yaw = np.arctan2(r0[1, 0], r0[0, 0])
        stand = _rot_about(up, yaw) @ _rot_about(np.array([0.0, 1.0, 0.0]), -np.pi / 2)
        out.append((stand, "stood up (long axis along the support normal) to fit the cavity"))
    return out


def _ring_offsets(pscene: PlanningScene, rings: int = CANDIDATE_RINGS) -> np.ndarray:
    basis = _plane_basis(pscene.up)
    offs = [np.zeros(3)]
    for k in range(1, rings + 1):
        n = CANDIDATE_PER_RING * (1 + (k - 1) // 3)
        ang = np.linspace(0, 2 * np.pi, n, endpoint=False) + 0.5 * k
        for a in ang:
            offs.append(k * CANDIDATE_RING_STEP_M * (np.cos(a) * basis[0] + np.sin(a) * basis[1]))
    return np.array(offs)


def _on_table(pscene: PlanningScene, pts: np.ndarray) -> bool:
    sup = pscene.support
    lo, hi = pts[:, :2].min(axis=0), pts[:, :2].max(axis=0)
    return sup.contains_xy(lo, TABLE_EDGE_MARGIN_M) and sup.contains_xy(hi, TABLE_EDGE_MARGIN_M)


def target_pose(pscene: PlanningScene, task: TaskSpec, camera: Camera) -> TargetPose:
    """T_1 = TargetPose(S, o_int, o_goal, r) (Eq. object_initial_target_pose); see the module doc.

    Raises:
        PlanningError: ``goal_too_small`` (the object does not fit on/in the goal),
            ``off_support`` (every candidate leaves the table), ``target_occupied`` (every
            candidate that fits collides with another object), ``unsupported_task``.
    """
    if task.relation not in ("on", "in", "next_to", "lifted", *_DIRECTIONAL):
        raise PlanningError(f"relation {task.relation!r} is not plannable", reason="unsupported_task")
    if task.action not in ("place", "pick_up", "push"):
        raise PlanningError(f"action {task.action!r} has no object-trajectory planner", reason="unsupported_task")
    moving = pscene.bodies[task.interaction_object]
    up = pscene.up
    r0 = moving.pose[:3, :3]
    if task.relation == "lifted":
        t1 = moving.pose[:3, 3] + LIFT_HEIGHT_M * up
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = r0, t1
        hits = pscene.pose_collisions(moving, pose)
        if hits:
            raise PlanningError(f"the held pose above {moving.name} collides with {hits[0]}", reason="target_occupied")
        return TargetPose(r0, t1, "lifted", None, t1.copy(), 1, "keep start rotation")
    goal = pscene.bodies[task.goal_object]
    push = task.action == "push"
    if push and task.relation in _UP_RELATIONS:
        raise PlanningError(f"push cannot put {moving.name} {task.relation} {goal.name}", reason="unsupported_task")
    resting_on = goal.name if task.relation in _UP_RELATIONS else None
    cavity = _cavity_radii(pscene, goal) if task.relation == "in" else None
    if task.relation == "in" and cavity is None:
        raise PlanningError(f"{goal.name} has no cavity to put {moving.name} in", reason="goal_too_small")
    if task.relation == "on":
        a_obj = _footprint_area(moving.world_hull_points(), pscene)
        a_goal = _footprint_area(goal.world_hull_points(), pscene)
        if a_obj > GOAL_AREA_RATIO * a_goal:
            raise PlanningError(
                f"{moving.name} (footprint {a_obj * 1e4:.0f} cm^2) is too large to rest on {goal.name} ({a_goal * 1e4:.0f} cm^2)",
                reason="goal_too_small",
            )
    tried = 0
    counts = {"fit": 0, "table": 0, "relation": 0, "collision": 0}
    offsets = _ring_offsets(pscene)
    fitted_any = False
    for rot, rule in _orientation_candidates(pscene, moving, task, goal):
        nominal = nominal_position(pscene, moving, rot, task, camera)
        local = moving.hull_points @ rot.T
        if cavity is not None:
            # the opening test does not depend on the candidate height: check the footprint only
            flat_local = local - np.outer(local @ up, up)
            if not _fits_cavity(cavity[0] + flat_local, cavity):
                counts["fit"] += 1
                continue
        fitted_any = True
        for off in offsets:
            tried += 1
            base = nominal + off
            base = base - np.dot(base - pscene.plane_point, up) * up
            if cavity is not None:
                flat = base + local - np.outer(local @ up, up)
                centre_flat = cavity[0] - np.dot(cavity[0] - pscene.plane_point, up) * up
                if not _fits_cavity(flat - centre_flat + cavity[0], cavity):
                    counts["fit"] += 1
                    continue
            if task.relation == "on" and not _footprint_contains(goal, pscene, base):
                counts["fit"] += 1
                continue
            h = 0.0 if push else rest_height(pscene, moving, rot, base, goal if resting_on else None)
            if push:
                h = float(np.dot(moving.pose[:3, 3] - pscene.plane_point, up))
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = rot, base + h * up
            pts = moving.world_hull_points(pose)
            if not _on_table(pscene, pts):
                counts["table"] += 1
                continue
            if not relation_holds(pscene, moving, pose, task, camera):
                counts["relation"] += 1
                continue
            hits = pscene.pose_collisions(moving, pose, resting_on=resting_on)
            if hits and resting_on is not None and hits == [resting_on]:
                for dz in REST_RAISE_STEPS_M:
                    raised = pose.copy()
                    raised[:3, 3] += dz * up
                    hits = pscene.pose_collisions(moving, raised, resting_on=resting_on)
                    if not hits:
                        pose = raised
                        break
            if hits:
                counts["collision"] += 1
                continue
            logger.debug("target for %s %s %s after %d candidates (%s)", moving.name, task.relation, goal.name, tried, rule)
            return TargetPose(pose[:3, :3].copy(), pose[:3, 3].copy(), task.relation, resting_on, nominal, tried, rule)
    what = f"{moving.name} {task.relation} {goal.name}"
    if not fitted_any or (counts["fit"] and not (counts["collision"] or counts["relation"] or counts["table"])):
        raise PlanningError(f"{moving.name} does not fit {task.relation} {goal.name} in any orientation", reason="goal_too_small")
    if counts["collision"] == 0 and counts["table"] > 0:
        raise PlanningError(f"every candidate placement of {what} leaves the table ({counts})", reason="off_support")
    raise PlanningError(f"no collision-free placement of {what} among {tried} candidates ({counts})", reason="target_occupied")
