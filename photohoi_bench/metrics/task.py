"""Task measures from a physics replay: TSR (task success) and SCR (scene constraints).

:func:`evaluate_task` judges one trial from the Scene, the method's kinematic HOISequence and the
backend's ReplayResult, and returns a :class:`TaskEvaluation`: every success condition with a
reason when it failed, ``tsr``/``scr`` flags, and the single failure category of the first
failed condition in :data:`CONDITION_ORDER`.

Conventions shared with the replay (``core.types.ReplayResult``): replay time ``t`` corresponds to
sequence frame ``t * fps`` (the replay starts at frame 0); ``object_positions`` and quaternions are
the pose of the object's canonical origin (the object frame is the canonical frame scaled by the
scene pose's scale, as for the planned trajectory); ``other_*`` are the other scene objects.
Camera-frame relations are judged on the support plane, with the scene camera's right and viewing
axes projected onto it ("left of" = towards the image's left, "behind" = farther from the camera).

Success Conditions (TSR: the instructed task was done)
    - ``replay_valid``: the simulation did not diverge and recorded finite samples.
    - ``carried`` (place, pick_up): during the manipulation phase the simulated object's centre
      of mass follows the planned motion within CARRY_POSITION_TOLERANCE_M (3 cm) and its
      orientation within CARRY_ROTATION_TOLERANCE_RAD (30 deg), both measured relative to the
      pose at the start of manipulation (the seat of the object in the grasp is not judged here), and no ``drop`` event occurs
      before the end of manipulation. Failing it is ``not_grasped`` if the object never moved
      more than CARRY_POSITION_TOLERANCE_M from its start, else ``dropped``.
    - ``pushed`` (push): the same with PUSH_POSITION_TOLERANCE_M (5 cm) and
      PUSH_ROTATION_TOLERANCE_RAD (45 deg); ``stays_on_support``: during manipulation the
      object's lowest point stays within PUSH_MAX_LIFT_M (2 cm) of the support top and it tilts
      at most PUSH_MAX_TILT_RAD (30 deg) (else ``unstable``).
    - ``held`` (pick_up): hand-object contact at the end of manipulation (else ``dropped``).
    - ``set_down`` (all but pick_up): no ``drop`` event after the end of manipulation: the hand
      let go of an object that already rested on a support, rather than releasing it in the air
      (a 20 cm release falls at ~2 m/s, far above the event's 0.3 m/s) (else ``dropped``).
    - ``released`` (all but pick_up): no hand-object contact once the sequence has ended
      (else ``relation_not_met``: the relation must hold without the hand).
    - ``relation`` (else ``relation_not_met``), at the last sample, goal at its simulated pose:
        * on: the object's centre of mass lies over the goal's footprint (xy convex hull) and its
          lowest point between the goal's support surface (``cavity_floor`` anchor, else its top)
          minus ON_HEIGHT_TOLERANCE_M (1 cm) and the goal's top plus ON_HEIGHT_TOLERANCE_M;
        * in: the centre of mass, seen at IN_PROBE_DEPTH_M (1 cm) below the goal's rim, is
          surrounded by the goal's walls (IN_ENCLOSURE_RAYS horizontal rays all hit it) and not
          inside its material; the lowest point is below the rim and above the cavity floor
          minus ON_HEIGHT_TOLERANCE_M; the centre of mass is at most IN_COM_ABOVE_RIM_M (2 cm)
          above the rim;
        * next_to: the footprints do not overlap by more than FOOTPRINT_OVERLAP_TOLERANCE_M
          (5 mm) and their horizontal gap is at most NEXT_TO_MAX_GAP_M (10 cm);
        * left_of / right_of / in_front_of / behind: the horizontal direction from the goal's to
          the object's centre of mass is within DIRECTION_MAX_ANGLE_RAD (45 deg) of the camera
          axis the relation names, the footprints do not overlap (as next_to) and their gap is at
          most DIRECTION_MAX_GAP_M (30 cm);
        * lifted (pick_up): at the end of manipulation the centre of mass is at least
          LIFT_MIN_HEIGHT_M (10 cm) above its start.
    - ``at_rest`` (all but pick_up; also an SCR condition): over the last REST_WINDOW_S (0.5 s)
      the centre of mass moves slower than REST_MAX_SPEED_M_S (1 cm/s) and turns slower than
      REST_MAX_ANGULAR_SPEED_RAD_S (0.2 rad/s) (else ``unstable``).

Success Conditions (SCR: the interaction respected the scene)
    - ``replay_valid`` as above.
    - ``scene_consistent``: the recovered scene passes
      :func:`photohoi_bench.recover.scene_files.check_physical_consistency` (else ``recover``).
    - ``kinematic_collision_free``: at every frame of the kinematic sequence neither the hand's
      capsules nor the planned object's convex hulls penetrate a non-target object's hulls
      (neither interaction nor goal object) by more than KINEMATIC_COLLISION_TOLERANCE_M (1 mm)
      beyond what the pair already shared at frame 0 (fcl, exact convex depth) (else
      ``collision``).
    - ``hand_penetration_free``: over every frame of the kinematic sequence's contact phases
      (grasp + manipulation; the whole sequence if it has neither, as
      :func:`photohoi_bench.metrics.geometric.contact_frames`), the hand mesh's deepest vertex
      inside the interaction object at its planned pose (the per-frame ID of
      :func:`photohoi_bench.metrics.geometric.interpenetration_depth`, object SDF) is at most
      HAND_OBJECT_MAX_PENETRATION_M (5 mm) (else ``penetration``). Physics cannot judge this:
      the simulator pushes a sunk hand out of the object (or squeezes it) instead of failing.
    - ``scene_undisturbed``: no other object's centre of mass moves more than
      SCENE_DISPLACEMENT_TOLERANCE_M (1 cm) from its first sample (else ``scene_disturbed``).
    - ``at_rest`` as above (all but pick_up).
    - ``placement_supported`` (all but pick_up): the object touches the support or the goal
      object at the last sample (``object_support_contacts``, and ``object_other_contacts`` of
      the goal when it is a simulated object; since judge-v2.2) (else ``unstable``).
    - ``placement_penetration_free``: at the last sample the object's hulls penetrate no other
      object's hulls by more than PLACEMENT_PENETRATION_TOLERANCE_M (3 mm; soft contacts settle
      with about 1 mm) and its lowest point is at most that far below the support top (else
      ``collision``).

TSR holds when all TSR conditions hold; SCR when all SCR conditions hold.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import trimesh

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.core.types import (
    CAMERA_FRAME_RELATIONS,
    FAILURE_CATEGORIES,
    HOISequence,
    ReplayResult,
    Scene,
)

logger = logging.getLogger(__name__)

__all__ = [
    "CONDITION_ORDER",
    "ConditionResult",
    "SceneGeometry",
    "TaskEvaluation",
    "evaluate_task",
    "hand_object_penetration",
    "scene_constraint_success",
    "task_success",
]

# --- thresholds (SI) ---------------------------------------------------------------------------
#: carried: simulated vs planned centre of mass during manipulation (ManipTrans uses ~5.8 cm)
CARRY_POSITION_TOLERANCE_M = 0.03
CARRY_ROTATION_TOLERANCE_RAD = np.radians(30.0)
#: pushing is less precise than carrying
PUSH_POSITION_TOLERANCE_M = 0.05
PUSH_ROTATION_TOLERANCE_RAD = np.radians(45.0)
PUSH_MAX_LIFT_M = 0.02
PUSH_MAX_TILT_RAD = np.radians(30.0)
#: on: lowest point vs the goal's support surface / top
ON_HEIGHT_TOLERANCE_M = 0.01
#: in: the enclosure probe sits this far below the rim
IN_PROBE_DEPTH_M = 0.01
IN_ENCLOSURE_RAYS = 8
IN_COM_ABOVE_RIM_M = 0.02
#: next_to and camera-frame relations
FOOTPRINT_OVERLAP_TOLERANCE_M = 0.005
NEXT_TO_MAX_GAP_M = 0.10
DIRECTION_MAX_ANGLE_RAD = np.radians(45.0)
DIRECTION_MAX_GAP_M = 0.30
#: lifted (GraspXL: lifted > 0.1 m)
LIFT_MIN_HEIGHT_M = 0.10
#: rest over the final window
REST_WINDOW_S = 0.5
REST_MAX_SPEED_M_S = 0.01
REST_MAX_ANGULAR_SPEED_RAD_S = 0.2
#: scene
SCENE_DISPLACEMENT_TOLERANCE_M = 0.01
KINEMATIC_COLLISION_TOLERANCE_M = 0.001
#: bounding spheres closer than this (m) send a frame to the broadphase (a float margin only)
_SPHERE_SLACK_M = 1e-6
PLACEMENT_PENETRATION_TOLERANCE_M = 0.003
#: hand_penetration_free: deepest hand vertex inside the interaction object on the contact frames.
#: A fingertip or palm pad compresses by a few millimetres under grasping forces, and a rigid
#: hand model stands in for that soft tissue by overlapping the object; the object SDF is
#: exact to well under a millimetre near the surface (2 mm grid, exact band). 5 mm lets a
#: firm grasp through and fails a hand sunk 1 cm into the object (ID ~ 11 mm); the scripted
#: good grasps measure 0 mm.
HAND_OBJECT_MAX_PENETRATION_M = 0.005
#: a planned object counts as moving (for sequences without a manipulation phase)
_MOVED_M = 0.01

#: evaluation order: the first failed condition names the trial's failure category
CONDITION_ORDER = (
    "replay_valid",
    "scene_consistent",
    "kinematic_collision_free",
    "hand_penetration_free",
    "carried",
    "pushed",
    "stays_on_support",
    "held",
    "set_down",
    "scene_undisturbed",
    "released",
    "relation",
    "at_rest",
    "placement_supported",
    "placement_penetration_free",
)
_MEASURES = {
    "replay_valid": ("tsr", "scr"),
    "scene_consistent": ("scr",),
    "kinematic_collision_free": ("scr",),
    "hand_penetration_free": ("scr",),
    "carried": ("tsr",),
    "pushed": ("tsr",),
    "stays_on_support": ("tsr",),
    "held": ("tsr",),
    "set_down": ("tsr",),
    "scene_undisturbed": ("scr",),
    "released": ("tsr",),
    "relation": ("tsr",),
    "at_rest": ("tsr", "scr"),
    "placement_supported": ("scr",),
    "placement_penetration_free": ("scr",),
}


@dataclass(frozen=True)
class ConditionResult:
    """One success condition: passed, the TSR/SCR it counts for, the category and the reason."""

    name: str
    passed: bool
    measures: tuple[str, ...]
    category: str | None = None
    reason: str = ""
    value: float | None = None

    def to_dict(self) -> dict:
        return {"name": self.name, "passed": self.passed, "measures": list(self.measures),
                "category": self.category, "reason": self.reason, "value": self.value}


@dataclass(frozen=True)
class TaskEvaluation:
    """The judge's verdict on one trial.

    ``conditions`` are in :data:`CONDITION_ORDER` (only those that apply to the action);
    ``failure_category`` is the category of the first failed one (None when TSR and SCR hold).
    """

    tsr: bool
    scr: bool
    conditions: tuple[ConditionResult, ...]
    failure_category: str | None
    failure_message: str = ""
    figures: dict[str, float] = field(default_factory=dict)

    def condition(self, name: str) -> ConditionResult:
        for c in self.conditions:
            if c.name == name:
                return c
        raise KeyError(f"no condition {name!r} (have {[c.name for c in self.conditions]})")

    @property
    def failed(self) -> tuple[ConditionResult, ...]:
        return tuple(c for c in self.conditions if not c.passed)

    @property
    def reasons(self) -> list[str]:
        """Human-readable ``name: reason`` of every failed condition."""
        return [f"{c.name}: {c.reason}" for c in self.failed]

    def to_dict(self) -> dict:
        return {"tsr": self.tsr, "scr": self.scr, "failure_category": self.failure_category,
                "failure_message": self.failure_message,
                "conditions": [c.to_dict() for c in self.conditions], "figures": dict(self.figures)}


# ----------------------------------------------------------------------------------------------
# scene geometry (meshes, hulls), cached per instance
# ----------------------------------------------------------------------------------------------
HullFn = Callable[[trimesh.Trimesh, str], list[trimesh.Trimesh]]


def _coacd_hulls(mesh: trimesh.Trimesh, name: str) -> list[trimesh.Trimesh]:
    from photohoi_bench.geometry.convex import convex_decomposition

    return convex_decomposition(mesh, name=name)


def convex_hull_only(mesh: trimesh.Trimesh, name: str) -> list[trimesh.Trimesh]:
    """A one-hull "decomposition" (exact for convex objects; fast, for tests and previews)."""
    return [mesh.convex_hull]


class SceneGeometry:
    """Object-frame meshes (canonical x scale), convex hulls and derived data of a scene.

    ``hull_fn(mesh, name)`` gives the convex pieces (default: the cached CoACD decomposition,
    the same hulls the physics uses); ``convex_fn(instance_id)``, when given, gives the
    object's :class:`~photohoi_bench.geometry.collision.ConvexSet` directly (a caller's cache
    of built sets) and ``hull_fn`` is then not used for it.
    """

    def __init__(self, scene: Scene, hull_fn: HullFn | None = None, convex_fn: Callable[[str], object] | None = None) -> None:
        self.scene = scene
        self.hull_fn = hull_fn or _coacd_hulls
        self.convex_fn = convex_fn
        self._mesh: dict[str, trimesh.Trimesh] = {}
        self._hulls: dict[str, object] = {}
        self._anchors: dict[str, dict[str, np.ndarray]] = {}

    def mesh(self, instance_id: str) -> trimesh.Trimesh:
        """Object-frame watertight mesh (the canonical mesh scaled by the scene pose's scale)."""
        if instance_id not in self._mesh:
            from photohoi_bench.objects import object_geometry

            obj = self.scene.object(instance_id)
            geom = object_geometry(obj.object_id, obj.params)
            mesh = geom.mesh.copy()
            mesh.apply_scale(obj.pose.scale)
            self._mesh[instance_id] = mesh
            self._anchors[instance_id] = {k: np.asarray(v) * obj.pose.scale for k, v in geom.anchors.items()}
        return self._mesh[instance_id]

    def anchors(self, instance_id: str) -> dict[str, np.ndarray]:
        self.mesh(instance_id)
        return self._anchors[instance_id]

    def com(self, instance_id: str) -> np.ndarray:
        """(3,) object-frame centre of mass (uniform density)."""
        return np.asarray(self.mesh(instance_id).center_mass, dtype=np.float64)

    def hull_vertices(self, instance_id: str) -> np.ndarray:
        """(H, 3) vertices of the mesh's convex hull (for lowest points)."""
        return np.asarray(self.mesh(instance_id).convex_hull.vertices, dtype=np.float64)

    def convex_set(self, instance_id: str):
        """A :class:`~photohoi_bench.geometry.collision.ConvexSet` of the object's hulls."""
        from photohoi_bench.geometry.collision import ConvexSet

        if instance_id not in self._hulls:
            if self.convex_fn is not None:
                self._hulls[instance_id] = self.convex_fn(instance_id)
            else:
                hulls = self.hull_fn(self.mesh(instance_id), instance_id)
                self._hulls[instance_id] = ConvexSet.from_hulls(hulls, name=instance_id)
        return self._hulls[instance_id]

    def scene_pose(self, instance_id: str) -> np.ndarray:
        """(4, 4) rigid object-to-world pose of the recovered scene."""
        return self.scene.object(instance_id).pose.rigid.matrix


# ----------------------------------------------------------------------------------------------
# small geometry helpers
# ----------------------------------------------------------------------------------------------
def _quat_to_matrix(q: np.ndarray) -> np.ndarray:
    from photohoi_bench.geometry.rotations import quat_to_matrix

    return quat_to_matrix(q)


def _rotation_angle(r: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (...,) rotation angle (rad)."""
    tr = np.trace(r, axis1=-2, axis2=-1)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


def _pose(rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rot
    m[:3, 3] = pos
    return m


def _footprint(points: np.ndarray) -> np.ndarray:
    """(P, 2) counter-clockwise xy convex hull of points (N, 3)."""
    from scipy.spatial import ConvexHull, QhullError

    xy = np.asarray(points)[:, :2]
    try:
        hull = ConvexHull(xy)
    except QhullError:
        return xy[[0]]
    return xy[hull.vertices]


def _point_in_polygon(p: np.ndarray, poly: np.ndarray) -> bool:
    """Whether xy point p lies in the convex CCW polygon (P, 2)."""
    if len(poly) < 3:
        return False
    e = np.roll(poly, -1, axis=0) - poly
    d = p[None] - poly
    return bool(np.all(e[:, 0] * d[:, 1] - e[:, 1] * d[:, 0] >= 0))


def _polygon_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Signed separation (m) of two convex polygons: > 0 gap, < 0 overlap depth (SAT)."""
    best = -np.inf
    for poly in (a, b):
        if len(poly) < 2:
            continue
        e = np.roll(poly, -1, axis=0) - poly
        n = np.stack([e[:, 1], -e[:, 0]], axis=1)
        n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        pa, pb = a @ n.T, b @ n.T  # (Pa, E), (Pb, E)
        sep = np.maximum(pb.min(axis=0) - pa.max(axis=0), pa.min(axis=0) - pb.max(axis=0))
        best = max(best, float(sep.max()))
    if best <= 0:
        return best
    # separated: the gap is the smallest vertex-edge distance
    return min(_vertex_edge_distance(a, b), _vertex_edge_distance(b, a))


def _vertex_edge_distance(a: np.ndarray, b: np.ndarray) -> float:
    if len(b) < 2:
        return float(np.linalg.norm(a - b[0], axis=1).min())
    p0, p1 = b, np.roll(b, -1, axis=0)
    seg = p1 - p0
    t = np.einsum("aei,ei->ae", a[:, None] - p0[None], seg) / np.maximum(np.einsum("ei,ei->e", seg, seg), 1e-24)
    closest = p0[None] + np.clip(t, 0, 1)[..., None] * seg[None]
    return float(np.linalg.norm(a[:, None] - closest, axis=2).min())


# ----------------------------------------------------------------------------------------------
# evaluation
# ----------------------------------------------------------------------------------------------
class _Trial:
    """Derived arrays of one trial, computed once."""

    def __init__(self, scene: Scene, seq: HOISequence, replay: ReplayResult, geo: SceneGeometry) -> None:
        self.scene, self.seq, self.replay, self.geo = scene, seq, replay, geo
        self.task = seq.task
        self.oid = seq.task.interaction_object
        self.goal = seq.task.goal_object
        self.fps = seq.object_trajectory.fps
        self.times = np.asarray(replay.times, dtype=np.float64)
        self.support_top = float(scene.support.top_height)

    def prepare(self) -> None:
        r, geo = self.replay, self.geo
        self.rot = _quat_to_matrix(r.object_quat_wxyz)  # (N, 3, 3)
        self.pos = np.asarray(r.object_positions, dtype=np.float64)
        self.com = np.einsum("nij,j->ni", self.rot, geo.com(self.oid)) + self.pos
        hv = geo.hull_vertices(self.oid)
        self.lowest = (np.einsum("nij,vj->nvi", self.rot, hv)[..., 2] + self.pos[:, None, 2]).min(axis=1)
        # planned pose at each sample time (linear in position, nearest frame in rotation)
        traj = self.seq.object_trajectory
        f = np.clip(self.times * self.fps, 0, traj.num_frames - 1)
        f0 = np.floor(f).astype(np.int64)
        f1 = np.minimum(f0 + 1, traj.num_frames - 1)
        w = (f - f0)[:, None]
        plan_pos = traj.positions[f0] * (1 - w) + traj.positions[f1] * w
        self.plan_rot = traj.rotation_matrices[np.round(f).astype(np.int64)]
        self.plan_com = np.einsum("nij,j->ni", self.plan_rot, geo.com(self.oid)) + plan_pos
        self.window = self._manipulation_window()

    def _manipulation_window(self) -> tuple[float, float]:
        ph = self.seq.phase("manipulation")
        if ph is not None:
            return ph.start / self.fps, (ph.end - 1) / self.fps
        traj = self.seq.object_trajectory
        moved = np.flatnonzero(np.linalg.norm(traj.positions - traj.positions[0], axis=1) > _MOVED_M)
        if len(moved) == 0:
            return 0.0, (traj.num_frames - 1) / self.fps
        return moved[0] / self.fps, moved[-1] / self.fps

    def samples_between(self, t0: float, t1: float) -> np.ndarray:
        eps = 0.5 * max(self.replay.record_dt, 1e-9)
        return np.flatnonzero((self.times >= t0 - eps) & (self.times <= t1 + eps))

    def sample_at(self, t: float) -> int:
        return int(np.clip(np.searchsorted(self.times, t + 0.5 * max(self.replay.record_dt, 1e-9)) - 1, 0, len(self.times) - 1))

    def other_index(self, instance_id: str) -> int | None:
        ids = list(self.replay.other_ids)
        return ids.index(instance_id) if instance_id in ids else None

    def final_pose(self, instance_id: str) -> np.ndarray:
        """(4, 4) simulated pose at the last sample (scene pose for objects the replay lacks)."""
        if instance_id == self.oid:
            return _pose(self.rot[-1], self.pos[-1])
        k = self.other_index(instance_id)
        if k is None:
            return self.geo.scene_pose(instance_id)
        q = self.replay.other_quat_wxyz[-1, k]
        return _pose(_quat_to_matrix(q), self.replay.other_positions[-1, k])

    def world_points(self, instance_id: str, pose: np.ndarray) -> np.ndarray:
        return self.geo.hull_vertices(instance_id) @ pose[:3, :3].T + pose[:3, 3]


def _cond(name: str, passed: bool, category: str | None = None, reason: str = "", value: float | None = None) -> ConditionResult:
    if category is not None and category not in FAILURE_CATEGORIES:
        raise ValueError(f"unknown failure category {category!r}")
    return ConditionResult(name, bool(passed), _MEASURES[name], None if passed else category, "" if passed else reason,
                           None if value is None else float(value))


def _replay_valid(t: _Trial) -> ConditionResult:
    r = t.replay
    if r.diverged:
        return _cond("replay_valid", False, "diverged", f"the simulation diverged{': ' + r.message if r.message else ''}")
    if r.num_samples < 2:
        return _cond("replay_valid", False, "sim_error", f"the replay recorded {r.num_samples} samples (need >= 2)")
    arrays = (r.times, r.object_positions, r.object_quat_wxyz, r.other_positions, r.other_quat_wxyz)
    if not all(np.all(np.isfinite(a)) for a in arrays):
        return _cond("replay_valid", False, "sim_error", "the replay contains NaN or inf poses")
    if r.object_id != t.oid:
        return _cond("replay_valid", False, "sim_error", f"the replay tracked {r.object_id!r}, the task's object is {t.oid!r}")
    return _cond("replay_valid", True)


def _scene_consistent(t: _Trial, problems: list[str] | None) -> ConditionResult:
    if problems is None:
        from photohoi_bench.recover.scene_files import check_physical_consistency

        problems = check_physical_consistency(t.scene)
    return _cond("scene_consistent", not problems, "recover", "; ".join(problems), len(problems))


def _tracking(t: _Trial, name: str, pos_tol: float, rot_tol: float) -> ConditionResult:
    t0, t1 = t.window
    idx = t.samples_between(t0, t1)
    if len(idx) == 0:
        return _cond(name, False, "sim_error", f"no replay sample in the manipulation window [{t0:.2f}, {t1:.2f}] s")
    # Tracking is judged relative to the grasp: the offset between simulated and planned pose at
    # the start of manipulation (the object seated in the hand) is removed, so that a few mm to
    # cm of shove while the fingers close (engine-dependent) is not called a failed carry; where
    # the object ends up is judged by ``relation``.
    k0 = idx[0]
    pos_err = np.linalg.norm((t.com[idx] - t.com[k0]) - (t.plan_com[idx] - t.plan_com[k0]), axis=1)
    sim_delta = np.einsum("nij,kj->nik", t.rot[idx], t.rot[k0])  # R_sim(t) R_sim(t0)^T
    plan_delta = np.einsum("nij,kj->nik", t.plan_rot[idx], t.plan_rot[k0])
    rot_err = _rotation_angle(np.einsum("nji,njk->nik", plan_delta, sim_delta))
    bad = np.flatnonzero((pos_err > pos_tol) | (rot_err > rot_tol))
    drops = [e for e in t.replay.events if e.kind == "drop" and e.time <= t1 + 1e-9]
    moved = float(np.linalg.norm(t.com[idx] - t.com[0], axis=1).max())
    planned = float(np.linalg.norm(t.plan_com[idx] - t.plan_com[idx[0]], axis=1).max())
    if len(bad) == 0 and not drops:
        return _cond(name, True, value=float(pos_err.max()))
    verb = "pushed" if name == "pushed" else "carried"
    if moved <= pos_tol:
        return _cond(name, False, "not_grasped",
                     f"the object was never {verb}: it moved {moved * 100:.1f} cm while the plan moved it {planned * 100:.1f} cm",
                     float(pos_err.max()))
    if len(bad):
        k = idx[bad[0]]
        why = (f"left the planned path at t = {t.times[k]:.2f} s (error {pos_err[bad[0]] * 100:.1f} cm, "
               f"{np.degrees(rot_err[bad[0]]):.0f} deg; tolerance {pos_tol * 100:.0f} cm, {np.degrees(rot_tol):.0f} deg)")
    else:
        why = f"drop event at t = {drops[0].time:.2f} s during manipulation"
    return _cond(name, False, "dropped", why, float(pos_err.max()))


def _stays_on_support(t: _Trial) -> ConditionResult:
    idx = t.samples_between(*t.window)
    lift = float((t.lowest[idx] - t.support_top).max()) if len(idx) else 0.0
    up = t.rot[idx][:, :, 2] if len(idx) else np.zeros((0, 3))
    tilt = float(np.arccos(np.clip(up[:, 2], -1, 1)).max()) if len(idx) else 0.0
    start_up = t.rot[0][:, 2]
    tilt = max(0.0, tilt - float(np.arccos(np.clip(start_up[2], -1, 1))))  # relative to the start
    if lift > PUSH_MAX_LIFT_M:
        return _cond("stays_on_support", False, "unstable", f"the pushed object left the support by {lift * 100:.1f} cm (max {PUSH_MAX_LIFT_M * 100:.0f} cm)", lift)
    if tilt > PUSH_MAX_TILT_RAD:
        return _cond("stays_on_support", False, "unstable", f"the pushed object tilted by {np.degrees(tilt):.0f} deg (max {np.degrees(PUSH_MAX_TILT_RAD):.0f})", tilt)
    return _cond("stays_on_support", True, value=lift)


def _held(t: _Trial) -> ConditionResult:
    k = t.sample_at(t.window[1])
    n = int(t.replay.hand_object_contacts[k])
    return _cond("held", n > 0, "dropped", f"no hand-object contact at the end of manipulation (t = {t.times[k]:.2f} s)", n)


def _set_down(t: _Trial) -> ConditionResult:
    t1 = t.window[1]
    drops = [e for e in t.replay.events if e.kind == "drop" and e.time > t1 + 1e-9]
    if drops:
        return _cond("set_down", False, "dropped",
                     f"the object fell after the manipulation (drop event at t = {drops[0].time:.2f} s: {drops[0].detail}); "
                     "it was released in the air instead of being set down", len(drops))
    return _cond("set_down", True, value=0)


def _released(t: _Trial) -> ConditionResult:
    after = np.flatnonzero(t.times > t.replay.sequence_end_time + 1e-9)
    idx = after if len(after) else np.array([len(t.times) - 1])
    touching = np.flatnonzero(t.replay.hand_object_contacts[idx] > 0)
    if len(touching):
        return _cond("released", False, "relation_not_met",
                     f"the hand still touches the object after the sequence (t = {t.times[idx[touching[0]]]:.2f} s); the relation must hold on its own",
                     len(touching))
    return _cond("released", True)


def _support_levels(t: _Trial, goal: str, pose: np.ndarray) -> tuple[float, float, np.ndarray]:
    """(floor z, top z, footprint) of the goal at ``pose``."""
    pts = t.world_points(goal, pose)
    top = float(pts[:, 2].max())
    anchors = t.geo.anchors(goal)
    floor = float((pose[:3, :3] @ anchors["cavity_floor"] + pose[:3, 3])[2]) if "cavity_floor" in anchors else top
    return floor, top, _footprint(pts)


def _relation(t: _Trial) -> ConditionResult:
    rel = t.task.relation
    com, low = t.com[-1], float(t.lowest[-1])
    if rel == "lifted":
        k = t.sample_at(t.window[1])
        rise = float(t.com[k, 2] - t.com[0, 2])
        return _cond("relation", rise >= LIFT_MIN_HEIGHT_M, "relation_not_met",
                     f"lifted {rise * 100:.1f} cm at the end of manipulation (need {LIFT_MIN_HEIGHT_M * 100:.0f} cm)", rise)
    if t.goal is None:
        raise SchemaError(f"TaskSpec: relation {rel!r} needs a goal object")
    gpose = t.final_pose(t.goal)
    if rel == "on":
        floor, top, fp = _support_levels(t, t.goal, gpose)
        over = _point_in_polygon(com[:2], fp)
        if not over:
            return _cond("relation", False, "relation_not_met", f"the object's centre is not over {t.goal}'s footprint")
        if low < floor - ON_HEIGHT_TOLERANCE_M or low > top + ON_HEIGHT_TOLERANCE_M:
            return _cond("relation", False, "relation_not_met",
                         f"the object's lowest point is at {low * 100:.1f} cm, {t.goal}'s surface spans {floor * 100:.1f}-{top * 100:.1f} cm (tolerance {ON_HEIGHT_TOLERANCE_M * 100:.0f} cm)", low)
        return _cond("relation", True, value=low - floor)
    if rel == "in":
        return _relation_in(t, gpose, com, low)
    opts = _footprint(t.world_points(t.oid, _pose(t.rot[-1], t.pos[-1])))
    gpts = t.world_points(t.goal, gpose)
    gap = _polygon_gap(opts, _footprint(gpts))
    if gap < -FOOTPRINT_OVERLAP_TOLERANCE_M:
        return _cond("relation", False, "relation_not_met", f"the object overlaps {t.goal}'s footprint by {-gap * 100:.1f} cm", gap)
    if rel == "next_to":
        return _cond("relation", gap <= NEXT_TO_MAX_GAP_M, "relation_not_met",
                     f"the object is {gap * 100:.1f} cm from {t.goal} (max {NEXT_TO_MAX_GAP_M * 100:.0f} cm)", gap)
    if rel in CAMERA_FRAME_RELATIONS:
        if gap > DIRECTION_MAX_GAP_M:
            return _cond("relation", False, "relation_not_met", f"the object is {gap * 100:.1f} cm from {t.goal} (max {DIRECTION_MAX_GAP_M * 100:.0f} cm)", gap)
        gcom = gpose[:3, :3] @ t.geo.com(t.goal) + gpose[:3, 3]
        axis = camera_axis(t.scene, rel)
        d = (com - gcom)[:2]
        if np.linalg.norm(d) < 1e-9:
            return _cond("relation", False, "relation_not_met", f"the object is centred on {t.goal}")
        ang = float(np.arccos(np.clip(d @ axis / np.linalg.norm(d), -1, 1)))
        return _cond("relation", ang <= DIRECTION_MAX_ANGLE_RAD, "relation_not_met",
                     f"seen from the camera the object is {np.degrees(ang):.0f} deg off '{rel.replace('_', ' ')}' {t.goal} (max {np.degrees(DIRECTION_MAX_ANGLE_RAD):.0f} deg)", ang)
    raise SchemaError(f"TaskSpec.relation: no success condition for {rel!r}")


def camera_axis(scene: Scene, relation: str) -> np.ndarray:
    """(2,) unit xy direction, on the support plane, that a camera-frame relation names.

    The camera's x axis (image right) and z axis (viewing direction) are projected onto the
    horizontal plane; a camera looking straight down uses image-up (-y) for "behind".
    """
    r = scene.camera.pose.rotation_matrix
    right = r[:, 0][:2]
    away = r[:, 2][:2]
    if np.linalg.norm(away) < 1e-3:
        away = -r[:, 1][:2]
    right, away = right / np.linalg.norm(right), away / np.linalg.norm(away)
    return {"left_of": -right, "right_of": right, "in_front_of": -away, "behind": away}[relation]


def _relation_in(t: _Trial, gpose: np.ndarray, com: np.ndarray, low: float) -> ConditionResult:
    goal_mesh = t.geo.mesh(t.goal).copy()
    goal_mesh.apply_transform(gpose)
    anchors = t.geo.anchors(t.goal)
    rim = float((gpose[:3, :3] @ anchors["rim_top"] + gpose[:3, 3])[2]) if "rim_top" in anchors else float(goal_mesh.bounds[1, 2])
    floor = float((gpose[:3, :3] @ anchors["cavity_floor"] + gpose[:3, 3])[2]) if "cavity_floor" in anchors else float(goal_mesh.bounds[0, 2])
    z = rim - min(IN_PROBE_DEPTH_M, 0.5 * max(rim - floor, 0.0))
    probe = np.array([com[0], com[1], z])
    from photohoi_bench.geometry.sdf import inside_mesh

    if inside_mesh(goal_mesh, probe[None])[0]:
        return _cond("relation", False, "relation_not_met", f"the object's centre is over {t.goal}'s wall, not its opening")
    ang = np.linspace(0, 2 * np.pi, IN_ENCLOSURE_RAYS, endpoint=False)
    dirs = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], axis=1)
    hits = goal_mesh.ray.intersects_any(np.tile(probe, (len(dirs), 1)), dirs)
    if not np.all(hits):
        return _cond("relation", False, "relation_not_met", f"the object's centre is outside {t.goal}'s opening ({int(np.sum(~hits))} of {len(dirs)} directions are open)")
    if not (floor - ON_HEIGHT_TOLERANCE_M <= low < rim):
        return _cond("relation", False, "relation_not_met", f"the object's lowest point {low * 100:.1f} cm is not inside {t.goal} (floor {floor * 100:.1f} cm, rim {rim * 100:.1f} cm)", low)
    if com[2] > rim + IN_COM_ABOVE_RIM_M:
        return _cond("relation", False, "relation_not_met", f"the object's centre is {(com[2] - rim) * 100:.1f} cm above {t.goal}'s rim (max {IN_COM_ABOVE_RIM_M * 100:.0f} cm)", com[2] - rim)
    return _cond("relation", True, value=rim - com[2])


def _at_rest(t: _Trial) -> ConditionResult:
    idx = np.flatnonzero(t.times >= t.times[-1] - REST_WINDOW_S - 1e-9)
    if len(idx) < 2:
        idx = np.arange(max(len(t.times) - 2, 0), len(t.times))
    dt = np.diff(t.times[idx])
    dt = np.where(dt > 0, dt, np.inf)
    speed = float((np.linalg.norm(np.diff(t.com[idx], axis=0), axis=1) / dt).max())
    rel = np.einsum("nji,njk->nik", t.rot[idx[:-1]], t.rot[idx[1:]])
    omega = float((_rotation_angle(rel) / dt).max())
    if speed > REST_MAX_SPEED_M_S:
        return _cond("at_rest", False, "unstable", f"still moving at {speed * 100:.1f} cm/s at the end (max {REST_MAX_SPEED_M_S * 100:.0f} cm/s)", speed)
    if omega > REST_MAX_ANGULAR_SPEED_RAD_S:
        return _cond("at_rest", False, "unstable", f"still turning at {omega:.2f} rad/s at the end (max {REST_MAX_ANGULAR_SPEED_RAD_S} rad/s)", omega)
    return _cond("at_rest", True, value=speed)


def _scene_undisturbed(t: _Trial) -> ConditionResult:
    r = t.replay
    worst, who = 0.0, ""
    for k, oid in enumerate(r.other_ids):
        if oid not in {o.instance_id for o in t.scene.objects}:
            continue
        rot = _quat_to_matrix(r.other_quat_wxyz[:, k])
        com = np.einsum("nij,j->ni", rot, t.geo.com(oid)) + r.other_positions[:, k]
        d = float(np.linalg.norm(com - com[0], axis=1).max())
        if d > worst:
            worst, who = d, oid
    return _cond("scene_undisturbed", worst <= SCENE_DISPLACEMENT_TOLERANCE_M, "scene_disturbed",
                 f"{who} was displaced by {worst * 100:.1f} cm (max {SCENE_DISPLACEMENT_TOLERANCE_M * 100:.0f} cm)", worst)


def _placement_supported(t: _Trial) -> ConditionResult:
    # the support's contacts and, when the goal is one of the simulated objects (a plate, a bowl),
    # the goal's: an apple resting on the plate touches only the plate (before judge-v2.2 only
    # the support counted, failing every placement that rests on a goal object alone)
    r = t.replay
    n = int(r.object_support_contacts[-1])
    if t.goal is not None and t.goal in r.other_ids:
        n += int(r.object_other_contacts[-1, r.other_ids.index(t.goal)])
    return _cond("placement_supported", n > 0, "unstable", "the object touches neither the support nor the goal at the end", n)


def _placement_penetration_free(t: _Trial) -> ConditionResult:
    from photohoi_bench.geometry.collision import penetration_depth

    pose = t.final_pose(t.oid)
    mine = t.geo.convex_set(t.oid)
    worst, who = 0.0, ""
    for o in t.scene.objects:
        if o.instance_id == t.oid:
            continue
        d = penetration_depth(mine, pose, t.geo.convex_set(o.instance_id), t.final_pose(o.instance_id))
        if d > worst:
            worst, who = d, o.instance_id
    sink = t.support_top - float(t.lowest[-1])
    if sink > worst:
        worst, who = sink, t.scene.support.instance_id
    return _cond("placement_penetration_free", worst <= PLACEMENT_PENETRATION_TOLERANCE_M, "collision",
                 f"the placed object penetrates {who} by {worst * 1000:.1f} mm (max {PLACEMENT_PENETRATION_TOLERANCE_M * 1000:.0f} mm)", worst)


def kinematic_collisions(scene: Scene, sequence: HOISequence, geometry: SceneGeometry | None = None, *, rig=None) -> list[tuple[int, str, str, float]]:
    """Collisions of the hand capsules and the planned object with non-target objects.

    Checks every frame of the kinematic sequence (fcl broadphase, exact convex depth) against
    the objects that are neither the interaction nor the goal object at their scene poses.

    Returns:
        (frame, what, other, depth m) for every frame and pair deeper than
        KINEMATIC_COLLISION_TOLERANCE_M beyond the pair's frame-0 depth; ``what`` is
        ``"object"`` or ``"hand:<capsule>"``.
    """
    from photohoi_bench.geometry.collision import CollisionWorld, penetration_depth
    from photohoi_bench.hand import forward, make_params
    from photohoi_bench.hand.rig import rig_for

    geo = geometry or SceneGeometry(scene)
    task = sequence.task
    others = [o.instance_id for o in scene.objects if o.instance_id not in (task.interaction_object, task.goal_object)]
    if not others:
        return []
    rig = rig or rig_for(sequence.hand.side, 1.0, sequence.hand.shape)
    hand = sequence.hand
    n = hand.num_frames
    params = make_params(hand_pose=hand.hand_pose, global_orient=hand.global_orient, transl=hand.transl,
                         scale=np.full(n, float(hand.scale)))
    out = forward(rig, params)
    caps, cap_poses = _capsule_sets(rig, out, float(hand.scale))
    world = CollisionWorld()
    for oid in others:
        world.add(geo.convex_set(oid), geo.scene_pose(oid), name=oid)
    obj_set = geo.convex_set(task.interaction_object)
    traj = sequence.object_trajectory
    world.add(obj_set, _pose(traj.rotation_matrices[0], traj.positions[0]), name="object")
    for c, cs in enumerate(caps):
        world.add(cs, cap_poses[0, c], name=f"hand:{rig.capsules[c].name}")
    sets = {"object": obj_set, **{f"hand:{rig.capsules[c].name}": cs for c, cs in enumerate(caps)}}
    cap_index = {f"hand:{rig.capsules[c].name}": c for c in range(len(caps))}
    other_set = set(others)
    baseline: dict[tuple[str, str], float] = {}
    found = []

    def depth(mover: str, other: str, mover_pose: np.ndarray) -> float:
        # the largest exact hull-pair depth; pairs whose bounding spheres or fcl say apart have 0
        return penetration_depth(sets[mover], mover_pose, geo.convex_set(other), geo.scene_pose(other))

    for f in np.flatnonzero(_frames_near_others(sets, cap_poses, traj, [(geo.convex_set(o), geo.scene_pose(o)) for o in others])):
        f = int(f)
        obj_pose = _pose(traj.rotation_matrices[f], traj.positions[f])
        world.set_pose("object", obj_pose)
        for name, c in cap_index.items():
            world.set_pose(name, cap_poses[f, c])
        for a, b in world.colliding_pairs():
            mover, other = (a, b) if b in other_set else (b, a)
            if other not in other_set or mover in other_set:
                continue
            mpose = obj_pose if mover == "object" else cap_poses[f, cap_index[mover]]
            d = depth(mover, other, mpose)
            key = (mover, other)
            if f == 0:
                baseline[key] = d
            if d > baseline.get(key, 0.0) + KINEMATIC_COLLISION_TOLERANCE_M:
                found.append((f, mover, other, d))
    return found


def _bounding_sphere(cs) -> tuple[np.ndarray, float]:
    """A sphere (centre, radius) in a ConvexSet's own frame that contains all its hulls."""
    centre = np.vstack(cs.hull_vertices).mean(axis=0)
    return centre, float(max(np.linalg.norm(v - centre, axis=1).max() for v in cs.hull_vertices))


def _frames_near_others(sets: dict, cap_poses: np.ndarray, traj, others: list) -> np.ndarray:
    """(T,) bool: the frames where a mover's bounding sphere (the object's or a capsule's) meets
    a non-target object's; elsewhere nothing can collide, so the broadphase is skipped there."""
    spheres = [_bounding_sphere(cs) for cs, _ in others]
    oc = np.array([pose[:3, :3] @ c + pose[:3, 3] for (c, _), (_, pose) in zip(spheres, others)])  # (O, 3)
    orad = np.array([r for _, r in spheres])
    c_obj, r_obj = _bounding_sphere(sets["object"])
    movers_c = [np.einsum("tij,j->ti", traj.rotation_matrices, c_obj) + traj.positions]  # (T, 3) each
    movers_r = [r_obj]
    for k, name in enumerate(n for n in sets if n != "object"):
        c, r = _bounding_sphere(sets[name])
        movers_c.append(np.einsum("tij,j->ti", cap_poses[:, k, :3, :3], c) + cap_poses[:, k, :3, 3])
        movers_r.append(r)
    mc = np.stack(movers_c, axis=1)  # (T, M, 3)
    gap = np.linalg.norm(mc[:, :, None] - oc[None, None], axis=3) - np.array(movers_r)[None, :, None] - orad[None, None]
    return (gap <= _SPHERE_SLACK_M).any(axis=(1, 2))


def _capsule_sets(rig, out, scale: float):
    """Convex polytopes of the rig capsules (local frame: segment along +z from the origin) and
    their per-frame poses (T, C, 4, 4)."""
    sets, poses = [], []
    joint = np.array([c.joint for c in rig.capsules])
    rot = out.joint_transforms[:, joint, :3, :3]  # (T, C, 3, 3)
    origin = out.joints[:, joint]
    for c, cap in enumerate(rig.capsules):
        a = (np.asarray(cap.start) - rig.joints[cap.joint]) * scale
        b = (np.asarray(cap.end) - rig.joints[cap.joint]) * scale
        length = float(np.linalg.norm(b - a))
        z = (b - a) / max(length, 1e-12)
        x = np.cross(z, [1.0, 0, 0]) if abs(z[0]) < 0.9 else np.cross(z, [0, 1.0, 0])
        x /= np.linalg.norm(x)
        local = np.stack([x, np.cross(z, x), z], axis=1)  # capsule-local -> joint-local
        sets.append(_capsule_set(float(cap.radius * scale), length, cap.name))
        m = np.tile(np.eye(4), (len(rot), 1, 1))
        m[:, :3, :3] = rot[:, c] @ local
        m[:, :3, 3] = origin[:, c] + np.einsum("tij,j->ti", rot[:, c], a)
        poses.append(m)
    return sets, np.stack(poses, axis=1)


@functools.lru_cache(maxsize=256)
def _capsule_set(radius: float, length: float, name: str):
    """The ConvexSet of one capsule polytope (cached: the same rig and scale recur every trial;
    callers pass poses explicitly and never move the set itself)."""
    from photohoi_bench.geometry.collision import ConvexSet

    return ConvexSet.from_hulls([_capsule_mesh(radius, length)], name=name)


def _capsule_mesh(radius: float, length: float, sides: int = 10) -> trimesh.Trimesh:
    """An inscribed polytope of a capsule along +z from 0 to ``length``."""
    ang = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    pts = []
    for lat in (0.0, np.pi / 4):
        r, h = radius * np.cos(lat), radius * np.sin(lat)
        ring = np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)
        pts += [np.c_[ring, np.full(sides, -h)], np.c_[ring, np.full(sides, length + h)]]
    pts += [np.array([[0, 0, -radius], [0, 0, length + radius]])]
    return trimesh.convex.convex_hull(np.vstack(pts))


def _kinematic_collision_free(t: _Trial) -> ConditionResult:
    hits = kinematic_collisions(t.scene, t.seq, t.geo)
    if not hits:
        return _cond("kinematic_collision_free", True, value=0.0)
    f, mover, other, d = max(hits, key=lambda h: h[3])
    first = hits[0]
    who = "the carried object" if first[1] == "object" else f"the hand ({first[1][5:]})"
    return _cond("kinematic_collision_free", False, "collision",
                 f"{who} passes through {first[2]} at frame {first[0]} (deepest {d * 1000:.1f} mm at frame {f}; "
                 f"{len({h[0] for h in hits})} frames)", d)


def hand_object_penetration(scene: Scene, sequence: HOISequence, measure_object=None, *, rig=None) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame hand-object interpenetration depth (m) on every contact-phase frame.

    The frames are :func:`~photohoi_bench.metrics.geometric.contact_frames` with K = all frames
    (grasp + manipulation, or the whole sequence without them); the depth is the per-frame ID
    of :func:`~photohoi_bench.metrics.geometric.interpenetration_depth` against the
    interaction object at its planned pose. ``measure_object`` is the prepared object
    (:func:`~photohoi_bench.metrics.geometric.prepare_scene_object`; default: prepared here).

    Returns:
        (frames (K,) int64, depth (K,) m).
    """
    from photohoi_bench.metrics import geometric as gm

    obj = measure_object or gm.prepare_scene_object(scene.object(sequence.task.interaction_object))
    frames = gm.contact_frames(sequence, max(sequence.num_frames, 1))
    verts, _, _ = gm.hand_surface(sequence, frames, rig)
    return frames, gm.interpenetration_depth(verts, obj, gm.object_poses_at(sequence, frames))


def _hand_penetration_free(t: _Trial, measure_object) -> ConditionResult:
    frames, depth = hand_object_penetration(t.scene, t.seq, measure_object)
    if len(depth) == 0:
        return _cond("hand_penetration_free", True, value=0.0)
    k = int(np.argmax(depth))
    worst = float(depth[k])
    deep = int(np.count_nonzero(depth > HAND_OBJECT_MAX_PENETRATION_M))
    return _cond("hand_penetration_free", worst <= HAND_OBJECT_MAX_PENETRATION_M, "penetration",
                 f"the hand is {worst * 1000:.1f} mm deep inside {t.oid} at frame {int(frames[k])} "
                 f"(max {HAND_OBJECT_MAX_PENETRATION_M * 1000:.0f} mm; {deep} of {len(depth)} contact frames deeper)", worst)


def evaluate_task(
    scene: Scene,
    sequence: HOISequence,
    replay: ReplayResult,
    *,
    geometry: SceneGeometry | None = None,
    scene_problems: list[str] | None = None,
    measure_object=None,
) -> TaskEvaluation:
    """Judge one trial: TSR, SCR, every condition and the failure category.

    Args:
        scene: the recovered scene the method was given (what the simulator used).
        sequence: the method's kinematic output.
        replay: the physics replay of ``sequence`` in ``scene``.
        geometry: meshes/hulls of the scene (default: CoACD hulls from the cache).
        scene_problems: precomputed ``check_physical_consistency(scene)`` (skips recomputing).
        measure_object: the interaction object prepared for the geometric measures
            (:func:`~photohoi_bench.metrics.geometric.prepare_scene_object`; default: prepared
            here, memoised per mesh).
    """
    if sequence.task.interaction_object not in {o.instance_id for o in scene.objects}:
        raise SchemaError(f"sequence.task.interaction_object: {sequence.task.interaction_object!r} is not in scene {scene.scene_id}")
    geo = geometry or SceneGeometry(scene)
    t = _Trial(scene, sequence, replay, geo)
    action = sequence.task.action
    conds = [_replay_valid(t)]
    valid = conds[0].passed
    if valid:
        t.prepare()
    conds.append(_scene_consistent(t, scene_problems))
    conds.append(_kinematic_collision_free(t))
    conds.append(_hand_penetration_free(t, measure_object))
    if valid:
        pick = action == "pick_up" or sequence.task.relation == "lifted"
        if action == "push":
            conds += [_tracking(t, "pushed", PUSH_POSITION_TOLERANCE_M, PUSH_ROTATION_TOLERANCE_RAD), _stays_on_support(t)]
        else:
            conds.append(_tracking(t, "carried", CARRY_POSITION_TOLERANCE_M, CARRY_ROTATION_TOLERANCE_RAD))
        if pick:
            conds.append(_held(t))
        else:
            conds.append(_set_down(t))
        conds.append(_scene_undisturbed(t))
        if not pick:
            conds.append(_released(t))
        conds.append(_relation(t))
        if not pick:
            conds += [_at_rest(t), _placement_supported(t)]
        conds.append(_placement_penetration_free(t))
    conds.sort(key=lambda c: CONDITION_ORDER.index(c.name))
    tsr = all(c.passed for c in conds if "tsr" in c.measures)
    scr = all(c.passed for c in conds if "scr" in c.measures)
    first = next((c for c in conds if not c.passed), None)
    figures = {}
    if valid:
        figures = {"final_com_z_m": float(t.com[-1, 2]), "final_lowest_z_m": float(t.lowest[-1])}
    return TaskEvaluation(tsr=tsr, scr=scr, conditions=tuple(conds),
                          failure_category=None if first is None else first.category,
                          failure_message="" if first is None else f"{first.name}: {first.reason}",
                          figures=figures)


def task_success(scene: Scene, sequence: HOISequence, replay: ReplayResult, **kwargs) -> bool:
    """TSR of one trial (the registry's ``tsr``)."""
    return evaluate_task(scene, sequence, replay, **kwargs).tsr


def scene_constraint_success(scene: Scene, sequence: HOISequence, replay: ReplayResult, **kwargs) -> bool:
    """SCR of one trial (the registry's ``scr``)."""
    return evaluate_task(scene, sequence, replay, **kwargs).scr
