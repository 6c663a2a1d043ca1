"""Approach and manipulation (paper Sec. "Hand Motion Synthesis", last two paragraphs).

Shared by PhotoHOI, its ablations and the baseline re-implementations, so that they differ only
in the grasp they synthesise. Given the terminal grasp (wrist rotation and position, articulation;
world frame, at the object's pose at the start of the planned trajectory):

1. **Initial hand pose in free space**: the start wrist position backs off ``start_distance``
   from the pre-grasp along the palm normal and rises ``start_lift``; start candidates are
   turned about the vertical through the grasp (``start_yaws``), and the first whose open hand
   is clear of the scene (non-interaction objects, the interaction object, the support) is taken.
2. **Candidate approach**: a cubic Bezier from the start to the grasp through the pre-grasp
   (``pregrasp_distance`` off the grasp along the palm normal, so the hand arrives along the
   palm normal), timed by min-jerk; the wrist rotation is SLERPed from the start rotation (the
   grasp's) and the articulation interpolated from the open pre-shape (``preshape_fraction`` of
   the grasp's) to the grasp during the grasp phase.
3. **Collision check and replanning**: the rig's collision capsules along the approach are
   tested against the recovered non-interaction geometry (convex hulls) and the support, and,
   up to the pre-grasp, the interaction object; on a collision the wrist path is replanned with
   the terminal grasp fixed: higher via points (``via_heights``) over each start candidate.
   The best path found (fewest colliding frames) is used and its figures are recorded.
4. **Manipulation**: the hand keeps its relative transform to the object along the planned
   object trajectory (rotation included), then holds.
5. **Release and retreat** (unless the task ends holding the object: pick-up or "lifted"):
   the fingers open, the wrist backs off along the palm normal and rises. With
   ``plan_release`` (photohoi-v5; an addition to the paper) the release is checked like the
   approach: the opening fingers at the placement are tested against the non-interaction
   objects (not the support: fingers opening onto the table only rest on it), the retreating
   open hand against them and the support, and, after its first ``1 - object_check_fraction``,
   against the placed object, which it must end at least ``RELEASE_END_CLEARANCE_M`` from (the
   relation has to hold on its own); on a collision the fingers open
   less (``release_fractions`` of the grasp's articulation) and the wrist leaves another way
   (``retreat_moves``: back along the palm normal and up, in metres), the first clear pair
   taken; where none is clear the unplanned release stays. v4 released next to a neighbour with
   its fingers opening flat into it, and backed out through it (32 of photohoi-v4's 80
   kinematic collisions on the 980 common judge-v2.1 trials).

With ``surface_tolerance`` (photohoi-v5) a digit whose closure from the pre-shape to the grasp
would sink deeper than that into the object stops on its surface (:func:`stop_on_surface`),
as a finger does: v4's synchronous closing swept fingers up to 13-17 mm through the object on
their way to a grasp pose that lay beyond it (most of v4's 190 penetration failures on the 980
trials were such frames of the closing, not the held grasp).

With ``synchronous_close`` (photohoi-v4; an addition to the paper) the digits do not close at
one rate: each digit's share of its closure at which it first touches the object (the hulls at
the grasp pose, scanned in ``TOUCH_SCAN`` steps) is found, and each digit's closure is re-timed so
that all touch at the same moment, ``touch_time`` of the closing phase, and then squeeze together
to the grasp: the first digit to arrive no longer shoves the free object before the opposing
one is there.

Everything is pure numpy; the scene's hulls are the cached CoACD pieces that the methods see of
the recovered geometry (never the simulator).
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import numpy as np

from photohoi_bench.core.types import HandSequence, HOISequence, ObjectTrajectory, Phase, Scene, TaskSpec
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import euler_to_hand_pose
from photohoi_bench.hand.constants import FINGER_JOINTS
from photohoi_bench.hand.grasping import (
    HullBounds, _radii, bezier, hull_bounds, hull_planes, hull_sdf, min_jerk, posed_capsules,
)

__all__ = ["Grasp", "MotionConfig", "canonical_hulls", "closing_schedule", "capsule_clearance", "compose_sequence", "digit_closure_clearance", "hand_clearance", "plan_release", "stop_on_surface",
           "object_hulls", "scene_obstacles", "touch_fractions", "without_support"]

# CoACD settings: those of the physics' hulls (SimConfig defaults), so that the disk cache is shared.
COACD_THRESHOLD = 0.05
COACD_MAX_HULLS = 32
COACD_RESOLUTION = 2000
MIN_HULL_VOLUME_M3 = 1e-9
TOUCH_SCAN = 21  # closure shares scanned for a digit's first touch
TOUCH_DISTANCE_M = 0.001  # a digit this close to the object touches it
RELEASE_END_CLEARANCE_M = 0.005  # the retreated hand this far from the placed object at least (plan_release)
STOP_SCAN = 41  # closure shares scanned for where a digit would pass into the object (stop_on_surface)


@dataclass(frozen=True)
class Grasp:
    """A terminal grasp in the world frame at the trajectory's first object pose.

    wrist_rotation (3, 3), wrist_position (3,) metres, euler (15, 3) rig joint angles (rad).
    """

    wrist_rotation: np.ndarray
    wrist_position: np.ndarray
    euler: np.ndarray

    @property
    def palm_normal(self) -> np.ndarray:
        """(3,) the direction the palm faces (hand -y): the approach direction."""
        return -np.asarray(self.wrist_rotation)[:, 1]


@dataclass(frozen=True)
class MotionConfig:
    """Timeline (s), distances (m) and the approach search of :func:`compose_sequence`."""

    approach_time_s: float = 0.8
    close_time_s: float = 0.5
    grasp_hold_time_s: float = 0.3
    place_hold_time_s: float = 0.2
    release_time_s: float = 0.4
    retreat_time_s: float = 0.6
    pregrasp_distance: float = 0.06
    start_distance: float = 0.08
    start_lift: float = 0.06
    start_yaws_deg: tuple[float, ...] = (0.0, 30.0, -30.0, 60.0, -60.0)
    via_heights: tuple[float, ...] = (0.0, 0.05, 0.10, 0.16)
    preshape_fraction: float = 0.3
    retreat_distance: float = 0.10
    retreat_lift: float = 0.05
    clearance: float = 0.002
    object_check_fraction: float = 0.8  # the interaction object is an obstacle over this share of the approach
    synchronous_close: bool = False
    touch_time: float = 0.7  # share of the closing phase at which all digits touch (synchronous_close)
    plan_release: bool = False
    #: photohoi-v5: a digit whose closure would sink deeper than this (m) into the object stops on
    #: its surface (stop_on_surface); None: the grasp's articulation as given
    surface_tolerance: float | None = None
    #: with plan_release: articulation shares the fingers open to, tried after preshape_fraction
    release_fractions: tuple[float, ...] = (0.5, 0.8)
    #: with plan_release: retreat moves (back along the palm normal, up) in m, tried after
    #: (retreat_distance, retreat_lift)
    retreat_moves: tuple[tuple[float, float], ...] = ((0.0, 0.12), (0.05, 0.12), (0.10, 0.12), (-0.05, 0.12))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["start_yaws_deg"] = list(self.start_yaws_deg)
        d["via_heights"] = list(self.via_heights)
        d["release_fractions"] = list(self.release_fractions)
        d["retreat_moves"] = [list(m) for m in self.retreat_moves]
        return d


@functools.lru_cache(maxsize=128)
def canonical_hulls(object_id: str, params_key: tuple) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    from photohoi_bench.geometry.convex import convex_decomposition
    from photohoi_bench.objects import object_geometry

    geom = object_geometry(object_id, dict(params_key))
    hulls = convex_decomposition(geom.mesh, threshold=COACD_THRESHOLD, max_convex_hull=COACD_MAX_HULLS,
                                 resolution=COACD_RESOLUTION, name=object_id)
    kept = [h for h in hulls if h.volume > MIN_HULL_VOLUME_M3] or hulls
    return (tuple(np.array(h.vertices, dtype=np.float64) for h in kept),
            tuple(np.array(h.faces, dtype=np.int64) for h in kept))


def object_hulls(obj, rotation: np.ndarray | None = None, position: np.ndarray | None = None
                 ) -> tuple[list[np.ndarray], tuple[np.ndarray, ...]]:
    """World-frame hull vertices [(n_i, 3)] and faces of a scene object (its own pose, or the
    given rigid pose; the object's scale always applies)."""
    verts, faces = canonical_hulls(obj.object_id, tuple(sorted((obj.params or {}).items())))
    r, t, s = _object_transform(obj, rotation, position)
    return [(v * s) @ r.T + t for v in verts], faces


def _object_transform(obj, rotation: np.ndarray | None, position: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, float]:
    """(rotation, position, scale) of a scene object: its own pose unless given."""
    r = obj.pose.rotation_matrix if rotation is None else np.asarray(rotation)
    t = obj.pose.translation if position is None else np.asarray(position)
    return r, t, float(obj.pose.scale)


@functools.lru_cache(maxsize=128)
def _canonical_hull_bounds(object_id: str, params_key: tuple) -> HullBounds:
    """:func:`~photohoi_bench.hand.grasping.hull_bounds` of the canonical hulls about their
    vertex means (kappa is rotation invariant; centre and radius move and scale with the pose)."""
    verts, faces = canonical_hulls(object_id, params_key)
    return hull_bounds(hull_planes(verts, faces), [v.mean(axis=0) for v in verts])


def _object_planes(obj, rotation: np.ndarray | None = None, position: np.ndarray | None = None
                   ) -> tuple[list[tuple[np.ndarray, np.ndarray]], HullBounds]:
    """World-frame halfspaces of a scene object's hulls and their bounds (see object_hulls)."""
    v, f = object_hulls(obj, rotation, position)
    b = _canonical_hull_bounds(obj.object_id, tuple(sorted((obj.params or {}).items())))
    r, t, s = _object_transform(obj, rotation, position)
    return hull_planes(v, f), HullBounds((b.centres * s) @ r.T + t, b.radii * s, b.kappa)


def scene_obstacles(scene: Scene, exclude: str) -> tuple[list[tuple[np.ndarray, np.ndarray]], HullBounds]:
    """Halfspaces of every object but ``exclude`` and, last, of the support (a slab below its
    top), with their :class:`~photohoi_bench.hand.grasping.HullBounds` (the slab is unbounded)."""
    planes, bounds = [], []
    for o in scene.objects:
        if o.instance_id == exclude:
            continue
        p, b = _object_planes(o)
        planes.extend(p)
        bounds.append(b)
    planes.append((np.array([[0.0, 0.0, 1.0]]), np.array([float(scene.support.top_height)])))
    bounds.append(HullBounds(np.zeros((1, 3)), np.array([np.inf]), np.array([0.0])))
    return planes, HullBounds(np.concatenate([b.centres for b in bounds]), np.concatenate([b.radii for b in bounds]),
                              np.concatenate([b.kappa for b in bounds]))


def without_support(obstacles) -> tuple[list[tuple[np.ndarray, np.ndarray]], HullBounds]:
    """:func:`scene_obstacles`' halfspaces and bounds without the support (its last piece)."""
    planes, b = obstacles
    return planes[:-1], HullBounds(b.centres[:-1], b.radii[:-1], b.kappa[:-1])


def hand_clearance(rig, euler: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray, planes,
                   bounds: HullBounds | None = None) -> np.ndarray:
    """(T,) smallest signed distance of the rig's capsule surfaces to the halfspace union
    ``planes`` (with their optional bounds, which only speed it up): euler (T, 15, 3),
    wrist_r (T, 3, 3), wrist_t (T, 3)."""
    if not planes:
        return np.full(len(euler), np.inf)
    return capsule_clearance(rig, posed_capsules(rig, euler), wrist_r, wrist_t, planes, bounds)


def capsule_clearance(rig, pts: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray, planes,
                      bounds: HullBounds | None = None) -> np.ndarray:
    """:func:`hand_clearance` of capsule axis samples already posed in the hand frame,
    pts (T, C, S, 3) (from :func:`~photohoi_bench.hand.grasping.posed_capsules`): a path that
    moves one hand pose reuses its kinematics for every candidate."""
    if not planes:
        return np.full(len(pts), np.inf)
    world = np.einsum("tij,tcsj->tcsi", wrist_r, pts) + wrist_t[:, None, None, :]
    t, c, s, _ = world.shape
    d = hull_sdf(world.reshape(-1, 3), planes, bounds).reshape(t, c, s).min(2) - _radii(rig)[None]
    return d.min(1)


def digit_closure_clearance(rig, pre: np.ndarray, closed: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray,
                            planes, s: np.ndarray) -> dict[str, np.ndarray]:
    """{digit: (S,) smallest signed distance of its capsules to the halfspaces ``planes`` as it
    closes alone from pre (15, 3) to closed (15, 3) at the shares ``s`` (S,), the other digits
    held at pre}; the hand at wrist_r (3, 3), wrist_t (3,)."""
    cap_joint = np.array([c.joint for c in rig.capsules])
    radii = _radii(rig)
    out = {}
    for digit, joints in FINGER_JOINTS.items():
        rows = np.array(joints) - 1
        batch = np.repeat(np.asarray(pre, dtype=np.float64)[None], len(s), 0)
        batch[:, rows] = pre[rows][None] + s[:, None, None] * (closed[rows] - pre[rows])[None]
        mask = np.isin(cap_joint, joints)
        pts = posed_capsules(rig, batch)[:, mask] @ np.asarray(wrist_r).T + wrist_t
        n, c, k, _ = pts.shape
        out[digit] = (hull_sdf(pts.reshape(-1, 3), planes).reshape(n, c, k).min(2) - radii[mask][None]).min(1)
    return out


def touch_fractions(rig, pre: np.ndarray, closed: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray, planes
                    ) -> dict[str, float]:
    """{digit: the share s of its closure pre + s (closed - pre) at which it first comes within
    ``TOUCH_DISTANCE_M`` of the halfspaces ``planes`` (1.0 if it never does)}; euler (15, 3)."""
    s = np.linspace(0.0, 1.0, TOUCH_SCAN)
    out = {}
    for digit, d in digit_closure_clearance(rig, pre, closed, wrist_r, wrist_t, planes, s).items():
        hit = np.flatnonzero(d <= TOUCH_DISTANCE_M)
        out[digit] = float(s[hit[0]]) if len(hit) else 1.0
    return out


def stop_on_surface(rig, pre: np.ndarray, closed: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray, planes,
                    tolerance: float, scan: int = STOP_SCAN) -> tuple[np.ndarray, dict[str, float]]:
    """(closed (15, 3) with every digit that would pass through the object stopped on its
    surface, {digit: the share of its closure kept}): each digit closes alone from pre (15, 3)
    towards closed (``scan`` steps); where its capsules first sink deeper into the halfspaces
    ``planes`` than ``tolerance`` (m) and than they are in the closed pose, the digit stops at
    the step before. A digit whose closure never goes deeper than that, or that starts deeper
    than the tolerance (the wrist's placement, which stopping cannot undo), keeps its closed pose
    exactly: only a sweep through the object on the way to the grasp is cut."""
    s = np.linspace(0.0, 1.0, scan)
    out = np.asarray(closed, dtype=np.float64).copy()
    kept = {}
    for digit, d in digit_closure_clearance(rig, pre, closed, wrist_r, wrist_t, planes, s).items():
        # deeper than the tolerance and than the grasp v4's selection already judged; a digit the
        # wrist already put deeper than the tolerance is left alone (stopping cannot take it out)
        deep = np.flatnonzero(-d > max(tolerance, -d[-1]))
        if not len(deep) or -d[0] > tolerance:
            kept[digit] = 1.0
            continue
        rows = np.array(FINGER_JOINTS[digit]) - 1
        stop = float(s[max(int(deep[0]) - 1, 0)])
        out[rows] = pre[rows] + stop * (closed[rows] - pre[rows])
        kept[digit] = stop
    return out, kept


def closing_schedule(pre: np.ndarray, closed: np.ndarray, touch: dict[str, float], n: int, touch_time: float) -> np.ndarray:
    """(n, 15, 3) articulations of the closing phase: each digit reaches its ``touch`` share of
    the closure at ``touch_time`` of the phase (all at once), then the rest (module docstring)."""
    u = min_jerk(np.linspace(0.0, 1.0, n))
    out = pre[None] + u[:, None, None] * (closed - pre)[None]
    for digit, joints in FINGER_JOINTS.items():
        c = float(np.clip(touch.get(digit, 1.0), 0.0, 1.0))
        share = np.where(u <= touch_time, c * u / touch_time, c + (1.0 - c) * (u - touch_time) / (1.0 - touch_time))
        rows = np.array(joints) - 1
        out[:, rows] = pre[rows][None] + share[:, None, None] * (closed[rows] - pre[rows])[None]
    return out


def _frames(seconds: float, fps: float) -> int:
    return max(int(round(seconds * fps)), 1)


def _yaw(angle_deg: float) -> np.ndarray:
    return rot.axis_angle_to_matrix(np.array([0.0, 0.0, np.deg2rad(angle_deg)]))


def _approach_path(grasp: Grasp, n: int, yaw_deg: float, via_height: float, config: MotionConfig
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Wrist positions (n, 3) and rotations (n, 3, 3) of one candidate approach."""
    g = np.asarray(grasp.wrist_position, dtype=np.float64)
    normal = grasp.palm_normal
    pre = g - config.pregrasp_distance * normal
    back = -normal * config.start_distance
    start = pre + _yaw(yaw_deg) @ back + np.array([0.0, 0.0, config.start_lift])
    via = start + np.array([0.0, 0.0, via_height])
    s = min_jerk(np.linspace(0.0, 1.0, n))
    pos = bezier(start, via, pre, g, s)
    r_end = np.asarray(grasp.wrist_rotation, dtype=np.float64)
    r_start = _yaw(yaw_deg) @ r_end
    return pos, rot.slerp_matrix(r_start, r_end, s)


def plan_approach(rig, grasp: Grasp, obstacles, object_planes, n: int, config: MotionConfig
                  ) -> tuple[np.ndarray, np.ndarray, dict]:
    """The approach wrist path (positions (n, 3), rotations (n, 3, 3)) with the fewest colliding
    frames (module docstring, steps 1-3) and its figures; ``obstacles`` and ``object_planes``
    are (halfspaces, HullBounds) as from :func:`scene_obstacles`."""
    pre = np.asarray(grasp.euler) * config.preshape_fraction
    # the approach holds one hand pose: its capsules are posed once for every candidate path
    pts = np.repeat(posed_capsules(rig, pre[None]), n, 0)
    n_obj = int(round(config.object_check_fraction * n))
    best = None
    tried = 0
    for via in config.via_heights:
        for yaw in config.start_yaws_deg:
            tried += 1
            pos, rots = _approach_path(grasp, n, yaw, via, config)
            d = capsule_clearance(rig, pts, rots, pos, *obstacles)
            if n_obj > 0 and object_planes[0]:
                d[:n_obj] = np.minimum(d[:n_obj], capsule_clearance(rig, pts[:n_obj], rots[:n_obj], pos[:n_obj], *object_planes))
            bad = int((d < -config.clearance).sum())
            if best is None or bad < best[0]:
                best = (bad, pos, rots, yaw, via, float(d.min()))
            if bad == 0:
                break
        if best[0] == 0:
            break
    bad, pos, rots, yaw, via, dmin = best
    return pos, rots, {"approach_candidates_tried": tried, "approach_colliding_frames": bad, "approach_yaw_deg": yaw,
                       "approach_via_height_m": via, "approach_min_clearance_m": dmin}


def plan_release(rig, closed: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray, obstacles, object_planes,
                 n_rel: int, n_ret: int, config: MotionConfig, opening_obstacles=None) -> tuple[float, np.ndarray, dict]:
    """(articulation share the fingers open to, retreat move (3,) m, figures) of the release at
    the placement (module docstring, step 5): closed (15, 3) the grasp's articulation, wrist_r
    (3, 3) and wrist_t (3,) the wrist at the end of the manipulation; ``obstacles`` (for the
    retreat), ``opening_obstacles`` (for the opening fingers; default ``obstacles``: the support
    is left out by :func:`compose_sequence`, as fingers opening onto a table only rest on it) and
    ``object_planes`` (the placed object) as from :func:`scene_obstacles`. A retreat whose last
    frame is nearer than RELEASE_END_CLEARANCE_M to the placed object counts as colliding there (the
    object must stand on its own). The first candidate is the unplanned release, so a clear one is
    kept as it was."""
    c = config
    closed = np.asarray(closed, dtype=np.float64)
    normal = -np.asarray(wrist_r)[:, 1]
    up = np.array([0.0, 0.0, 1.0])
    opening = min_jerk(np.linspace(0.0, 1.0, n_rel))
    ret = min_jerk(np.linspace(0.0, 1.0, n_ret))
    n_free = int(round((1.0 - c.object_check_fraction) * n_ret))
    rots_rel, rots = (np.repeat(np.asarray(wrist_r)[None], n, 0) for n in (n_rel, n_ret))
    at_wrist = np.repeat(np.asarray(wrist_t)[None], n_rel, 0)
    best = first = None
    tried = 0
    for frac in (c.preshape_fraction, *c.release_fractions):
        target = closed * frac
        euler = closed[None] + opening[:, None, None] * (target - closed)[None]
        pts_rel = posed_capsules(rig, euler)
        d_rel = capsule_clearance(rig, pts_rel, rots_rel, at_wrist, *(obstacles if opening_obstacles is None else opening_obstacles))
        bad_rel = int((d_rel < -c.clearance).sum())
        pts_ret = np.repeat(pts_rel[-1:], n_ret, 0)
        for back, lift in ((c.retreat_distance, c.retreat_lift), *c.retreat_moves):
            tried += 1
            move = -back * normal + lift * up
            pos = wrist_t[None] + ret[:, None] * move[None]
            d = capsule_clearance(rig, pts_ret, rots, pos, *obstacles)
            if object_planes[0] and n_free < n_ret:
                d[n_free:] = np.minimum(d[n_free:], capsule_clearance(rig, pts_ret[n_free:], rots[n_free:], pos[n_free:],
                                                                      *object_planes))
            bad = bad_rel + int((d < -c.clearance).sum())
            if object_planes[0]:
                end = capsule_clearance(rig, pts_ret[-1:], rots[-1:], pos[-1:], *object_planes)[0]
                bad += int(end < RELEASE_END_CLEARANCE_M)
            if first is None:
                first = (bad, frac, move)
            if bad == 0:
                best = (bad, frac, move)
                break
        if best is not None:
            break
    # only a clear alternative replaces the unplanned release: where none is clear, the collisions
    # found may be contacts the judge tolerates (it leaves out the support and the goal's frame-0 overlap)
    bad, frac, move = best or first
    return frac, move, {"release_candidates_tried": tried, "release_colliding_frames": bad,
                        "release_fraction": float(frac), "retreat_move_m": move.tolist()}


def compose_sequence(scene: Scene, task: TaskSpec, trajectory: ObjectTrajectory, grasp: Grasp, *, rig, method: str,
                     side: str = "right", config: MotionConfig = MotionConfig(), metadata: dict | None = None,
                     check_collisions: bool = True) -> HOISequence:
    """The HOISequence of ``grasp`` carried along ``trajectory`` (module docstring).

    ``check_collisions=False`` keeps the first candidate approach (no replanning), for ablations
    and baselines that plan no approach of their own.
    """
    fps = float(trajectory.fps)
    p0, r0 = trajectory.positions[0], trajectory.rotation_matrices[0]
    obj = scene.object(task.interaction_object)
    hold = task.action == "pick_up" or task.relation == "lifted"
    c = config
    n_app = _frames(c.approach_time_s, fps)
    n_close = _frames(c.close_time_s, fps)
    n_grasp = n_close + _frames(c.grasp_hold_time_s, fps)
    n_traj = trajectory.num_frames
    n_man = n_traj + _frames(c.place_hold_time_s, fps)
    n_rel = 0 if hold else _frames(c.release_time_s, fps)
    n_ret = 0 if hold else _frames(c.retreat_time_s, fps)
    total = n_app + n_grasp + n_man + n_rel + n_ret

    # the object's halfspaces (and bounds) where it is grasped, for whichever step reads them
    needs_object = check_collisions or c.surface_tolerance is not None or c.synchronous_close
    grasp_object = _object_planes(obj, r0, p0) if needs_object else None
    if check_collisions:
        obstacles = scene_obstacles(scene, task.interaction_object)
        app_pos, app_rot, info = plan_approach(rig, grasp, obstacles, grasp_object, n_app, c)
    else:
        app_pos, app_rot = _approach_path(grasp, n_app, c.start_yaws_deg[0], c.via_heights[0], c)
        info = {"approach_candidates_tried": 0}

    idx = np.clip(np.arange(total) - (n_app + n_grasp), 0, n_traj - 1)
    obj_pos = trajectory.positions[idx]
    obj_rot = trajectory.rotation_matrices[idx]
    wrist_r0 = np.asarray(grasp.wrist_rotation, dtype=np.float64)
    wrist_t0 = np.asarray(grasp.wrist_position, dtype=np.float64)
    rel = obj_rot @ r0.T  # T_wrist(t) = T_obj(t) T_obj(0)^-1 T_wrist(0)
    wrist_rot = rel @ wrist_r0
    wrist = np.einsum("tij,j->ti", rel, wrist_t0 - p0) + obj_pos
    wrist[:n_app] = app_pos
    wrist_rot[:n_app] = app_rot
    rel_end = n_app + n_grasp + n_man + n_rel
    closed = np.asarray(grasp.euler, dtype=np.float64)
    pre = closed * c.preshape_fraction
    if c.surface_tolerance is not None:
        closed, kept = stop_on_surface(rig, pre, closed, wrist_r0, wrist_t0, grasp_object[0], c.surface_tolerance)
        info = {**info, "closure_kept": kept}
    released = pre
    if n_ret:
        normal_end = -wrist_rot[rel_end - 1][:, 1]
        back = -c.retreat_distance * normal_end + np.array([0.0, 0.0, c.retreat_lift])
        if c.plan_release and check_collisions:
            end = trajectory.num_frames - 1
            frac, back, rel_info = plan_release(
                rig, closed, wrist_rot[rel_end - 1], wrist[rel_end - 1], obstacles,
                _object_planes(obj, trajectory.rotation_matrices[end], trajectory.positions[end]), n_rel, n_ret, c,
                opening_obstacles=without_support(obstacles))
            released = closed * frac
            info = {**info, **rel_info}
        s = min_jerk(np.linspace(0.0, 1.0, n_ret))
        wrist[rel_end:] = wrist[rel_end - 1] + np.outer(s, back)

    euler = np.zeros((total, *closed.shape))
    euler[:n_app] = pre
    if c.synchronous_close:
        touch = touch_fractions(rig, pre, closed, wrist_r0, wrist_t0, grasp_object[0])
        euler[n_app:n_app + n_close] = closing_schedule(pre, closed, touch, n_close, c.touch_time)
        info = {**info, "touch_fractions": touch}
    else:
        s = min_jerk(np.linspace(0.0, 1.0, n_close))[:, None, None]
        euler[n_app:n_app + n_close] = pre[None] + s * (closed - pre)[None]
    euler[n_app + n_close:rel_end - n_rel] = closed
    if n_rel:
        s = min_jerk(np.linspace(0.0, 1.0, n_rel))[:, None, None]
        euler[rel_end - n_rel:rel_end] = closed[None] + s * (released - closed)[None]
        euler[rel_end:] = released

    hand = HandSequence(global_orient=rot.matrix_to_axis_angle(wrist_rot), hand_pose=euler_to_hand_pose(rig, euler),
                        transl=wrist, scale=1.0, side=side, fps=fps)
    names = ("approach", "grasp", "manipulation", "release", "retreat")
    counts = (n_app, n_grasp, n_man, n_rel, n_ret)
    bounds = np.cumsum((0, *counts))
    phases = tuple(Phase(nm, int(bounds[i]), int(bounds[i + 1])) for i, nm in enumerate(names) if counts[i] > 0)
    meta = {**(metadata or {}), **info, "grasp_wrist_position": wrist_t0.tolist(),
            "grasp_palm_normal": grasp.palm_normal.tolist()}
    return HOISequence(scene_id=scene.scene_id, method=method, task=task, hand=hand,
                       object_trajectory=ObjectTrajectory(task.interaction_object, obj_pos, obj_rot, fps),
                       phases=phases, metadata=meta)



