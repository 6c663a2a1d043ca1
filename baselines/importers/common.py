"""Shared steps of every importer: placement in the scene, phases, task, static grasps, fits.

Placement (all formats). The peer's object pose at frame 0, ``T_peer(0)`` (object-to-peer-world),
is aligned to the scene instance's pose ``T_scene`` (its rotation and translation; the scene's
scale is not applied to the peer's motion): every peer pose is mapped by
``W = T_scene T_peer(0)^-1``. So the object starts exactly where the scene has it and the
hand-object relative motion of the peer is kept; the peer's world up, units and origin (e.g.
Text2HOI's x/y centroid shift, GraspTTA's ``diag(1, -1, -1)`` flip) drop out. ``object_offset``
(``--option object_offset=x,y,z``, metres, in the scene object's canonical frame) says where the
peer's object origin sits on the library object when the two differ (a GRAB object centred on
its centroid vs a library object whose origin is its base).

Phases (sequences; :func:`infer_phases`): contact = some rig vertex within
:data:`CONTACT_DISTANCE_M` of the interaction object's surface (sampled, the scene's geometry at
the sequence's object pose); moving = the object more than :data:`MOVE_POSITION_M` or
:data:`MOVE_ANGLE_DEG` from its frame-0 pose. approach = until the first contact (or the first
motion, if earlier); grasp = until the object first moves; manipulation = until the object
stops for good (its pose within the thresholds of its final pose), or to the end when the hand
still touches it in the last frame (a pick-up that ends holding); release = until the last
contact; retreat = the rest. Empty phases are dropped; the phases tile the frames.

Static grasps (Grasp'D, GraspTTA give one hand pose and no motion; :func:`static_grasp_sequence`):
the documented naive timeline of this module's constants: the open (flat) hand approaches
:data:`APPROACH_DISTANCE_M` along the object-to-wrist direction, the fingers close to the grasp
(Euler-angle interpolation), a short hold, then the object follows a straight min-jerk lift of
:data:`LIFT_M` (pick-up tasks) or the planner's trajectory for the task (``plan.plan_task``),
the hand rigidly attached; for non-pick-up tasks the fingers open and the hand retreats.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.core.types import HandSequence, HOISequence, ObjectTrajectory, Phase, Scene, TaskSpec
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import default_rig, euler_to_hand_pose, forward, hand_pose_to_euler, make_params, rig_for
from photohoi_bench.hand.params import limit_violation

logger = logging.getLogger(__name__)

CONTACT_DISTANCE_M = 0.008
MOVE_POSITION_M = 0.005
MOVE_ANGLE_DEG = 3.0
SURFACE_SAMPLES = 6000

APPROACH_DISTANCE_M = 0.10
APPROACH_S = 0.8
CLOSE_S = 0.5
HOLD_S = 0.3
LIFT_M = 0.12
LIFT_S = 1.2
RELEASE_S = 0.4
RETREAT_S = 0.6
STATIC_FPS = 30.0


@dataclass(frozen=True)
class PeerMotion:
    """A peer's interaction converted to the rig, still in the PEER's world frame (metres).

    global_orient (T, 3) rig axis-angle; hand_pose (T, 45) rig axis-angle; wrist (T, 3) world wrist
    joint; object_rotations (T, 3, 3) and object_positions (T, 3): object-to-peer-world pose
    (column convention, x_world = R x + p); side; fps; static: one grasp without motion (T = 1);
    shape: (NUM_SHAPE,) the rig shape of the peer's hand (None: the default hand).
    """

    global_orient: np.ndarray
    hand_pose: np.ndarray
    wrist: np.ndarray
    object_rotations: np.ndarray
    object_positions: np.ndarray
    side: str
    fps: float
    static: bool = False
    fit_error_mm: dict = field(default_factory=dict)
    figures: dict = field(default_factory=dict)
    notes: tuple = ()
    shape: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = len(self.wrist)
        for name, a, shape in (("global_orient", self.global_orient, (t, 3)), ("hand_pose", self.hand_pose, (t, 45)),
                               ("wrist", self.wrist, (t, 3)), ("object_rotations", self.object_rotations, (t, 3, 3)),
                               ("object_positions", self.object_positions, (t, 3))):
            if np.shape(a) != shape:
                raise SchemaError(f"PeerMotion.{name}: expected shape {shape}, got {np.shape(a)}")
            if not np.all(np.isfinite(a)):
                raise SchemaError(f"PeerMotion.{name}: contains NaN or inf")
        if t < 1:
            raise SchemaError("PeerMotion: no frames")


# ---- options -------------------------------------------------------------------------------

def opt_bool(options: dict, key: str, default: bool) -> bool:
    v = options.get(key)
    if v is None:
        return default
    if str(v).lower() in ("1", "true", "yes", "on"):
        return True
    if str(v).lower() in ("0", "false", "no", "off"):
        return False
    raise SchemaError(f"--option {key}={v}: expected true or false")


def opt_vec3(options: dict, key: str, default=None) -> np.ndarray | None:
    v = options.get(key)
    if v is None:
        return None if default is None else np.asarray(default, np.float64)
    try:
        a = np.array([float(x) for x in str(v).split(",")])
    except ValueError:
        a = np.zeros(0)
    if a.shape != (3,):
        raise SchemaError(f"--option {key}={v}: expected three comma-separated numbers x,y,z")
    return a


def opt_float(options: dict, key: str, default: float) -> float:
    v = options.get(key)
    if v is None:
        return default
    try:
        return float(v)
    except ValueError:
        raise SchemaError(f"--option {key}={v}: expected a number") from None


def opt_int(options: dict, key: str, default: int) -> int:
    v = options.get(key)
    if v is None:
        return default
    try:
        return int(v)
    except ValueError:
        raise SchemaError(f"--option {key}={v}: expected an integer") from None


def check_options(fmt: str, options: dict | None, known: dict) -> dict:
    options = dict(options or {})
    unknown = sorted(set(options) - set(known) - {"object_offset"})
    if unknown:
        raise SchemaError(f"{fmt}: unknown option(s) {unknown} (known: {sorted(set(known) | {'object_offset'})})")
    return options


def load_mano(path, fmt: str):
    """The user's MANO file (hand.mano_loader), or None."""
    if path is None:
        return None
    from photohoi_bench.hand import load_mano_model

    try:
        return load_mano_model(path)
    except SchemaError as exc:
        raise SchemaError(f"{fmt}: --mano-model {path}: {exc}") from exc


# ---- scene, task ---------------------------------------------------------------------------

def choose_task(scene: Scene, object_instance: str | None, instruction: str | None) -> tuple[TaskSpec, list[str]]:
    """The task of the imported sequence and notes on how it was chosen.

    --instruction: parsed against the scene (rules-v1), its interaction object must be --object
    when both are given. Else the scene's first instruction on --object; else a pick-up
    (``pick_up``, ``lifted``). --object missing: the instruction's object, else the single
    interaction object of the scene's instructions, else an error listing the candidates."""
    notes = []
    ids = [o.instance_id for o in scene.objects]
    if object_instance is not None and object_instance not in ids:
        raise SchemaError(f"--object: {object_instance!r} is not in scene {scene.scene_id} (objects: {', '.join(ids)})")
    if instruction:
        from photohoi_bench.parse import parse_instruction

        task = parse_instruction(instruction, scene)
        if object_instance is not None and task.interaction_object != object_instance:
            raise SchemaError(f"--instruction: its interaction object is {task.interaction_object!r}, --object says {object_instance!r}")
        notes.append(f"task parsed from the instruction {instruction!r}")
        return task, notes
    if object_instance is None:
        cands = sorted({i.task.interaction_object for i in scene.instructions})
        if len(scene.objects) == 1:
            cands = ids
        if len(cands) != 1:
            raise SchemaError(f"--object: scene {scene.scene_id} has several candidate interaction objects "
                              f"({', '.join(cands or ids)}); name one")
        object_instance = cands[0]
        notes.append(f"interaction object inferred: {object_instance}")
    for ins in scene.instructions:
        if ins.task.interaction_object == object_instance:
            notes.append(f"task of the scene's instruction {ins.instruction_id}: {ins.text!r}")
            return ins.task, notes
    notes.append("no instruction on this object in the scene: task pick_up / lifted")
    return TaskSpec("pick_up", object_instance, "lifted", None, (object_instance,)), notes


def place_in_scene(motion: PeerMotion, scene: Scene, instance_id: str, object_offset: np.ndarray | None = None):
    """Map the peer's world onto the scene (module docstring). Returns world-frame
    (global_orient (T,3), wrist (T,3), object_rotations (T,3,3), object_positions (T,3))."""
    obj = scene.object(instance_id)
    r_s = obj.pose.rotation_matrix
    t_s = obj.pose.translation + (r_s @ (obj.pose.scale * object_offset) if object_offset is not None else 0.0)
    r0, p0 = motion.object_rotations[0], motion.object_positions[0]
    w_r = r_s @ r0.T
    w_t = t_s - w_r @ p0
    g = w_r @ rot.axis_angle_to_matrix(motion.global_orient)
    wrist = motion.wrist @ w_r.T + w_t
    orot = w_r @ motion.object_rotations
    opos = motion.object_positions @ w_r.T + w_t
    if object_offset is not None:  # the trajectory is of the scene object's origin
        off = obj.pose.scale * object_offset
        opos = opos - np.einsum("tij,j->ti", orot, off)
    return rot.matrix_to_axis_angle(g), wrist, _orthonormal(orot), opos


def _orthonormal(r: np.ndarray) -> np.ndarray:
    u, _, vt = np.linalg.svd(r)
    d = np.sign(np.linalg.det(u @ vt))
    u[..., :, -1] *= d[..., None]
    return u @ vt


def _surface_points(scene: Scene, instance_id: str) -> np.ndarray:
    """(N, 3) points on the instance's surface in its canonical frame, scaled."""
    import trimesh

    from photohoi_bench.objects import object_geometry

    obj = scene.object(instance_id)
    mesh = object_geometry(obj.object_id, obj.params).mesh
    pts, _ = trimesh.sample.sample_surface_even(mesh, SURFACE_SAMPLES, seed=0)
    return np.vstack([np.asarray(pts), np.asarray(mesh.vertices)]) * obj.pose.scale


def hand_object_distance(scene: Scene, instance_id: str, side: str, go, hp, wrist, orot, opos, shape=None) -> np.ndarray:
    """(T,) smallest distance (m) from a rig vertex (a hand of ``shape``) to the object's sampled
    surface per frame."""
    from scipy.spatial import cKDTree

    tree = cKDTree(_surface_points(scene, instance_id))
    rig = rig_for(side, 1.0, shape)
    out = np.empty(len(wrist))
    for s in range(0, len(wrist), 32):
        e = min(s + 32, len(wrist))
        v = forward(rig, make_params(hp[s:e], go[s:e], wrist[s:e])).vertices
        local = np.einsum("tji,tvj->tvi", orot[s:e], v - opos[s:e, None])
        d, _ = tree.query(local.reshape(-1, 3))
        out[s:e] = d.reshape(e - s, -1).min(1)
    return out


def object_moved(orot: np.ndarray, opos: np.ndarray, ref: int) -> np.ndarray:
    """(T,) bool: the object pose differs from frame ``ref``'s by the move thresholds."""
    dp = np.linalg.norm(opos - opos[ref], axis=1)
    dr = np.degrees(np.arccos(np.clip((np.trace(orot[ref].T @ orot, axis1=-2, axis2=-1) - 1) / 2, -1, 1)))
    return (dp > MOVE_POSITION_M) | (dr > MOVE_ANGLE_DEG)


def infer_phases(contact: np.ndarray, orot: np.ndarray, opos: np.ndarray) -> tuple[Phase, ...]:
    """Phases from per-frame contact (T,) bool and the object poses (module docstring rule)."""
    n = len(contact)
    moved0 = object_moved(orot, opos, 0)
    moved_end = object_moved(orot, opos, n - 1)
    first_c = int(np.argmax(contact)) if contact.any() else n
    first_m = int(np.argmax(moved0)) if moved0.any() else n
    g0 = min(first_c, first_m)
    if g0 >= n:
        return (Phase("approach", 0, n),)
    m0 = first_m
    m1 = (int(np.nonzero(moved_end)[0][-1]) + 1) if moved_end.any() else m0
    m1 = max(m1, m0) if m0 < n else n
    last_c = int(np.nonzero(contact)[0][-1]) + 1 if contact.any() else g0
    bounds = [("approach", 0, g0), ("grasp", g0, min(m0, n))]
    if m0 < n:
        if contact[-1]:  # still held at the end (a pick-up): no release
            m1 = n
        bounds.append(("manipulation", m0, m1))
        r = max(last_c, m1)
    else:
        bounds[1] = ("grasp", g0, max(last_c, g0 + 1))
        m1 = r = max(last_c, g0 + 1)
    bounds += [("release", m1, r), ("retreat", r, n)]
    return tuple(Phase(nm, int(a), int(b)) for nm, a, b in bounds if b > a)


# ---- static grasps ---------------------------------------------------------------------------

def _min_jerk(n: int) -> np.ndarray:
    u = np.linspace(0.0, 1.0, max(n, 1))
    return u**3 * (10 - 15 * u + 6 * u * u)


def _frames(seconds: float, fps: float) -> int:
    return max(int(round(seconds * fps)), 1)


def static_grasp_sequence(scene: Scene, task: TaskSpec, side: str, go, hp, wrist, orot0, opos0, fps: float = STATIC_FPS):
    """One world-frame grasp (go (3,), hp (45,), wrist (3,)) on the object at (orot0, opos0) ->
    (go (T,3), hp (T,45), wrist (T,3), orot (T,3,3), opos (T,3), phases, notes)."""
    rig = default_rig(side)
    notes = []
    if task.relation == "lifted":
        n_l = _frames(LIFT_S, fps)
        path_p = opos0 + np.outer(_min_jerk(n_l), [0.0, 0.0, LIFT_M])
        path_r = np.repeat(orot0[None], n_l, 0)
        notes.append(f"static grasp: naive straight lift of {LIFT_M} m over {LIFT_S} s")
    else:
        from photohoi_bench.plan.planner import plan_task

        plan = plan_task(scene, task)
        traj = plan.trajectory
        w = traj.rotation_matrices[0] @ orot0.T  # the plan starts at the scene pose = orot0
        path_r = traj.rotation_matrices
        path_p = traj.positions
        if not np.allclose(w, np.eye(3), atol=1e-6) or np.linalg.norm(traj.positions[0] - opos0) > 1e-6:
            notes.append("static grasp: the planned trajectory starts away from the placed object pose")
        notes.append(f"static grasp: object follows the planner's trajectory ({plan.strategy})")
    hold = task.action == "pick_up" or task.relation == "lifted"
    n_a, n_c, n_h = _frames(APPROACH_S, fps), _frames(CLOSE_S, fps), _frames(HOLD_S, fps)
    n_m = len(path_p) + n_h
    n_r = 0 if hold else _frames(RELEASE_S, fps)
    n_t = 0 if hold else _frames(RETREAT_S, fps)
    total = n_a + n_c + n_h + n_m + n_r + n_t
    k0 = n_a + n_c + n_h
    idx = np.clip(np.arange(total) - k0, 0, len(path_p) - 1)
    orot, opos = path_r[idx], path_p[idx]
    # hand rides rigidly: T_hand(t) = T_obj(t) T_obj(0)^-1 T_hand(0)
    rel = orot @ orot0.T
    g = rel @ rot.axis_angle_to_matrix(go)
    wr = np.einsum("tij,j->ti", rel, wrist - opos0) + opos
    away = wrist - opos0
    away = away / max(np.linalg.norm(away), 1e-9)
    pre = wrist + APPROACH_DISTANCE_M * away
    wr[:n_a] = pre + np.outer(_min_jerk(n_a), wrist - pre)
    grasp_e = hand_pose_to_euler(rig, np.asarray(hp)[None])[0]
    e = np.zeros((total, 15, 3))
    e[n_a:n_a + n_c] = _min_jerk(n_c)[:, None, None] * grasp_e
    end_m = k0 + n_m
    e[n_a + n_c:end_m] = grasp_e
    if n_r:
        e[end_m:end_m + n_r] = (1 - _min_jerk(n_r))[:, None, None] * grasp_e
        back = rel[end_m - 1] @ away
        wr[end_m + n_r:] = wr[end_m + n_r - 1] + np.outer(_min_jerk(n_t), APPROACH_DISTANCE_M * back + [0, 0, 0.05])
    names = ("approach", "grasp", "manipulation", "release", "retreat")
    counts = (n_a, n_c + n_h, n_m, n_r, n_t)
    b = np.cumsum((0, *counts))
    phases = tuple(Phase(nm, int(b[i]), int(b[i + 1])) for i, nm in enumerate(names) if counts[i])
    return rot.matrix_to_axis_angle(g), euler_to_hand_pose(rig, e), wr, orot, opos, phases, notes


# ---- resampling ------------------------------------------------------------------------------

def resample_motion(motion: PeerMotion, fps_out: float) -> PeerMotion:
    """Resample a motion to ``fps_out`` (positions linear, rotations SLERP, per joint)."""
    n = len(motion.wrist)
    if n == 1 or abs(fps_out - motion.fps) < 1e-9:
        return motion
    dur = (n - 1) / motion.fps
    m = int(np.floor(dur * fps_out + 1e-9)) + 1
    u = np.arange(m) / fps_out * motion.fps
    i0 = np.clip(np.floor(u).astype(int), 0, n - 2)
    a = u - i0

    def lin(x):
        return x[i0] + a.reshape(-1, *([1] * (x.ndim - 1))) * (x[i0 + 1] - x[i0])

    def slerp(r):  # r (n, ..., 3, 3)
        r0, r1 = r[i0], r[i0 + 1]
        out = np.empty_like(r0)
        for k in range(m):
            out[k] = rot.slerp_matrix(r0[k], r1[k], a[k])
        return out

    g = slerp(rot.axis_angle_to_matrix(motion.global_orient))
    hp = slerp(rot.axis_angle_to_matrix(motion.hand_pose.reshape(n, 15, 3)))
    orr = slerp(motion.object_rotations)
    return PeerMotion(rot.matrix_to_axis_angle(g), rot.matrix_to_axis_angle(hp).reshape(m, 45), lin(motion.wrist),
                      _orthonormal(orr), lin(motion.object_positions), motion.side, float(fps_out), motion.static,
                      dict(motion.fit_error_mm), {**motion.figures, "source_fps": motion.fps},
                      motion.notes + (f"resampled from {motion.fps:g} to {fps_out:g} fps (linear / SLERP)",), motion.shape)


# ---- assembly --------------------------------------------------------------------------------

def build_result(fmt: str, motion: PeerMotion, *, scene: Scene, object_instance: str | None, instruction: str | None,
                 options: dict, source: str):
    """Place ``motion`` in the scene, infer phases (or build the static timeline) -> ImportResult."""
    from baselines.importers.contract import ImportResult

    task, notes = choose_task(scene, object_instance, instruction)
    inst = task.interaction_object
    if "fps" in options and not motion.static:
        motion = resample_motion(motion, opt_float(options, "fps", motion.fps))
    offset = opt_vec3(options, "object_offset")
    go, wrist, orot, opos = place_in_scene(motion, scene, inst, offset)
    hp = motion.hand_pose
    fps = motion.fps
    if motion.static:
        go, hp, wrist, orot, opos, phases, extra = static_grasp_sequence(scene, task, motion.side, go[0], hp[0], wrist[0],
                                                                          orot[0], opos[0])
        fps = STATIC_FPS
        notes += extra
        d = hand_object_distance(scene, inst, motion.side, go, hp, wrist, orot, opos, motion.shape)
    else:
        d = hand_object_distance(scene, inst, motion.side, go, hp, wrist, orot, opos, motion.shape)
        phases = infer_phases(d <= CONTACT_DISTANCE_M, orot, opos)
    viol = np.degrees(limit_violation(default_rig(motion.side), hp))
    figures = {**motion.figures, "num_frames": float(len(wrist)), "fps": float(fps),
               "contact_frames": float(np.sum(d <= CONTACT_DISTANCE_M)), "min_hand_object_distance_mm": float(1e3 * d.min()),
               "limit_violation_deg_max": float(viol.max())}
    shape_kw = {} if motion.shape is None else {"shape": np.asarray(motion.shape, np.float64)}
    hand = HandSequence(global_orient=go, hand_pose=hp, transl=wrist, scale=1.0, side=motion.side, fps=fps, **shape_kw)
    seq = HOISequence(scene_id=scene.scene_id, method=f"import:{fmt}", task=task, hand=hand,
                      object_trajectory=ObjectTrajectory(inst, opos, orot, fps), phases=phases,
                      metadata={"import_format": fmt, "source": source, "options": dict(options),
                                "fit_error_mm": dict(motion.fit_error_mm), "notes": list(motion.notes) + notes})
    return ImportResult(seq, dict(motion.fit_error_mm), figures, tuple(motion.notes) + tuple(notes))
