"""Scripted control sequences for calibrating and testing the judge (no learned model).

:func:`scripted_grasp_and_carry` builds the grasp a person would use on the object, chosen from
the object's own convex hulls (the ones the simulator collides) by :func:`plan_grasp`:

- ``power`` (objects that stand up and are at most ~7.5 cm deep and 12 cm wide: can, bottle,
  jar, cup, mug, apple, orange, block): the side power grasp. The palm faces the object along a
  horizontal approach axis (the object's thinner horizontal axis), the fingers lie horizontal
  along the other one, the thumb points up; each finger then closes joint by joint, proximal
  first, until its capsules touch the object (GraspIt-style "auto-grasp" on the rig's collision
  capsules against the hull union's signed distance);
- ``pinch`` (everything else: flat, thin, long or wide things, open containers): a pinch from
  above, the thumb against the index and middle finger pads (:mod:`photohoi_bench.hand.pinching`),
  across the thin horizontal axis through the centre of mass, or, where that is wider than a
  pinch spans, across the wall of an open container (``rim``). The digits close along the
  pinch synergy to contact during the approach, before the judge's grip engages.

The object path is a min-jerk lifted cubic Bezier (start, two control points raised by 4/3 of
the lift height, goal), timed so that its peak acceleration is ``peak_acceleration``; the hand
follows the object rigidly during manipulation.

Timeline (phases tile the frames): approach (the open hand slides in along the approach axis,
horizontal for a power grasp, down for a pinch), grasp (fingers close, then a short hold; a
pinch has closed at the end of the approach), manipulation (lift, carry, lower, hold), release
(fingers open to the pre-shape), retreat (back off and up).

Variants (``VARIANTS``), each a broken control the judge must catch:
Each is built from the good grasp chosen for the object; where a pinch needs its own terms they
are given after the power grasp's.

- ``good``: as above;
- ``offset``: the whole hand 3 cm farther back along the approach axis; fingers close only until
  3 cm from the object: the hand never touches it (pinch: the digits stop 3 cm short of each side);
- ``sunk``: the good grasp moved 1 cm into the object (palm and fingers penetrate; pinch: each
  digit closed until 1 cm inside);
- ``through_obstacle``: the object path runs 1 cm above the table straight through another
  object (``obstacle_id``) instead of being lifted over it;
- ``drop_from_height``: the object is carried to 20 cm above the goal and released there;
- ``loose``: the fingers close only 40 % of the way to contact (a grasp that cannot hold; pinch:
  40 % of the way from the pre-shape);
- ``one_sided``: the good wrist pose with the hand left open: palm and straight fingers touch
  the near face only (every contact on one side: nothing opposes them; pinch: the fingers closed,
  the thumb left open);
- ``off_2cm``: the whole hand 2 cm farther back along the approach axis, fingers closed until
  2 cm from the object (a judge that closes the fingers for the method must not reach it; pinch:
  the digits stop 2 cm short of each side);
- ``fingers_through``: the good wrist pose with every finger and the thumb flexed to its bend
  limit, through the object (the kinematic sequence penetrates it by centimetres; pinch: each
  digit at the closure where it is deepest inside the object);
- ``wrong_object``: the hand grasps and carries a neighbouring object (``neighbour_id``) along
  the same path shifted to it, while the sequence claims the task object moved: the task object
  is never touched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.core.types import (
    HandSequence, HOISequence, ObjectTrajectory, Phase, RigidPose, Scene, TaskSpec,
)
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import default_rig, euler_to_hand_pose
# The pure-geometry grasp construction lives in hand/ (shared with the reference method
# heuristic-grasp-v1, which may not import sim/); re-exported here under its old names.
from photohoi_bench.hand.grasping import (  # noqa: F401
    _BEND_MAX, _THUMB_BEND_MAX, APPROACH_DISTANCE, CAPSULE_SAMPLES, GRASP_BEHIND_MCP, MAX_GRASP_DEPTH, MIN_GRASP_X,
    PALM_GAP, SCAN_STEPS, TABLE_CLEARANCE, _hand_distance, _radii, approach_axis, bezier, carry_duration,
    close_fingers, grasp_frame, hull_planes, hull_sdf, min_jerk, place_power_grasp, posed_capsules,
)
from photohoi_bench.hand.grasping import place_wrist as _place_wrist  # noqa: F401
from photohoi_bench.hand.pinching import PinchSite, close_pinch, closure_for_gap, pinch_pose, pinch_site, place_pinch
from photohoi_bench.sim.contract import SimConfig
from photohoi_bench.sim.scene_model import body_spec

VARIANTS = ("good", "offset", "sunk", "through_obstacle", "drop_from_height", "loose", "one_sided", "off_2cm",
            "fingers_through", "wrong_object")

# Variants and timeline (m, s); the grasp geometry's constants are in hand/grasping.py.
RETREAT_DISTANCE = 0.10  # back-off after release ...
RETREAT_LIFT = 0.05  # ... and up
OFFSET_DISTANCE = 0.03  # the ``offset`` variant: hand-object gap
SINK_DEPTH = 0.01  # the ``sunk`` variant: penetration of the palm
DROP_HEIGHT = 0.20  # the ``drop_from_height`` variant: release height above the goal
THROUGH_HEIGHT = 0.01  # the ``through_obstacle`` variant: path height above the start
LOOSE_FRACTION = 0.4  # the ``loose`` variant: share of the closure to contact
OFF_DISTANCE = 0.02  # the ``off_2cm`` variant: hand-object gap
# Timeline (s).
APPROACH_TIME = 0.8
CLOSE_TIME = 0.5
GRASP_HOLD_TIME = 0.3
PLACE_HOLD_TIME = 0.2
RELEASE_TIME = 0.4
RETREAT_TIME = 0.6


# ---- the control ---------------------------------------------------------------------------


def scripted_grasp_and_carry(
    scene: Scene,
    instance_id: str,
    target_position,
    *,
    variant: str = "good",
    side: str = "right",
    lift_height: float = 0.10,
    peak_acceleration: float = 1.0,
    fps: float = 30.0,
    task: TaskSpec | None = None,
    obstacle_id: str | None = None,
    approach_direction=None,
    config: SimConfig | None = None,
    neighbour_id: str | None = None,
    grasp: str | None = None,
) -> HOISequence:
    """A scripted grasp-and-carry of ``instance_id`` to ``target_position`` (3,) (the canonical
    origin's goal position; the orientation is kept) as an HOISequence (see the module docstring).

    ``task`` defaults to pick-up/lifted of the object; ``obstacle_id`` is needed by the
    ``through_obstacle`` variant, ``neighbour_id`` (the object actually grasped) by
    ``wrong_object``; ``approach_direction`` (3,) overrides the automatic one (horizontal,
    towards the object along its thinner horizontal axis, from the goal's side); ``grasp`` forces
    one of GRASP_KINDS' families ("power" or "pinch") instead of :func:`plan_grasp`'s choice.
    """
    if variant not in VARIANTS:
        raise SchemaError(f"variant: {variant!r} is not one of {VARIANTS}")
    if variant == "wrong_object":
        return _wrong_object(scene, instance_id, target_position, neighbour_id, side=side, lift_height=lift_height,
                             peak_acceleration=peak_acceleration, fps=fps, task=task, approach_direction=approach_direction,
                             config=config, grasp=grasp)
    target_position = np.asarray(target_position, dtype=np.float64)
    if target_position.shape != (3,):
        raise SchemaError(f"target_position: expected shape (3,), got {target_position.shape}")
    config = config or SimConfig()
    obj = scene.object(instance_id)
    r_obj, t_obj = obj.pose.rotation_matrix, obj.pose.translation
    body = body_spec(instance_id, obj.object_id, obj.params, r_obj, t_obj, obj.pose.scale, 1.0, config)
    world_hulls = [v @ r_obj.T + t_obj for v in body.hull_vertices]
    planes = hull_planes(world_hulls, body.hull_faces)
    allv = np.vstack(world_hulls)

    # approach along the thinner horizontal axis of the object (its world-frame footprint)
    if approach_direction is None:
        a = approach_axis(allv, r_obj, t_obj, target_position)
    else:
        a = np.asarray(approach_direction, dtype=np.float64)
        a = np.array([a[0], a[1], 0.0]) / np.linalg.norm(a[:2])
    rig = default_rig(side)
    com = r_obj @ body.com + t_obj
    key = (obj.object_id, repr(sorted((obj.params or {}).items())), r_obj.tobytes(), t_obj.tobytes(),
           float(obj.pose.scale), a.tobytes(), float(scene.support.top_height), side, grasp)
    plan = _PLANS.get(key)
    if plan is None:
        plan = plan_grasp(rig, allv, planes, r_obj, com, a, scene.support.top_height, name=instance_id, kind=grasp)
        if len(_PLANS) >= _PLANS_MAX:
            _PLANS.pop(next(iter(_PLANS)))
        _PLANS[key] = plan
    wrist_r, grasp_t, closed, open_pose, a_in = _variant_grasp(rig, plan, planes, variant)
    a_back = -a_in  # the hand's way back out of the grasp

    # timeline
    start = t_obj.copy()
    goal = target_position.copy()
    if variant == "drop_from_height":
        goal = goal + np.array([0.0, 0.0, DROP_HEIGHT])
    up = np.array([0.0, 0.0, 4.0 / 3.0 * lift_height])
    controls = (start, start + up, target_position + up, goal)
    if variant == "drop_from_height":
        controls = (start, start + up, goal + up * 0.25, goal)
    if variant == "through_obstacle":
        if obstacle_id is None:
            raise SchemaError("through_obstacle: obstacle_id is required")
        via = scene.object(obstacle_id).pose.translation.copy()
        via[2] = start[2] + THROUGH_HEIGHT
        lifted = start + np.array([0.0, 0.0, THROUGH_HEIGHT])
        # P(1/2) = via with P1 = P2 (cubic Bezier midpoint = (P0 + 3 P1 + 3 P2 + P3) / 8)
        p12 = (8 * via - lifted - goal) / 6
        controls = (lifted, p12, p12, goal)
    carry = carry_duration(controls, peak_acceleration)
    n_app = int(round(APPROACH_TIME * fps))
    n_grasp = int(round((CLOSE_TIME + GRASP_HOLD_TIME) * fps))
    n_close = int(round(CLOSE_TIME * fps))
    n_lift0 = int(round(0.2 * fps)) if variant == "through_obstacle" else 0
    n_carry = int(round(carry * fps)) + 1
    n_man = n_lift0 + n_carry + int(round(PLACE_HOLD_TIME * fps))
    n_rel = int(round(RELEASE_TIME * fps))
    n_ret = int(round(RETREAT_TIME * fps))
    total = n_app + n_grasp + n_man + n_rel + n_ret

    obj_pos = np.tile(start, (total, 1))
    frame = n_app + n_grasp
    if n_lift0:
        obj_pos[frame:frame + n_lift0] = start + np.outer(min_jerk(np.linspace(0, 1, n_lift0)), controls[0] - start)
    frame += n_lift0
    obj_pos[frame:frame + n_carry] = bezier(*controls, min_jerk(np.linspace(0.0, 1.0, n_carry)))
    obj_pos[frame + n_carry:] = goal
    offset = grasp_t - start  # the hand rides with the object (orientation unchanged)

    wrist = np.empty((total, 3))
    pre = grasp_t - APPROACH_DISTANCE * a_in
    s = min_jerk(np.linspace(0.0, 1.0, n_app))
    wrist[:n_app] = pre + np.outer(s, grasp_t - pre)
    wrist[n_app:] = obj_pos[n_app:] + offset
    rel_end = n_app + n_grasp + n_man + n_rel
    s = min_jerk(np.linspace(0.0, 1.0, n_ret))
    back = RETREAT_DISTANCE * a_back + np.array([0.0, 0.0, RETREAT_LIFT])
    wrist[rel_end:] = wrist[rel_end - 1] + np.outer(s, back)

    euler = np.repeat(open_pose[None], total, 0)
    s = min_jerk(np.linspace(0.0, 1.0, n_close))
    euler[n_app:n_app + n_close] = open_pose[None] + s[:, None, None] * (closed - open_pose)[None]
    euler[n_app + n_close:rel_end - n_rel] = closed
    s = min_jerk(np.linspace(0.0, 1.0, n_rel))
    euler[rel_end - n_rel:rel_end] = open_pose[None] + (1 - s)[:, None, None] * (closed - open_pose)[None]

    hand = HandSequence(
        global_orient=np.tile(rot.matrix_to_axis_angle(wrist_r), (total, 1)),
        hand_pose=euler_to_hand_pose(rig, euler),
        transl=wrist,
        scale=1.0,
        side=side,
        fps=fps,
    )
    traj = ObjectTrajectory(instance_id, obj_pos, np.tile(r_obj, (total, 1, 1)), fps)
    # a pinch closes its digits before the judge's grip engages (the grasp phase): closing onto a
    # light flat object under the grip's extra closure flicks it away; the power grasp closes in it
    k = n_close if plan.kind != "power" else 0
    bounds = np.cumsum([0, n_app + k, n_grasp - k, n_man, n_rel, n_ret])
    phases = tuple(Phase(name, int(bounds[i]), int(bounds[i + 1]))
                   for i, name in enumerate(("approach", "grasp", "manipulation", "release", "retreat")))
    task = task or TaskSpec("pick_up", instance_id, "lifted")
    return HOISequence(
        scene_id=scene.scene_id,
        method=f"scripted-{variant}",
        task=task,
        hand=hand,
        object_trajectory=traj,
        phases=phases,
        metadata={
            "control": variant,
            "target_position": target_position.tolist(),
            "planned_final_position": goal.tolist(),
            "carry_duration_s": carry,
            "peak_acceleration_m_s2": peak_acceleration,
            "approach_direction": a.tolist(),
            "grasp": plan.kind,
            "grasp_offset_world": offset.tolist(),
            "obstacle_id": obstacle_id or "",
        },
    )


# ---- which grasp, from the object's geometry --------------------------------------------------

#: the side power grasp is used on objects at most this deep along the approach axis ...
POWER_MAX_DEPTH = MAX_GRASP_DEPTH
#: ... at most this wide across it (the fingers lie along that side: a wider face cannot be wrapped) ...
POWER_MAX_WIDTH = 0.12
#: ... and at least this tall (the fingers' band needs the height); everything else is pinched
POWER_MIN_HEIGHT = 0.039
GRASP_KINDS = ("power", "pinch", "rim")
#: the good grasps planned so far (every control kind of one object pose builds on the same one;
#: a pinch's placement search takes seconds)
_PLANS: dict[tuple, "GraspPlan"] = {}
_PLANS_MAX = 32


@dataclass(frozen=True)
class GraspPlan:
    """The good grasp of one object: ``kind`` (one of GRASP_KINDS), the wrist pose (``wrist_r``
    (3, 3), ``wrist_t`` (3,)), ``approach`` (3,) unit direction the hand moves in along its last
    stretch into the grasp, the pinch site (None for a power grasp) and the pinch's contact
    closure (:func:`photohoi_bench.hand.pinching.place_pinch`)."""

    kind: str
    wrist_r: np.ndarray
    wrist_t: np.ndarray
    approach: np.ndarray
    site: PinchSite | None = None
    closure: tuple[float, float, float] = (0.0, 0.0, 0.0)


def grasp_kind(world_vertices: np.ndarray, approach: np.ndarray, support_top: float) -> str:
    """"power" for an object that stands up and is small enough across to wrap (its extents along
    the horizontal ``approach`` and across it, its height above the support: POWER_MAX_DEPTH,
    POWER_MAX_WIDTH, POWER_MIN_HEIGHT); "pinch" otherwise (flat, thin, long or wide things, open
    containers: :func:`photohoi_bench.hand.pinching.pinch_site` decides across or at the rim)."""
    v = np.asarray(world_vertices, dtype=np.float64)
    a = np.asarray(approach, dtype=np.float64)
    b = np.cross([0.0, 0.0, 1.0], a)
    depth, width, height = float(np.ptp(v @ a)), float(np.ptp(v @ b)), float(v[:, 2].max() - support_top)
    if depth <= POWER_MAX_DEPTH and width <= POWER_MAX_WIDTH and height >= POWER_MIN_HEIGHT:
        return "power"
    return "pinch"


def plan_grasp(rig, world_vertices: np.ndarray, planes, object_rotation: np.ndarray, com: np.ndarray,
               approach: np.ndarray, support_top: float, *, name: str = "object", kind: str | None = None) -> GraspPlan:
    """The good grasp a person would use on this object (:func:`grasp_kind`), from its hulls:
    the side power grasp along ``approach`` (:func:`~photohoi_bench.hand.grasping.place_power_grasp`),
    or a pinch from above across the thin axis through the centre of mass ``com`` (3,), or across
    the wall of an open container (:mod:`photohoi_bench.hand.pinching`). ``kind`` "power" or
    "pinch" forces the family instead."""
    a = np.asarray(approach, dtype=np.float64)
    if kind not in (None, "power", "pinch"):
        raise SchemaError(f"grasp: {kind!r} is not one of (None, 'power', 'pinch')")
    if (kind or grasp_kind(world_vertices, a, support_top)) == "power":
        wrist_r, wrist_t = place_power_grasp(rig, world_vertices, a, support_top, name=name)
        return GraspPlan("power", wrist_r, wrist_t, a)
    site = pinch_site(rig, world_vertices, planes, com, support_top, a, name=name)
    wrist_r, wrist_t, closure = place_pinch(rig, site, support_top, planes, name=name)
    return GraspPlan("pinch" if site.kind == "across" else "rim", wrist_r, wrist_t, np.array([0.0, 0.0, -1.0]), site,
                     closure)


def _variant_grasp(rig, plan: GraspPlan, planes, variant: str):
    """(wrist_r, grasp wrist position, closed pose (15, 3), open pose (15, 3), approach (3,)) of
    ``variant`` built from the good grasp ``plan`` (see the module docstring)."""
    wrist_r, wrist_t, a = plan.wrist_r, plan.wrist_t, plan.approach
    if plan.kind == "power":
        shift = np.zeros(3)
        margin = 0.0
        if variant in ("offset", "off_2cm"):
            gap = OFFSET_DISTANCE if variant == "offset" else OFF_DISTANCE
            shift = -(gap + PALM_GAP) * a
            margin = gap
        elif variant == "sunk":
            shift = (SINK_DEPTH + PALM_GAP) * a
        grasp_t = wrist_t + shift
        if variant == "sunk":
            closed = close_fingers(rig, wrist_r, wrist_t, planes, 0.0)  # the good closure, sunk with the palm
        elif variant == "one_sided":
            closed = np.zeros((len(rig.joints) - 1, 3))  # open: palm and straight fingers on the near face
        elif variant == "fingers_through":
            closed = _fist(rig)
        else:
            closed = close_fingers(rig, wrist_r, grasp_t, planes, margin)
        if variant == "loose":
            closed = LOOSE_FRACTION * closed
        return wrist_r, grasp_t, closed, np.zeros_like(closed), a
    # a pinch: the broken kinds are the same breakages in the pinch's own terms (the digits'
    # closure is set by the gap their tip surfaces leave across the site: its width when they touch)
    width = plan.site.width
    closure = plan.closure
    if variant in ("offset", "off_2cm"):
        gap = OFFSET_DISTANCE if variant == "offset" else OFF_DISTANCE
        closure = (closure_for_gap(rig, width + 2.0 * gap),) * 3  # each side stops ``gap`` short
    elif variant == "sunk":
        closure = close_pinch(rig, wrist_r, wrist_t, planes, -SINK_DEPTH)  # each digit 1 cm into the object
    elif variant == "loose":
        closure = tuple(LOOSE_FRACTION * c for c in closure)
    elif variant == "one_sided":
        closure = (0.0, *closure[1:])  # the thumb left open: the finger pads alone push on one side
    elif variant == "fingers_through":
        closure = close_pinch(rig, wrist_r, wrist_t, planes, deepest=True)  # each digit as deep in as it goes
    return wrist_r, wrist_t, pinch_pose(*closure), pinch_pose(0.0, 0.0), a


def _fist(rig) -> np.ndarray:
    """Euler angles (15, 3): every finger and thumb joint flexed to the scripted closure's bend
    limit (within the rig's own limits), whatever is in the way."""
    from photohoi_bench.hand.grasping import FINGER_JOINTS

    euler = np.zeros((len(rig.joints) - 1, 3))
    for finger, joints in FINGER_JOINTS.items():
        limits = _THUMB_BEND_MAX if finger == "thumb" else tuple(_BEND_MAX[k] for k in range(3))
        for k, jid in enumerate(joints):
            euler[jid - 1, 2] = min(limits[k], float(rig.limits[jid, 2, 1]))
    return euler


def _wrong_object(scene: Scene, instance_id: str, target_position, neighbour_id: str | None, *, task, **kw) -> HOISequence:
    """The ``wrong_object`` control: the good carry of ``neighbour_id`` along the task's path
    shifted to it, presented as a carry of ``instance_id`` (its object trajectory is the task
    object's planned path; the hand never goes near it)."""
    import dataclasses

    if neighbour_id is None:
        raise SchemaError("wrong_object: neighbour_id is required")
    obj, other = scene.object(instance_id), scene.object(neighbour_id)
    d = other.pose.translation - obj.pose.translation
    seq = scripted_grasp_and_carry(scene, neighbour_id, np.asarray(target_position, dtype=np.float64) + d,
                                   variant="good", task=TaskSpec("pick_up", neighbour_id, "lifted"), **kw)
    t = seq.object_trajectory
    traj = ObjectTrajectory(instance_id, np.asarray(t.positions) - d,
                            np.tile(obj.pose.rotation_matrix, (len(t.positions), 1, 1)), t.fps)
    meta = dict(seq.metadata)
    meta.update(control="wrong_object", target_position=np.asarray(target_position, dtype=np.float64).tolist(),
                planned_final_position=(np.asarray(meta["planned_final_position"]) - d).tolist(), grasped=neighbour_id)
    return dataclasses.replace(seq, method="scripted-wrong_object", task=task or TaskSpec("pick_up", instance_id, "lifted"),
                               object_trajectory=traj, metadata=meta)


def grasp_pose_at(sequence: HOISequence, frame: int) -> RigidPose:
    """The wrist pose (R, t) of ``sequence`` at ``frame`` (a convenience for tests and plots)."""
    return RigidPose(rot.axis_angle_to_matrix(sequence.hand.global_orient[frame]), sequence.hand.transl[frame])


# ---- small control scenes (tests, calibration, benchmarks) -----------------------------------

CONTROL_TABLE_TOP = 0.75


def write_box_mesh(directory, dims=(0.05, 0.05, 0.10)) -> str:
    """Write an OBJ box (dims (3,) m) resting on z = 0 into ``directory``; returns its path, for
    a ``"mesh:<path>"`` object id (density 1000 kg/m^3 -> 0.25 kg for the default dims)."""
    import os

    import trimesh

    mesh = trimesh.creation.box(dims)
    mesh.apply_translation([0.0, 0.0, dims[2] / 2])
    path = os.path.join(str(directory), f"box_{'x'.join(str(d) for d in dims)}.obj")
    mesh.export(path)
    return path


#: the goal block of :func:`control_scene` sits this far from the target towards the camera
#: (-y), so that the placed object is ``behind`` it (camera-frame relation, see metrics.task)
CONTROL_GOAL_OFFSET = (0.0, -0.20)
CONTROL_RELATION = "behind"


def control_scene(object_id: str, *, obstacle_xy=(0.0, 0.25), goal_xy=None, object_xy=(0.0, 0.0),
                  object_yaw: float = 0.0, scene_id: str = "sim-control", object_scale: float = 1.0,
                  neighbour_xy=None) -> Scene:
    """A table with the object ``obj`` (``object_id``, scaled by ``object_scale``) at ``object_xy``
    turned by ``object_yaw`` (rad, about the vertical) and a block ``obstacle``; with ``goal_xy``,
    a second block ``goal`` (the goal object of :func:`control_place_task`); with
    ``neighbour_xy``, a copy ``neighbour`` of the object there (same yaw and scale)."""
    from photohoi_bench.core.types import Camera, SceneObject, SimilarityTransform, SupportSurface
    from photohoi_bench.sim.scene_model import yaw_matrix

    top = CONTROL_TABLE_TOP
    def placed(xy):
        return SimilarityTransform(yaw_matrix(float(object_yaw)), np.array([*xy, top], dtype=np.float64), float(object_scale))

    objs = [
        SceneObject("obj", object_id, placed(object_xy)),
        SceneObject("obstacle", "block", SimilarityTransform(translation=np.array([*obstacle_xy, top]))),
    ]
    if neighbour_xy is not None:
        objs.append(SceneObject("neighbour", object_id, placed(neighbour_xy)))
    if goal_xy is not None:
        objs.append(SceneObject("goal", "block", SimilarityTransform(translation=np.array([*goal_xy, top]))))
    return Scene(scene_id, SupportSurface(top_height=top), tuple(objs),
                 Camera.look_at([0.0, -1.0, 1.5], [0.0, 0.0, top]))


def control_goal_xy(target_position) -> tuple[float, float]:
    """Where :func:`control_scene` should put the ``goal`` block for a carry to ``target_position``."""
    t = np.asarray(target_position, dtype=np.float64)
    return float(t[0] + CONTROL_GOAL_OFFSET[0]), float(t[1] + CONTROL_GOAL_OFFSET[1])


def control_place_task(instance_id: str = "obj", goal_id: str = "goal") -> TaskSpec:
    """Place ``instance_id`` behind ``goal_id`` (as seen from the control scene's camera): the
    relation the good carry to the target of :func:`control_goal_xy` satisfies."""
    return TaskSpec("place", instance_id, CONTROL_RELATION, goal_id, (instance_id, goal_id))


def static_hand_sequence(scene: Scene, *, frames: int = 30, transl=(0.2, 0.0, 0.95), global_orient=(0.0, 0.0, 0.0),
                         hand_pose=None) -> HOISequence:
    """A control: the hand held still in the air (never touching), the object planned to stay put."""
    obj = scene.object("obj")
    hp = np.zeros(45) if hand_pose is None else np.asarray(hand_pose)
    hand = HandSequence(np.tile(global_orient, (frames, 1)), np.tile(hp, (frames, 1)), np.tile(transl, (frames, 1)))
    traj = ObjectTrajectory("obj", np.tile(obj.pose.translation, (frames, 1)), np.tile(np.eye(3), (frames, 1, 1)))
    return HOISequence(scene.scene_id, "static", TaskSpec("pick_up", "obj", "lifted"), hand, traj,
                       (Phase("approach", 0, frames),))
