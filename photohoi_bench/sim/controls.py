"""Scripted control sequences for calibrating and testing the judge (no learned model).

:func:`scripted_grasp_and_carry` builds a side power grasp from the object's own convex hulls
(the ones the simulator collides): the palm faces the object along a horizontal approach axis
(the object's thinner horizontal axis), the fingers lie horizontal along the other one, the
thumb points up. Each finger then closes joint by joint, proximal first, until its capsules
touch the object (GraspIt-style "auto-grasp" on the rig's collision capsules against the hull
union's signed distance). The object path is a min-jerk lifted cubic Bezier (start, two
control points raised by 4/3 of the lift height, goal), timed so that its peak acceleration is
``peak_acceleration``; the hand follows the object rigidly during manipulation.

Timeline (phases tile the frames): approach (open hand slides in along the approach axis),
grasp (fingers close, then a short hold), manipulation (lift, carry, lower, hold), release
(fingers open), retreat (back off and up).

Variants (``VARIANTS``), each a broken control the judge must catch:
- ``good``: as above;
- ``offset``: the whole hand 3 cm farther back along the approach axis; fingers close only until
  3 cm from the object: the hand never touches it;
- ``sunk``: the good grasp moved 1 cm into the object (palm and fingers penetrate);
- ``through_obstacle``: the object path runs 1 cm above the table straight through another
  object (``obstacle_id``) instead of being lifted over it;
- ``drop_from_height``: the object is carried to 20 cm above the goal and released there;
- ``loose``: the fingers close only 40 % of the way to contact (a grasp that cannot hold).
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.core.types import (
    HandSequence, HOISequence, ObjectTrajectory, Phase, RigidPose, Scene, TaskSpec,
)
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.geometry.convex import hull_halfspaces
from photohoi_bench.hand import default_rig, euler_to_hand_pose
from photohoi_bench.hand.constants import FINGER_JOINTS, NUM_JOINTS
from photohoi_bench.hand.kinematics import forward_kinematics
from photohoi_bench.hand.params import local_rotations, make_params
from photohoi_bench.sim.contract import SimConfig
from photohoi_bench.sim.scene_model import body_spec

VARIANTS = ("good", "offset", "sunk", "through_obstacle", "drop_from_height", "loose")

# Geometry of the grasp (m, rad).
APPROACH_DISTANCE = 0.10  # pre-grasp stand-off along the approach axis
RETREAT_DISTANCE = 0.10  # back-off after release ...
RETREAT_LIFT = 0.05  # ... and up
PALM_GAP = 0.001  # palm surface to the object's near face in the good grasp
GRASP_BEHIND_MCP = 0.025  # the object's centre sits this far behind the MCP line (towards the wrist)
MIN_GRASP_X = 0.035  # the object's centre along the fingers is never closer to the wrist
TABLE_CLEARANCE = 0.006  # lowest hand capsule above the table top
OFFSET_DISTANCE = 0.03  # the ``offset`` variant: hand-object gap
SINK_DEPTH = 0.01  # the ``sunk`` variant: penetration of the palm
DROP_HEIGHT = 0.20  # the ``drop_from_height`` variant: release height above the goal
THROUGH_HEIGHT = 0.01  # the ``through_obstacle`` variant: path height above the start
LOOSE_FRACTION = 0.4  # the ``loose`` variant: share of the closure to contact
MAX_GRASP_DEPTH = 0.075  # thicker objects (along the approach axis) cannot be wrapped
SCAN_STEPS = 121  # closure candidates per joint
CAPSULE_SAMPLES = 7  # points per capsule axis in the distance test
# Bend limits used by the closure (within the rig's limits: MCP 90, PIP 100, DIP 90 deg).
_BEND_MAX = {0: np.deg2rad(90.0), 1: np.deg2rad(100.0), 2: np.deg2rad(90.0)}
_THUMB_BEND_MAX = (np.deg2rad(40.0), np.deg2rad(80.0), np.deg2rad(80.0))
# Timeline (s).
APPROACH_TIME = 0.8
CLOSE_TIME = 0.5
GRASP_HOLD_TIME = 0.3
PLACE_HOLD_TIME = 0.2
RELEASE_TIME = 0.4
RETREAT_TIME = 0.6


# ---- pure helpers ----------------------------------------------------------------------------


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


def hull_sdf(points: np.ndarray, planes: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """Signed distance (N,) of points (N, 3) to a union of convex hulls given as halfspaces
    (normals (K, 3), offsets (K,)): exact inside, a lower bound outside near edges and corners
    (max of the face-plane distances), which only makes the closure stop a little early there."""
    d = np.full(len(points), np.inf)
    for n, off in planes:
        d = np.minimum(d, (points @ n.T - off).max(axis=1))
    return d


def posed_capsules(rig, euler: np.ndarray) -> np.ndarray:
    """Capsule axis samples in the hand frame: euler (B, 15, 3) -> (B, C, CAPSULE_SAMPLES, 3)."""
    params = make_params(euler_to_hand_pose(rig, euler))
    world_r, world_p = forward_kinematics(local_rotations(params), rig.joints)
    s = np.linspace(0.0, 1.0, CAPSULE_SAMPLES)
    out = []
    for cap in rig.capsules:
        j = cap.joint
        seg = cap.start[None] * (1 - s[:, None]) + cap.end[None] * s[:, None] - rig.joints[j]  # (S, 3) bone frame
        out.append(world_p[:, j, None, :] + np.einsum("bik,sk->bsi", world_r[:, j], seg))
    return np.stack(out, 1)


def _radii(rig) -> np.ndarray:
    return np.array([c.radius for c in rig.capsules])


def _hand_distance(rig, euler, wrist_r, wrist_t, planes, capsule_mask=None) -> np.ndarray:
    """(B,) smallest signed distance from the selected capsules' surfaces to the object."""
    pts = posed_capsules(rig, euler)  # (B, C, S, 3)
    if capsule_mask is not None:
        pts = pts[:, capsule_mask]
        radii = _radii(rig)[capsule_mask]
    else:
        radii = _radii(rig)
    world = pts @ wrist_r.T + wrist_t
    b, c, s, _ = world.shape
    d = hull_sdf(world.reshape(-1, 3), planes).reshape(b, c, s).min(2) - radii[None]
    return d.min(1)


def close_fingers(rig, wrist_r: np.ndarray, wrist_t: np.ndarray, planes, margin: float = 0.0) -> np.ndarray:
    """Euler angles (15, 3) of a hand closed onto the object: every finger (and the thumb) bends
    joint by joint, proximal first, until the capsules from that joint outwards come within
    ``margin`` of the object (or the joint's bend limit)."""
    euler = np.zeros((NUM_JOINTS - 1, 3))
    cap_joint = np.array([c.joint for c in rig.capsules])
    for finger, joints in FINGER_JOINTS.items():
        limits = _THUMB_BEND_MAX if finger == "thumb" else tuple(_BEND_MAX[k] for k in range(3))
        for k, jid in enumerate(joints):
            mask = np.isin(cap_joint, joints[k:])
            lo = max(0.0, float(rig.limits[jid, 2, 0]))
            hi = min(limits[k], float(rig.limits[jid, 2, 1]))
            cand = np.linspace(lo, hi, SCAN_STEPS)
            batch = np.repeat(euler[None], SCAN_STEPS, 0)
            batch[:, jid - 1, 2] = cand
            d = _hand_distance(rig, batch, wrist_r, wrist_t, planes, mask)
            hit = np.flatnonzero(d <= margin)
            euler[jid - 1, 2] = cand[max(hit[0] - 1, 0)] if len(hit) else hi
    return euler


def grasp_frame(approach: np.ndarray) -> np.ndarray:
    """Wrist rotation (3, 3) for a horizontal approach direction: palm (-y) along ``approach``,
    hand z down (thumb up), x = y cross z (the fingers' axis, signed by the rig's side)."""
    a = approach / np.linalg.norm(approach)
    z = np.array([0.0, 0.0, -1.0])
    y = -a
    return np.stack([np.cross(y, z), y, z], axis=1)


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
) -> HOISequence:
    """A scripted grasp-and-carry of ``instance_id`` to ``target_position`` (3,) (the canonical
    origin's goal position; the orientation is kept) as an HOISequence (see the module docstring).

    ``task`` defaults to pick-up/lifted of the object; ``obstacle_id`` is needed by the
    ``through_obstacle`` variant; ``approach_direction`` (3,) overrides the automatic one
    (horizontal, towards the object along its thinner horizontal axis, from the goal's side).
    """
    if variant not in VARIANTS:
        raise SchemaError(f"variant: {variant!r} is not one of {VARIANTS}")
    target_position = np.asarray(target_position, dtype=np.float64)
    if target_position.shape != (3,):
        raise SchemaError(f"target_position: expected shape (3,), got {target_position.shape}")
    config = config or SimConfig()
    obj = scene.object(instance_id)
    r_obj, t_obj = obj.pose.rotation_matrix, obj.pose.translation
    body = body_spec(instance_id, obj.object_id, obj.params, r_obj, t_obj, obj.pose.scale, 1.0, config)
    world_hulls = [v @ r_obj.T + t_obj for v in body.hull_vertices]
    planes = []
    for v, f in zip(world_hulls, body.hull_faces):
        import trimesh

        planes.append(hull_halfspaces(trimesh.Trimesh(v, f, process=False)))
    allv = np.vstack(world_hulls)
    lo, hi = allv.min(0), allv.max(0)

    # approach along the thinner horizontal axis of the object (its world-frame footprint)
    if approach_direction is None:
        axes = [r_obj[:, 0], r_obj[:, 1]]
        axes = [np.array([a[0], a[1], 0.0]) / max(np.linalg.norm(a[:2]), 1e-9) for a in axes]
        widths = [np.ptp(allv @ a) for a in axes]
        a = axes[int(np.argmin(widths))]
        # the hand sits on the goal's side, so that carrying moves it away from the start
        # (an offset hand then never sweeps through the object it missed)
        toward_goal = np.asarray(target_position, dtype=np.float64)[:2] - t_obj[:2]
        if np.dot(a[:2], toward_goal) > 0 or (np.linalg.norm(toward_goal) < 1e-6 and a[1] < 0):
            a = -a
    else:
        a = np.asarray(approach_direction, dtype=np.float64)
        a = np.array([a[0], a[1], 0.0]) / np.linalg.norm(a[:2])
    rig = default_rig(side)
    sign = rig.mirror_sign
    wrist_r = grasp_frame(a)
    b = wrist_r[:, 0] * sign  # the fingers' direction in the world
    depth = float(np.ptp(allv @ a))
    if depth > MAX_GRASP_DEPTH:
        raise SchemaError(f"{instance_id}: {depth * 100:.1f} cm thick along the approach axis; the scripted power grasp "
                          f"wraps at most {MAX_GRASP_DEPTH * 100:.1f} cm")

    # wrist placement in the object's horizontal cross-section (hand frame: palm at y = 0)
    palm_half = max(c.radius for c in rig.capsules if c.joint == 0)
    mcp_x = float(np.mean([rig.joints[j][0] * sign for j in (1, 4, 7, 10)]))
    x_c = max(mcp_x - GRASP_BEHIND_MCP, MIN_GRASP_X)
    near = float((allv @ a).min())  # the near face along a
    mid_b = float(0.5 * ((allv @ b).min() + (allv @ b).max()))
    # height: the four fingers' band (hand z is world down) centred on the object's mid-height,
    # the lowest hand point TABLE_CLEARANCE above the table (which wins for short objects)
    caps0 = posed_capsules(rig, np.zeros((1, NUM_JOINTS - 1, 3)))[0]
    radii = _radii(rig)
    fingers = np.array([c.joint not in FINGER_JOINTS["thumb"] for c in rig.capsules])
    z_lo = float((caps0[..., 2] + radii[:, None]).max())  # hand z of the lowest world point
    z_f_hi = float((caps0[fingers][..., 2] - radii[fingers, None]).min())  # the fingers' highest world point
    z_centre = 0.5 * (z_lo + z_f_hi)
    top = scene.support.top_height
    wrist_z = max(0.5 * (lo[2] + hi[2]) + z_centre, top + z_lo + TABLE_CLEARANCE)
    wrist_t = _place_wrist(a, b, near - (palm_half + PALM_GAP), mid_b - x_c, wrist_z)

    shift = np.zeros(3)
    margin = 0.0
    if variant == "offset":
        shift = -(OFFSET_DISTANCE + PALM_GAP) * a
        margin = OFFSET_DISTANCE
    elif variant == "sunk":
        shift = (SINK_DEPTH + PALM_GAP) * a
    grasp_t = wrist_t + shift
    if variant == "sunk":
        closed = close_fingers(rig, wrist_r, wrist_t, planes, 0.0)  # the good closure, sunk with the palm
    else:
        closed = close_fingers(rig, wrist_r, grasp_t, planes, margin)
    if variant == "loose":
        closed = LOOSE_FRACTION * closed
    open_pose = np.zeros_like(closed)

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
    pre = grasp_t - APPROACH_DISTANCE * a
    s = min_jerk(np.linspace(0.0, 1.0, n_app))
    wrist[:n_app] = pre + np.outer(s, grasp_t - pre)
    wrist[n_app:] = obj_pos[n_app:] + offset
    rel_end = n_app + n_grasp + n_man + n_rel
    s = min_jerk(np.linspace(0.0, 1.0, n_ret))
    back = -RETREAT_DISTANCE * a + np.array([0.0, 0.0, RETREAT_LIFT])
    wrist[rel_end:] = wrist[rel_end - 1] + np.outer(s, back)

    euler = np.repeat(open_pose[None], total, 0)
    s = min_jerk(np.linspace(0.0, 1.0, n_close))
    euler[n_app:n_app + n_close] = s[:, None, None] * closed[None]
    euler[n_app + n_close:rel_end - n_rel] = closed
    s = min_jerk(np.linspace(0.0, 1.0, n_rel))
    euler[rel_end - n_rel:rel_end] = (1 - s)[:, None, None] * closed[None]

    hand = HandSequence(
        global_orient=np.tile(rot.matrix_to_axis_angle(wrist_r), (total, 1)),
        hand_pose=euler_to_hand_pose(rig, euler),
        transl=wrist,
        scale=1.0,
        side=side,
        fps=fps,
    )
    traj = ObjectTrajectory(instance_id, obj_pos, np.tile(r_obj, (total, 1, 1)), fps)
    bounds = np.cumsum([0, n_app, n_grasp, n_man, n_rel, n_ret])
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
            "grasp_offset_world": offset.tolist(),
            "obstacle_id": obstacle_id or "",
        },
    )


def _place_wrist(a: np.ndarray, b: np.ndarray, along_a: float, along_b: float, z: float) -> np.ndarray:
    """The point with horizontal coordinates (along_a, along_b) on the (a, b) axes and height z."""
    p = along_a * a + along_b * b
    p[2] = z
    return p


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


def control_scene(object_id: str, *, obstacle_xy=(0.0, 0.25), scene_id: str = "sim-control") -> Scene:
    """A table with the object ``obj`` (``object_id``) at its centre and a block ``obstacle``."""
    from photohoi_bench.core.types import Camera, SceneObject, SimilarityTransform, SupportSurface

    top = CONTROL_TABLE_TOP
    objs = (
        SceneObject("obj", object_id, SimilarityTransform(translation=np.array([0.0, 0.0, top]))),
        SceneObject("obstacle", "block", SimilarityTransform(translation=np.array([*obstacle_xy, top]))),
    )
    return Scene(scene_id, SupportSurface(top_height=top), objs, Camera.look_at([0.0, -1.0, 1.5], [0.0, 0.0, top]))


def static_hand_sequence(scene: Scene, *, frames: int = 30, transl=(0.2, 0.0, 0.95), global_orient=(0.0, 0.0, 0.0),
                         hand_pose=None) -> HOISequence:
    """A control: the hand held still in the air (never touching), the object planned to stay put."""
    obj = scene.object("obj")
    hp = np.zeros(45) if hand_pose is None else np.asarray(hand_pose)
    hand = HandSequence(np.tile(global_orient, (frames, 1)), np.tile(hp, (frames, 1)), np.tile(transl, (frames, 1)))
    traj = ObjectTrajectory("obj", np.tile(obj.pose.translation, (frames, 1)), np.tile(np.eye(3), (frames, 1, 1)))
    return HOISequence(scene.scene_id, "static", TaskSpec("pick_up", "obj", "lifted"), hand, traj,
                       (Phase("approach", 0, frames),))
