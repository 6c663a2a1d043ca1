"""The typed data model: every stage exchanges only these records.

Conventions (see ARCHITECTURE.md): SI units; world frame right-handed with z up; rotations as
3x3 matrices (``rotation_matrix`` fields) or unit quaternions in (w, x, y, z) order
(``quat_wxyz`` fields); sequences at 30 fps unless ``fps`` says otherwise.

Each record is a frozen dataclass with ``to_dict``/``from_dict``, ``save_json``/``load_json`` and
``save_npz``/``load_npz`` (see :mod:`photohoi_bench.core.records`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.core.records import Record, array_field

DEFAULT_FPS = 30.0

# The task vocabulary. Actions condition the contact prior (paper Eq. vlm_parse: a); relations
# define the goal of the object motion (r).
ACTIONS = ("place", "pick_up", "push", "pour", "hand_over", "use")
RELATIONS = ("on", "in", "next_to", "left_of", "right_of", "in_front_of", "behind", "lifted")
# Relations that are judged in the camera frame (left/right/front/behind as seen in the photo).
CAMERA_FRAME_RELATIONS = ("left_of", "right_of", "in_front_of", "behind")
# Relations that need no goal object.
GOAL_FREE_RELATIONS = ("lifted",)

PHASES = ("approach", "grasp", "manipulation", "release", "retreat")
HAND_SIDES = ("right", "left")
# Length of a hand shape vector (photohoi_bench.hand.shape.HAND_SHAPE_NAMES; zeros = default rig).
NUM_HAND_SHAPE = 33

# Every failed trial carries exactly one of these (protocol runner, results store, reports).
FAILURE_CATEGORIES = (
    "parse",
    "recover",
    "plan",
    "synthesis",
    "sim_error",
    "diverged",
    "not_grasped",
    "dropped",
    "relation_not_met",
    "collision",
    "penetration",
    "scene_disturbed",
    "unstable",
    "timeout",
    "internal",
)

_ORTHO_TOL = 1e-5


def _check_rotation(name: str, rot: np.ndarray) -> None:
    """Rotation matrices (..., 3, 3) must be orthonormal with det +1."""
    eye = np.eye(3)
    err = np.abs(np.einsum("...ji,...jk->...ik", rot, rot) - eye).max() if rot.size else 0.0
    if err > _ORTHO_TOL:
        raise SchemaError(f"{name}: not orthonormal (max |R^T R - I| = {err:.2e})")
    if rot.size and np.any(np.linalg.det(rot) < 0):
        raise SchemaError(f"{name}: a reflection (det < 0) is not a rotation")


# ----------------------------------------------------------------------------------------------
# Poses
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RigidPose(Record):
    """A rigid transform x_world = R x_local + t."""

    rotation_matrix: np.ndarray = array_field((3, 3), default=np.eye(3), doc="(3, 3) R")
    translation: np.ndarray = array_field((3,), default=np.zeros(3), doc="(3,) t, metres")

    def validate(self) -> None:
        _check_rotation("RigidPose.rotation_matrix", self.rotation_matrix)

    @classmethod
    def identity(cls) -> RigidPose:
        return cls()

    @classmethod
    def from_matrix(cls, matrix: np.ndarray) -> RigidPose:
        m = np.asarray(matrix, dtype=float)
        return cls(rotation_matrix=m[:3, :3], translation=m[:3, 3])

    @property
    def matrix(self) -> np.ndarray:
        """(4, 4) homogeneous matrix."""
        m = np.eye(4)
        m[:3, :3] = self.rotation_matrix
        m[:3, 3] = self.translation
        return m

    def apply(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) local points -> (N, 3) world points."""
        return np.asarray(points) @ self.rotation_matrix.T + self.translation

    def compose(self, other: RigidPose) -> RigidPose:
        """self * other (apply ``other`` first)."""
        return RigidPose(self.rotation_matrix @ other.rotation_matrix, self.rotation_matrix @ other.translation + self.translation)

    def inverse(self) -> RigidPose:
        rt = self.rotation_matrix.T
        return RigidPose(rt, -rt @ self.translation)


@dataclass(frozen=True)
class SimilarityTransform(Record):
    """x_world = s R x_local + t: the pose and isotropic scale of a recovered object (paper T_i)."""

    rotation_matrix: np.ndarray = array_field((3, 3), default=np.eye(3), doc="(3, 3) R")
    translation: np.ndarray = array_field((3,), default=np.zeros(3), doc="(3,) t, metres")
    scale: float = 1.0

    def validate(self) -> None:
        _check_rotation("SimilarityTransform.rotation_matrix", self.rotation_matrix)
        if not np.isfinite(self.scale) or self.scale <= 0:
            raise SchemaError(f"SimilarityTransform.scale: expected a positive number, got {self.scale}")

    @property
    def matrix(self) -> np.ndarray:
        """(4, 4) homogeneous matrix."""
        m = np.eye(4)
        m[:3, :3] = self.scale * self.rotation_matrix
        m[:3, 3] = self.translation
        return m

    @property
    def rigid(self) -> RigidPose:
        return RigidPose(self.rotation_matrix, self.translation)

    def apply(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) local points -> (N, 3) world points."""
        return self.scale * (np.asarray(points) @ self.rotation_matrix.T) + self.translation

    def with_translation(self, translation: np.ndarray) -> SimilarityTransform:
        return dataclasses.replace(self, translation=np.asarray(translation, dtype=float))


# ----------------------------------------------------------------------------------------------
# Scene
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SceneObject(Record):
    """One object of a recovered scene (paper (G_i, T_i)).

    ``object_id`` names the geometry: a library id (``"mug"``) or ``"mesh:<path>"`` for a user
    mesh. ``params`` are the library variant parameters ({} = default instance). ``instance_id`` is
    unique within the scene (``"mug_1"``); instructions and task specs refer to instances.
    """

    instance_id: str
    object_id: str
    pose: SimilarityTransform
    params: dict[str, float] = field(default_factory=dict)
    color: str = ""
    attributes: dict[str, str] = field(default_factory=dict)

    def validate(self) -> None:
        if not self.instance_id:
            raise SchemaError("SceneObject.instance_id: must be a non-empty string")
        if not self.object_id:
            raise SchemaError(f"SceneObject[{self.instance_id}].object_id: must be a non-empty string")


@dataclass(frozen=True)
class SupportSurface(Record):
    """The support (a table): a box whose top face is the support plane.

    The plane is {x : normal . x = height_along_normal}; for a level table the normal is +z and
    the top is at ``top_height``. ``size`` is the table top's (x, y) extent, ``thickness`` its slab.
    """

    instance_id: str = "table"
    center_xy: np.ndarray = array_field((2,), default=np.zeros(2), doc="(2,) centre of the top, metres")
    size: np.ndarray = array_field((2,), default=np.array([1.2, 0.8]), doc="(2,) top extent x, y, metres")
    top_height: float = 0.75
    thickness: float = 0.04
    normal: np.ndarray = array_field((3,), default=np.array([0.0, 0.0, 1.0]), doc="(3,) unit plane normal")

    def validate(self) -> None:
        if np.any(self.size <= 0) or self.thickness <= 0:
            raise SchemaError("SupportSurface: size and thickness must be positive")
        if abs(np.linalg.norm(self.normal) - 1.0) > 1e-6:
            raise SchemaError("SupportSurface.normal: must be a unit vector")

    @property
    def plane_point(self) -> np.ndarray:
        return np.array([self.center_xy[0], self.center_xy[1], self.top_height])

    def contains_xy(self, xy: np.ndarray, margin: float = 0.0) -> bool:
        half = self.size / 2 - margin
        d = np.abs(np.asarray(xy)[:2] - self.center_xy)
        return bool(np.all(d <= half))


@dataclass(frozen=True)
class Camera(Record):
    """A pinhole camera, OpenCV convention (x right, y down, z forward); ``pose`` is camera-to-world."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    pose: RigidPose

    @property
    def intrinsics(self) -> np.ndarray:
        """(3, 3) K."""
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def world_to_camera(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world -> (N, 3) camera-frame points."""
        return self.pose.inverse().apply(points)

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 2) pixel coordinates."""
        pc = self.world_to_camera(points)
        return np.stack([self.fx * pc[:, 0] / pc[:, 2] + self.cx, self.fy * pc[:, 1] / pc[:, 2] + self.cy], axis=1)

    @classmethod
    def look_at(cls, eye, target, *, width=640, height=480, fov_y_deg=55.0, up=(0.0, 0.0, 1.0)) -> Camera:
        eye, target, up = (np.asarray(v, dtype=float) for v in (eye, target, up))
        z = target - eye
        z /= np.linalg.norm(z)
        x = np.cross(z, up)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        fy = 0.5 * height / np.tan(np.radians(fov_y_deg) / 2)
        return cls(width, height, fy, fy, width / 2, height / 2, RigidPose(np.stack([x, y, z], axis=1), eye))


@dataclass(frozen=True)
class TaskSpec(Record):
    """The structured task of paper Eq. vlm_parse: tau = (a, o_int, o_goal, r) plus O_task.

    Object fields hold scene instance ids. ``goal_object`` is None for goal-free relations
    (``lifted``). ``task_objects`` lists every instance the task needs (interaction and goal
    object first, then obstacles the parser deems relevant).
    """

    action: str
    interaction_object: str
    relation: str
    goal_object: str | None = None
    task_objects: tuple[str, ...] = ()

    def validate(self) -> None:
        if self.action not in ACTIONS:
            raise SchemaError(f"TaskSpec.action: {self.action!r} is not one of {ACTIONS}")
        if self.relation not in RELATIONS:
            raise SchemaError(f"TaskSpec.relation: {self.relation!r} is not one of {RELATIONS}")
        if self.goal_object is None and self.relation not in GOAL_FREE_RELATIONS:
            raise SchemaError(f"TaskSpec.goal_object: relation {self.relation!r} needs a goal object")
        if self.goal_object is not None and self.goal_object == self.interaction_object:
            raise SchemaError("TaskSpec.goal_object: must differ from the interaction object")
        required = {self.interaction_object} | ({self.goal_object} if self.goal_object else set())
        missing = required - set(self.task_objects)
        if self.task_objects and missing:
            raise SchemaError(f"TaskSpec.task_objects: must include {sorted(missing)}")

    def referenced_objects(self) -> tuple[str, ...]:
        refs = [self.interaction_object] + ([self.goal_object] if self.goal_object else [])
        return tuple(dict.fromkeys(refs + list(self.task_objects)))


@dataclass(frozen=True)
class Instruction(Record):
    """An instruction of a scene file with its ground-truth task."""

    instruction_id: str
    text: str
    task: TaskSpec


@dataclass(frozen=True)
class Scene(Record):
    """A recovered task-relevant scene (paper S = {(G_i, T_i)}) with its support and camera."""

    scene_id: str
    support: SupportSurface
    objects: tuple[SceneObject, ...]
    camera: Camera
    instructions: tuple[Instruction, ...] = ()
    description: str = ""

    def validate(self) -> None:
        ids = [o.instance_id for o in self.objects]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise SchemaError(f"Scene[{self.scene_id}].objects: duplicate instance ids {dup}")
        if self.support.instance_id in ids:
            raise SchemaError(f"Scene[{self.scene_id}]: support id {self.support.instance_id!r} reused by an object")
        known = set(ids)
        for ins in self.instructions:
            for ref in ins.task.referenced_objects():
                if ref not in known:
                    raise SchemaError(
                        f"Scene[{self.scene_id}].instructions[{ins.instruction_id}].task: object {ref!r} is not in the scene "
                        f"(objects: {', '.join(ids)})"
                    )

    def object(self, instance_id: str) -> SceneObject:
        for o in self.objects:
            if o.instance_id == instance_id:
                return o
        raise SchemaError(f"Scene[{self.scene_id}]: no object {instance_id!r} (objects: {', '.join(o.instance_id for o in self.objects)})")

    def instruction(self, instruction_id: str) -> Instruction:
        for ins in self.instructions:
            if ins.instruction_id == instruction_id:
                return ins
        raise SchemaError(f"Scene[{self.scene_id}]: no instruction {instruction_id!r}")


# ----------------------------------------------------------------------------------------------
# Motion
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ObjectTrajectory(Record):
    """The planned 6-DoF path of the interaction object (paper Eq. object_trajectory), world frame."""

    instance_id: str
    positions: np.ndarray = array_field(("T", 3), doc="(T, 3) metres")
    rotation_matrices: np.ndarray = array_field(("T", 3, 3), doc="(T, 3, 3)")
    fps: float = DEFAULT_FPS

    def validate(self) -> None:
        if len(self.positions) < 1:
            raise SchemaError("ObjectTrajectory: needs at least one frame")
        _check_rotation("ObjectTrajectory.rotation_matrices", self.rotation_matrices)
        if self.fps <= 0:
            raise SchemaError("ObjectTrajectory.fps: must be positive")

    @property
    def num_frames(self) -> int:
        return len(self.positions)

    def pose(self, frame: int) -> RigidPose:
        return RigidPose(self.rotation_matrices[frame], self.positions[frame])


@dataclass(frozen=True)
class HandState(Record):
    """One hand pose with MANO's parameter meaning (the project's rig, or a user's MANO file).

    ``hand_pose`` is 15 joints x axis-angle in MANO joint order (zeros = flat hand);
    ``scale`` multiplies the rig's bone lengths (1 = mean adult hand); ``shape`` (NUM_HAND_SHAPE,)
    the hand's proportions (``photohoi_bench.hand.shape.HAND_SHAPE_NAMES``; zeros = the default
    rig). A default shape is not written to files, so a record of the default hand reads and
    writes exactly as before the field existed, and an old file without one loads as the
    default hand (no schema_version bump: the field is optional and additive).
    """

    global_orient: np.ndarray = array_field((3,), default=np.zeros(3), doc="(3,) axis-angle")
    hand_pose: np.ndarray = array_field((45,), default=np.zeros(45), doc="(45,) axis-angle per joint")
    transl: np.ndarray = array_field((3,), default=np.zeros(3), doc="(3,) metres")
    scale: float = 1.0
    side: str = "right"
    shape: np.ndarray = array_field((NUM_HAND_SHAPE,), default=np.zeros(NUM_HAND_SHAPE), doc="(33,) hand shape")

    def validate(self) -> None:
        if self.side not in HAND_SIDES:
            raise SchemaError(f"HandState.side: {self.side!r} is not one of {HAND_SIDES}")
        if self.scale <= 0:
            raise SchemaError("HandState.scale: must be positive")

    def _tree(self) -> dict:
        return _drop_default_shape(super()._tree())

    @property
    def has_shape(self) -> bool:
        """True when the shape is not the default hand's."""
        return bool(np.any(self.shape))


@dataclass(frozen=True)
class HandSequence(Record):
    """A hand trajectory: per-frame MANO-meaning parameters; one ``shape`` (the person's hand,
    as in :class:`HandState`) for the whole sequence."""

    global_orient: np.ndarray = array_field(("T", 3), doc="(T, 3) axis-angle")
    hand_pose: np.ndarray = array_field(("T", 45), doc="(T, 45) axis-angle per joint")
    transl: np.ndarray = array_field(("T", 3), doc="(T, 3) metres")
    scale: float = 1.0
    side: str = "right"
    fps: float = DEFAULT_FPS
    shape: np.ndarray = array_field((NUM_HAND_SHAPE,), default=np.zeros(NUM_HAND_SHAPE), doc="(33,) hand shape")

    def validate(self) -> None:
        if self.side not in HAND_SIDES:
            raise SchemaError(f"HandSequence.side: {self.side!r} is not one of {HAND_SIDES}")
        if self.scale <= 0 or self.fps <= 0:
            raise SchemaError("HandSequence: scale and fps must be positive")

    def _tree(self) -> dict:
        return _drop_default_shape(super()._tree())

    @property
    def has_shape(self) -> bool:
        """True when the shape is not the default hand's."""
        return bool(np.any(self.shape))

    @property
    def num_frames(self) -> int:
        return len(self.transl)

    def state(self, frame: int) -> HandState:
        return HandState(self.global_orient[frame], self.hand_pose[frame], self.transl[frame], self.scale, self.side,
                         self.shape)


def _drop_default_shape(tree: dict) -> dict:
    """Hand records omit a default (all-zero) shape: files of the default hand stay as they were."""
    if not np.any(tree.get("shape", 0.0)):
        tree.pop("shape", None)
    return tree


@dataclass(frozen=True)
class Phase(Record):
    """A named frame interval [start, end) of an HOISequence."""

    name: str
    start: int
    end: int

    def validate(self) -> None:
        if self.name not in PHASES:
            raise SchemaError(f"Phase.name: {self.name!r} is not one of {PHASES}")
        if not 0 <= self.start < self.end:
            raise SchemaError(f"Phase[{self.name}]: expected 0 <= start < end, got [{self.start}, {self.end})")


@dataclass(frozen=True)
class HOISequence(Record):
    """The output of a method (paper Y = {H_t, T_t^obj}): hand and object per frame, with phases."""

    scene_id: str
    method: str
    task: TaskSpec
    hand: HandSequence
    object_trajectory: ObjectTrajectory
    phases: tuple[Phase, ...]
    metadata: dict[str, Any] = field(default_factory=dict)

    def validate(self) -> None:
        n = self.hand.num_frames
        if self.object_trajectory.num_frames != n:
            raise SchemaError(f"HOISequence: hand has {n} frames but the object trajectory has {self.object_trajectory.num_frames}")
        if abs(self.hand.fps - self.object_trajectory.fps) > 1e-9:
            raise SchemaError("HOISequence: hand and object fps differ")
        if self.object_trajectory.instance_id != self.task.interaction_object:
            raise SchemaError("HOISequence: the object trajectory is not the task's interaction object")
        prev_end = 0
        for ph in self.phases:
            if ph.start != prev_end:
                raise SchemaError(f"HOISequence.phases: {ph.name} starts at {ph.start}, expected {prev_end} (phases must tile the frames)")
            prev_end = ph.end
        if self.phases and prev_end != n:
            raise SchemaError(f"HOISequence.phases: end at frame {prev_end}, the sequence has {n}")

    @property
    def num_frames(self) -> int:
        return self.hand.num_frames

    def phase(self, name: str) -> Phase | None:
        return next((p for p in self.phases if p.name == name), None)


# ----------------------------------------------------------------------------------------------
# Trials
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TrialConditions(Record):
    """Randomised conditions of one trial (see the protocol's "Randomizations" docstring).

    The simulator uses the true values; the method sees the scene with ``recovery_noise`` applied.
    """

    object_position_jitter: np.ndarray = array_field((3,), default=np.zeros(3), doc="(3,) metres")
    object_yaw_jitter: float = 0.0
    scale_factor: float = 1.0
    mass_factor: float = 1.0
    friction: float = 1.0
    recovery_position_noise: np.ndarray = array_field((3,), default=np.zeros(3), doc="(3,) metres, seen by the method only")
    recovery_scale_noise: float = 1.0
    sampler_seed: int = 0


@dataclass(frozen=True)
class TrialSpec(Record):
    """One trial of a protocol, derived deterministically from (protocol seed, method, object, index)."""

    protocol: str
    trial_id: str
    method: str
    object_id: str
    trial_index: int
    scene_id: str
    instruction_id: str
    seed: int
    conditions: TrialConditions = field(default_factory=TrialConditions)


@dataclass(frozen=True)
class TrialResult(Record):
    """The outcome of one trial: task flags, geometric metrics, events and the failure, if any."""

    trial_id: str
    method: str
    tsr: bool
    scr: bool
    metrics: dict[str, float] = field(default_factory=dict)
    failure_category: str | None = None
    failure_message: str = ""
    events: dict[str, float] = field(default_factory=dict)
    duration_s: float = 0.0
    #: under the "majority3" verdict rule: the (TSR, SCR) of the trial's judged replay or episode,
    #: then of the two with the start moved by 1 um (``protocol.trial.VERDICT_RULES``); tsr / scr
    #: are their majority. Empty under the default single verdict.
    verdict_votes: tuple[tuple[bool, bool], ...] = ()

    def validate(self) -> None:
        if self.failure_category is not None and self.failure_category not in FAILURE_CATEGORIES:
            raise SchemaError(f"TrialResult.failure_category: {self.failure_category!r} is not one of {FAILURE_CATEGORIES}")
        # A category names what went wrong first: required unless both TSR and SCR hold.
        if self.tsr and self.scr and self.failure_category is not None:
            raise SchemaError("TrialResult: a trial that meets TSR and SCR cannot carry a failure category")
        if not (self.tsr and self.scr) and self.failure_category is None:
            raise SchemaError("TrialResult: a trial that fails TSR or SCR must carry a failure category")


# ----------------------------------------------------------------------------------------------
# Physics replay
# ----------------------------------------------------------------------------------------------
SIM_EVENT_KINDS = ("first_contact", "lift_off", "drop", "collision", "release", "settled", "divergence")


@dataclass(frozen=True)
class SimEvent(Record):
    """Something that happened during a physics replay, at simulated time ``time`` (s)."""

    kind: str
    time: float
    detail: str = ""
    other: str = ""

    def validate(self) -> None:
        if self.kind not in SIM_EVENT_KINDS:
            raise SchemaError(f"SimEvent.kind: {self.kind!r} is not one of {SIM_EVENT_KINDS}")


@dataclass(frozen=True)
class ReplayResult(Record):
    """What a physics backend recorded while replaying an HOISequence, then settling.

    Samples are taken every ``record_dt`` seconds (N samples). The interaction object is
    ``object_id``; the K other dynamic scene objects are ``other_ids`` in that order.
    ``sequence_end_time`` is when the kinematic sequence (incl. release and retreat) ended and
    settling began; ``diverged`` marks a simulation that blew up (never a success).
    """

    backend: str
    object_id: str
    record_dt: float
    times: np.ndarray = array_field(("N",), doc="(N,) s")
    object_positions: np.ndarray = array_field(("N", 3), doc="(N, 3) m, body origin = canonical object origin")
    object_quat_wxyz: np.ndarray = array_field(("N", 4), doc="(N, 4)")
    wrist_positions: np.ndarray = array_field(("N", 3), doc="(N, 3) m, simulated wrist")
    wrist_quat_wxyz: np.ndarray = array_field(("N", 4), doc="(N, 4)")
    finger_qpos: np.ndarray = array_field(("N", -1), doc="(N, J) rad, simulated finger hinges")
    hand_object_contacts: np.ndarray = array_field(("N",), dtype="int64", doc="(N,) contact points hand-object")
    hand_object_force: np.ndarray = array_field(("N",), doc="(N,) N, summed normal force hand-object")
    object_support_contacts: np.ndarray = array_field(("N",), dtype="int64", doc="(N,) contacts object-support (the table)")
    other_ids: tuple[str, ...]
    other_positions: np.ndarray = array_field(("N", "K", 3), doc="(N, K, 3) m")
    other_quat_wxyz: np.ndarray = array_field(("N", "K", 4), doc="(N, K, 4)")
    hand_other_contacts: np.ndarray = array_field(("N", "K"), dtype="int64", doc="(N, K) contact points hand-other")
    object_other_contacts: np.ndarray = array_field(("N", "K"), dtype="int64", doc="(N, K) contact points object-other")
    events: tuple[SimEvent, ...] = ()
    sequence_end_time: float = 0.0
    diverged: bool = False
    message: str = ""
    config: dict[str, Any] = field(default_factory=dict)

    def validate(self) -> None:
        if len(self.other_ids) != self.other_positions.shape[1]:
            raise SchemaError(f"ReplayResult.other_positions: {self.other_positions.shape[1]} objects but {len(self.other_ids)} other_ids")

    @property
    def num_samples(self) -> int:
        return len(self.times)

    def first_event(self, kind: str) -> SimEvent | None:
        return next((e for e in self.events if e.kind == kind), None)
