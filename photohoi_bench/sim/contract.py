"""The physics Backend contract (dm_control ``rl/control.py`` style), its configuration and the
registry of backends.

A backend turns (Scene, HOISequence, TrialConditions, SimConfig) into a running simulation and
offers a handful of methods: ``step`` (advance under per-step hand targets), ``state``,
``contacts``, ``check_divergence``, ``close``. :func:`photohoi_bench.sim.replay.replay` drives any
backend through this API; backends are chosen by name from :data:`BACKENDS`.

Everything is SI: metres, kilograms, seconds, radians, newtons.
"""

from __future__ import annotations

import abc
from dataclasses import asdict, dataclass, field

import numpy as np

from photohoi_bench.core.registry import Registry
from photohoi_bench.core.types import HOISequence, Scene, TrialConditions


@dataclass(frozen=True)
class SimConfig:
    """Physics settings shared by every backend (each maps them onto its own engine).

    Stepping:
        timestep: physics step (s). 2 ms resolves finger contacts (segment masses of 5-60 g,
            servo time constants of ~20 ms) with implicit integration; 4 ms already lets a
            0.5 kg object creep in the grasp.
        solver / cone / iterations / ls_iterations / impratio: MuJoCo's Newton solver with
            elliptic friction cones; impratio > 1 makes friction stiffer than the normal
            direction, which MuJoCo's docs recommend against slip in grasping. PyBullet runs
            ``pybullet_backend.SOLVER_ITERATIONS_FACTOR`` (4) x ``iterations`` solver iterations.
    Contact:
        torsional_friction (m) and rolling_friction (m): small, so that a two-sided squeeze
            resists twisting a little, as soft finger pads do. The sliding coefficient comes from
            the trial (``TrialConditions.friction``), applied to every geom (MuJoCo takes the
            max of a pair, so all geoms carry the same value).
    Hand:
        finger_gain_scale / finger_force_scale: multipliers on the rig's human-hand servo
            gains and torque caps (see :mod:`photohoi_bench.hand.export`: MCP 1.5, PIP 0.8,
            DIP 0.4 N m, ...). 1.0 = as the rig states.
        grip_*: the judge's grip controller (:mod:`photohoi_bench.sim.grip`, which documents
            them; engaged in the sequence's grasp/manipulation phases, ramped over
            ``grip_ramp_time``). ``grip_mode`` "contact" (judge-v2): close each finger chain
            until its contact force reaches ``grip_force_n + grip_load_share m g``, at
            ``grip_rate`` rad/s, by at most ``grip_max_extra`` past the pose (``grip_max_open``
            back), re-read every ``grip_tick_steps`` steps (``grip_close_in_ramp``: already
            while the engagement ramps up, the judge's default; False waits for the full
            grip); ``grip_thumb_opposition`` closes the thumb towards the fingers; ``grip_backout`` (static tests) first opens fingers
            posed inside the object and moves the hand out by at most
            ``grip_palm_backout_max_m``; ``grip_settle_damping`` (N s/m, static tests only)
            damps the object while the grip engages. ``grip_mode`` "bias" (judge-v1): a fixed
            ``grip_bias`` (rad) on every ``_bend`` hinge. ``grip_contact_backends``: the backends
            on which "contact" runs closed loop (others get the bias); PyBullet's closed loop
            exists but is not the judge's (it passed 7 of 166 broken pinch controls that the
            bias rejects: ``docs/controls.md``).
        finger_solref / finger_solimp: MuJoCo solref (timeconst s, dampratio) and solimp (dmin,
            dmax, width m) of the rig's collision capsules, weighted over the other geom's by
            ``mjcf_models.HAND_SOLMIX`` in each contact: a compliant finger pad. None keeps
            MuJoCo's defaults (the judge's rigid capsules). PyBullet ignores them.
        weld_timeconst (s) / weld_dampratio / weld_solimp: the soft weld from the mocap target
            to the wrist (MuJoCo solref/solimp). PyBullet: a fixed constraint with force limit
            ``wrist_max_force`` (N).
    Replay:
        settle_time (s): simulated after the last frame with the hand held at its last pose.
        record_dt (s): sampling interval of the ReplayResult.
    Divergence:
        max_speed (m/s) and max_angular_speed (rad/s) of any free body; beyond either, or a NaN,
        or a MuJoCo bad-qacc/qpos/qvel warning, the replay stops with ``diverged=True``.
    Geometry:
        coacd_*: CoACD settings of the object hulls (cached on disk; see geometry.convex).
    """

    timestep: float = 0.002
    integrator: str = "implicitfast"
    solver: str = "newton"
    cone: str = "elliptic"
    iterations: int = 50
    ls_iterations: int = 20
    impratio: float = 10.0
    gravity: float = 9.81
    torsional_friction: float = 0.01
    rolling_friction: float = 0.0001
    finger_gain_scale: float = 1.0
    finger_force_scale: float = 1.0
    grip_mode: str = "contact"
    grip_bias: float = 0.12
    grip_ramp_time: float = 0.2
    grip_force_n: float = 2.0
    grip_load_share: float = 0.5
    grip_release_ratio: float = 0.0
    grip_rate: float = 2.0
    grip_max_extra: float = 0.35
    grip_max_open: float = 0.35
    grip_tick_steps: int = 5
    grip_thumb_opposition: bool = True
    grip_backout: bool = False
    grip_backout_fingers: bool = True
    grip_backout_tol_m: float = 0.001
    grip_palm_backout_max_m: float = 0.01
    grip_settle_damping: float = 0.0
    grip_contact_floor: float = 0.12
    grip_close_in_ramp: bool = True
    grip_contact_backends: tuple[str, ...] = ("mujoco",)
    finger_solref: tuple[float, float] | None = None
    finger_solimp: tuple[float, float, float] | None = None
    weld_timeconst: float = 0.01
    weld_dampratio: float = 1.0
    weld_solimp: tuple[float, float, float] = (0.95, 0.99, 0.001)
    wrist_max_force: float = 200.0
    settle_time: float = 1.0
    record_dt: float = 1.0 / 30.0
    max_speed: float = 20.0
    max_angular_speed: float = 200.0
    coacd_threshold: float = 0.05
    coacd_max_hulls: int = 32
    coacd_resolution: int = 2000
    cache_dir: str | None = None

    def __post_init__(self) -> None:
        if not (self.timestep > 0 and np.isfinite(self.timestep)):
            raise ValueError(f"SimConfig.timestep: expected a positive number of seconds, got {self.timestep}")
        if self.record_dt < self.timestep:
            raise ValueError(f"SimConfig.record_dt ({self.record_dt}) must be >= timestep ({self.timestep})")
        if self.settle_time < 0:
            raise ValueError("SimConfig.settle_time must be >= 0")

    def to_dict(self) -> dict:
        from photohoi_bench.sim.grip import JUDGE_VERSION

        return asdict(self) | {"judge_version": JUDGE_VERSION}


@dataclass(frozen=True)
class StepTargets:
    """Hand targets for n consecutive physics steps (one row per step).

    wrist_pos (n, 3) m; wrist_quat (n, 4) wxyz; fingers (n, J) rad, hinge order of the rig
    (``photohoi_bench.hand.hinge_names``).
    """

    wrist_pos: np.ndarray
    wrist_quat: np.ndarray
    fingers: np.ndarray

    def __len__(self) -> int:
        return len(self.wrist_pos)


@dataclass
class SimState:
    """A snapshot of the simulation (world frame); read-only by convention. Not a frozen
    dataclass: a backend builds one at every record and control period, and a frozen
    dataclass's field assignment costs five times as much.

    object_pos (3,), object_quat (4,) wxyz of the interaction object's canonical origin;
    object_linvel (3,) m/s, object_angvel (3,) rad/s; wrist_pos (3,), wrist_quat (4,);
    finger_qpos (J,); other_pos (K, 3), other_quat (K, 4), other_linvel (K, 3), other_angvel (K, 3).
    """

    time: float
    object_pos: np.ndarray
    object_quat: np.ndarray
    object_linvel: np.ndarray
    object_angvel: np.ndarray
    wrist_pos: np.ndarray
    wrist_quat: np.ndarray
    finger_qpos: np.ndarray
    other_pos: np.ndarray
    other_quat: np.ndarray
    other_linvel: np.ndarray
    other_angvel: np.ndarray


@dataclass
class ContactSummary:
    """Contacts now: counts of contact points and the summed hand-object normal force (N);
    read-only by convention (not frozen, as :class:`SimState`).

    object_support: object-table contacts; hand_support: hand-table; hand_other (K,),
    object_other (K,): with each other scene object, in ``Backend.other_ids`` order.
    """

    hand_object: int
    hand_object_force: float
    object_support: int
    hand_support: int
    hand_other: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    object_other: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


class Backend(abc.ABC):
    """A physics engine holding one replay scene.

    Build with :meth:`build`; the hand starts at the sequence's frame 0 (wrist pose and finger
    angles), every object at rest at its (trial-perturbed) scene pose. The interaction object is
    a free body, never attached to the hand.
    """

    name: str = ""
    object_id: str
    other_ids: tuple[str, ...]
    hinge_names: tuple[str, ...]

    @classmethod
    @abc.abstractmethod
    def build(cls, scene: Scene, sequence: HOISequence, conditions: TrialConditions, config: SimConfig) -> Backend:
        """Convert the scene and the hand of ``sequence`` into a simulation."""

    @property
    @abc.abstractmethod
    def time(self) -> float:
        """Simulated time (s) since build."""

    @abc.abstractmethod
    def step(self, targets: StepTargets) -> int:
        """Advance one physics step per row of ``targets``; return the number of steps taken
        (fewer if the simulation diverged on the way, see :meth:`check_divergence`)."""

    @abc.abstractmethod
    def state(self) -> SimState:
        """The current state."""

    @abc.abstractmethod
    def contacts(self) -> ContactSummary:
        """The current contacts."""

    @abc.abstractmethod
    def check_divergence(self) -> str | None:
        """None when the simulation is healthy, else a message saying what blew up."""

    def close(self) -> None:
        """Release engine resources (idempotent)."""

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


BACKENDS: Registry = Registry("physics backend")
BACKENDS.register("mujoco", "photohoi_bench.sim.mujoco_backend:MujocoBackend", primary=True)
BACKENDS.register("pybullet", "photohoi_bench.sim.pybullet_backend:PybulletBackend", extra="pybullet")


def get_backend(name: str) -> type[Backend]:
    """The backend class registered as ``name`` (did-you-mean error if unknown)."""
    return BACKENDS.get(name)
