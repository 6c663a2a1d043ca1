"""Grasp tests in MuJoCo: the DexGraspNet-style hold test, lift-and-shake and a tabletop pick-up.

All three take one rig pose (``HandParams``, batch 1, world frame) and one object (an
``ObjectGeometry`` at a (4, 4) object-to-world pose) and build one MuJoCo model per call with the
replay backend's own model construction (:class:`~photohoi_bench.sim.mujoco_backend.MujocoBackend`
on a :class:`~photohoi_bench.sim.scene_model.PhysicsScene` without support): the rig's capsules
with its position servos and human-hand torque caps, the wrist held by the soft weld to a
stationary mocap target, the object a free body made of its CoACD hulls (cached) with mass =
mesh volume x the object's density and the solid mesh's inertia; no table (but in the pick-up,
:func:`pickup_test`), no floor, no other object. Every geom carries the sliding friction ``friction`` (default 1.0; MuJoCo takes the max
of a pair). Nothing ties the object to the hand: it is held only by contact and friction. The
physics settings are those of :class:`~photohoi_bench.sim.contract.SimConfig` (2 ms implicit
steps, Newton solver, elliptic cones, impratio 10). Nothing is recorded per step: the results
carry the figures below only. A call is deterministic (a fresh model, fixed step count).

Pre-squeeze (all tests): a kinematic grasp pose encodes no squeeze force, so the judge's grip
controller (:mod:`photohoi_bench.sim.grip`, the same one as the replay's; ``SimConfig.grip_*``)
engages over ``config.grip_ramp_time`` (0.2 s) and is held ``SQUEEZE_SETTLE_S`` more, with no
gravity acting (judge-v2: every finger chain closes until its contact force reaches the grip
force, at most 0.47 rad past the pose; judge-v1, ``grip_mode="bias"``: a fixed 0.12 rad on every
``_bend`` servo). The grip keeps acting during the tests. The state at the end of the squeeze is
"rest at the grasp"; the object's motion during it is reported as ``squeeze_displacement_m``.
With ``config.grip_backout`` the hand is first backed out of the object
(:func:`~photohoi_bench.sim.grip.backout_penetration`).

Hold test (DexGraspNet, ``utils/isaac_validator.py``: the hand fixed and gravity-free, gravity on
the object in six directions in turn, success = the object still touches the hand):

- from the squeezed state (restored exactly before each direction), a force m g (``config.gravity``
  = 9.81 m/s^2) acts at the object's centre of mass along +x, -x, +y, -y, +z, -z of the WORLD frame
  (``HOLD_DIRECTIONS``; the hand's own weight is not simulated, as DexGraspNet disables the
  hand's gravity) for ``HOLD_DURATION_S`` = 0.5 s each;
- the displacement of a direction is the distance between the object's centre of mass at the end
  of that window and at its start, both in the wrist frame (the welded wrist gives way by under
  a millimetre under a hand-sized load; measuring in its frame keeps that out);
- a direction passes when the object still touches the hand at the end and moved less than
  ``HOLD_TOLERANCE_M`` = 2 cm (DexGraspNet checks contact only; the displacement bound also fails
  an object that slides out but still grazes a fingertip). The grasp passes when all six do.

Lift-and-shake test (after the same squeeze; gravity -z on everything, the wrist weld holding the
hand's weight as in the replay):

- the wrist target rises ``LIFT_HEIGHT_M`` = 10 cm in ``LIFT_TIME_S`` = 0.5 s (min-jerk), holds
  ``LIFT_HOLD_S`` = 0.2 s, then shakes along world x and then world y, ``SHAKE_CYCLES`` = 2 cycles
  each of amplitude ``SHAKE_AMPLITUDE_M`` = 2 cm at ``SHAKE_FREQUENCY_HZ`` = 2 Hz (peak
  acceleration A (2 pi f)^2 = 3.2 m/s^2; a min-jerk envelope over the first and last half cycle
  of each axis keeps the target's velocity continuous), then holds ``SHAKE_HOLD_S`` = 0.2 s;
- the object's centre of mass in the wrist frame is sampled every ``SHAKE_SAMPLE_STEPS`` steps
  (20 ms); the test passes when its largest distance from its squeezed position stays below
  ``SHAKE_TOLERANCE_M`` = 2 cm and the object touches the hand at the end. The test stops early
  (failed, not diverged) once the object is ``SHAKE_DROPPED_M`` = 10 cm from its place in the
  hand: it has been dropped, and a free fall of the full 3.2 s would exceed the divergence
  check's speed limit.

A simulation that diverges (see ``MujocoBackend.check_divergence``) fails the test with
``diverged=True`` and a message. Only the ``mujoco`` backend implements these tests.
"""

from __future__ import annotations

import logging
import time as _time
from dataclasses import dataclass, field

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.sim.contract import SimConfig

logger = logging.getLogger(__name__)

__all__ = [
    "GRASP_TEST_BACKENDS",
    "HOLD_DIRECTIONS",
    "HOLD_DIRECTION_NAMES",
    "HOLD_DURATION_S",
    "HOLD_TOLERANCE_M",
    "HoldTestResult",
    "LIFT_HEIGHT_M",
    "LiftShakeResult",
    "SHAKE_AMPLITUDE_M",
    "SHAKE_FREQUENCY_HZ",
    "SHAKE_TOLERANCE_M",
    "hold_test",
    "lift_and_shake_test",
    "PickupResult",
    "pickup_test",
]

#: backends that implement the grasp tests
GRASP_TEST_BACKENDS = ("mujoco",)
#: pre-squeeze: held this long after the grip-bias ramp, before any load
SQUEEZE_SETTLE_S = 0.1
#: hold test: world directions of the object's weight, in this order
HOLD_DIRECTIONS = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0], [0, 0, 1.0], [0, 0, -1.0]])
HOLD_DIRECTION_NAMES = ("+x", "-x", "+y", "-y", "+z", "-z")
#: hold test: load duration per direction (s)
HOLD_DURATION_S = 0.5
#: hold test: largest centre-of-mass displacement (wrist frame) of a held object (m)
HOLD_TOLERANCE_M = 0.02
#: lift-and-shake: lift height (m), its duration (s) and the pause after it (s)
LIFT_HEIGHT_M = 0.10
LIFT_TIME_S = 0.5
LIFT_HOLD_S = 0.2
#: lift-and-shake: shaking along world x, then world y
SHAKE_AMPLITUDE_M = 0.02
SHAKE_FREQUENCY_HZ = 2.0
SHAKE_CYCLES = 2
SHAKE_HOLD_S = 0.2
#: lift-and-shake: largest centre-of-mass displacement (wrist frame) of a held object (m)
SHAKE_TOLERANCE_M = 0.02
#: lift-and-shake: an object this far from its place in the hand is dropped: the test stops (m)
SHAKE_DROPPED_M = 0.10
#: lift-and-shake: sampling interval of the object's wrist-frame position (physics steps)
SHAKE_SAMPLE_STEPS = 10
BEND_SUFFIX = "_bend"
#: quasi-static settling: angular damping of the object per unit of linear damping (m^2: a 5 cm lever)
SETTLE_ANGULAR_DAMPING_M2 = 0.0025
#: tabletop pick-up: the hand starts this far back along its approach (m) ...
PICKUP_BACKOFF_M = 0.03
#: ... with every hinge at this share of its grasp angle (the open pre-shape; a pre-shape much
#: more open than 0.8 sweeps the fingers through the object's neighbourhood and knocks it over)
PICKUP_PRESHAPE = 0.8
#: pick-up pre-shapes (``pickup_test(preshape=...)``): "fixed", every hinge at PICKUP_PRESHAPE of
#: its grasp angle; "clear", per digit the most closed share of its grasp angles, from
#: PICKUP_PRESHAPE down to 0 (straight) in PICKUP_CLEAR_STEPS, whose capsules keep
#: PICKUP_CLEARANCE_M from the object and the table all along the approach (a person opens the
#: digits that would otherwise sweep through the object, not all of them alike)
PICKUP_PRESHAPES = ("fixed", "clear")
PICKUP_CLEAR_STEPS = 9
PICKUP_CLEARANCE_M = 0.002
#: approach positions checked by the "clear" pre-shape (start, ..., grasp)
PICKUP_CLEAR_SAMPLES = 7
#: pick-up closings (``pickup_test(closing=...)``): "full", every hinge driven from the pre-shape
#: to its grasp angle; "contact", a digit's targets stop where they are once it touches the
#: object (read every ``SimConfig.grip_tick_steps``), so that the first digit to arrive does
#: not shove the object before the others; the grip then squeezes them all
PICKUP_CLOSINGS = ("full", "contact")
#: pick-up timeline (s): approach, closing to the grasp, lift, hold at the top
PICKUP_APPROACH_S = 0.5
PICKUP_CLOSE_S = 0.3
PICKUP_LIFT_S = 0.5
PICKUP_HOLD_S = 1.0
#: pick-up: lift height of the wrist (m) and how much of it the object may lag (m)
PICKUP_LIFT_M = 0.10
PICKUP_TOLERANCE_M = 0.02
#: pick-up: the table's top height (m; the scene's floor is at 0) and side (m)
PICKUP_TABLE_TOP = 0.75
PICKUP_TABLE_SIZE_M = 0.6


@dataclass(frozen=True)
class HoldTestResult:
    """Outcome of :func:`hold_test` (SI units; directions in :data:`HOLD_DIRECTION_NAMES` order).

    Attributes:
        passed: every direction kept contact and moved less than ``tolerance_m``.
        per_direction_displacement_m: (6,) centre-of-mass displacement in the wrist frame at the
            end of each direction's window.
        per_direction_contact: (6,) bool, hand-object contact at the end of each window.
        per_direction_passed: (6,) bool.
        squeeze_displacement_m: object motion during the gravity-free pre-squeeze.
        squeeze_contacts: hand-object contact points at the end of the squeeze.
        mass_kg: the object's simulated mass.
        diverged / message: a simulation that blew up (then ``passed`` is False).
        timing: build_s, sim_s, wall_s, steps.
    """

    passed: bool
    per_direction_displacement_m: np.ndarray
    per_direction_contact: np.ndarray
    per_direction_passed: np.ndarray
    squeeze_displacement_m: float
    squeeze_contacts: int
    mass_kg: float
    tolerance_m: float = HOLD_TOLERANCE_M
    duration_s: float = HOLD_DURATION_S
    directions: tuple[str, ...] = HOLD_DIRECTION_NAMES
    diverged: bool = False
    message: str = ""
    timing: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "passed": bool(self.passed),
            "directions": list(self.directions),
            "per_direction_displacement_m": [float(x) for x in self.per_direction_displacement_m],
            "per_direction_contact": [bool(x) for x in self.per_direction_contact],
            "per_direction_passed": [bool(x) for x in self.per_direction_passed],
            "squeeze_displacement_m": float(self.squeeze_displacement_m),
            "squeeze_contacts": int(self.squeeze_contacts),
            "mass_kg": float(self.mass_kg),
            "tolerance_m": float(self.tolerance_m),
            "duration_s": float(self.duration_s),
            "diverged": bool(self.diverged),
            "message": self.message,
            "timing": dict(self.timing),
        }


@dataclass(frozen=True)
class LiftShakeResult:
    """Outcome of :func:`lift_and_shake_test` (SI units).

    Attributes:
        passed: the object stayed within ``tolerance_m`` of its squeezed position in the wrist
            frame throughout and touches the hand at the end.
        max_displacement_m: largest wrist-frame centre-of-mass displacement over the test.
        lift_displacement_m: the displacement at the end of the lift (before shaking).
        final_displacement_m: the displacement at the end.
        contact_at_end: hand-object contact at the end.
        squeeze_displacement_m, mass_kg, diverged, message, timing: as :class:`HoldTestResult`.
    """

    passed: bool
    max_displacement_m: float
    lift_displacement_m: float
    final_displacement_m: float
    contact_at_end: bool
    squeeze_displacement_m: float
    mass_kg: float
    tolerance_m: float = SHAKE_TOLERANCE_M
    lift_height_m: float = LIFT_HEIGHT_M
    shake_amplitude_m: float = SHAKE_AMPLITUDE_M
    shake_frequency_hz: float = SHAKE_FREQUENCY_HZ
    diverged: bool = False
    message: str = ""
    timing: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "passed": bool(self.passed),
            "max_displacement_m": float(self.max_displacement_m),
            "lift_displacement_m": float(self.lift_displacement_m),
            "final_displacement_m": float(self.final_displacement_m),
            "contact_at_end": bool(self.contact_at_end),
            "squeeze_displacement_m": float(self.squeeze_displacement_m),
            "mass_kg": float(self.mass_kg),
            "tolerance_m": float(self.tolerance_m),
            "lift_height_m": float(self.lift_height_m),
            "shake_amplitude_m": float(self.shake_amplitude_m),
            "shake_frequency_hz": float(self.shake_frequency_hz),
            "diverged": bool(self.diverged),
            "message": self.message,
            "timing": dict(self.timing),
        }


# ---- building ------------------------------------------------------------------------------


def _check_pose(object_pose) -> np.ndarray:
    pose = np.asarray(object_pose, dtype=np.float64)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise SchemaError(f"object_pose: expected a finite (4, 4) object-to-world transform, got shape {pose.shape}")
    r = pose[:3, :3]
    if np.abs(r.T @ r - np.eye(3)).max() > 1e-5 or np.linalg.det(r) < 0:
        raise SchemaError("object_pose: the upper-left 3 x 3 block is not a rotation")
    return pose


def _hand_targets(rig, params):
    """(rig at the params' scale, wrist pos (3,), wrist quat (4,), hinge angles (J,))."""
    from photohoi_bench.hand import default_rig, euler_to_qpos, hand_pose_to_euler

    p = params.to_numpy()
    if p.batch_size != 1:
        raise SchemaError(f"params: expected one hand pose (batch 1), got {p.batch_size}")
    if not all(np.all(np.isfinite(getattr(p, f))) for f in ("global_orient", "hand_pose", "transl", "scale")):
        raise SchemaError("params: contains NaN or infinite values")
    scale = float(p.scale[0])
    if not np.isclose(scale, 1.0):
        shape = getattr(rig, "shape", None)
        if shape is not None and np.any(shape):  # a fitted hand shape (hand.shape) is kept
            from photohoi_bench.hand.rig import rig_for

            rig = rig_for(rig.side, float(rig.scale) * scale, shape)
        else:
            rig = default_rig(rig.side, float(rig.scale) * scale)
    quat = rot.axis_angle_to_quat(p.global_orient[0])
    fingers = euler_to_qpos(rig, hand_pose_to_euler(rig, p.hand_pose))[0]
    return rig, np.asarray(p.transl[0], dtype=np.float64), np.asarray(quat, dtype=np.float64), np.asarray(fingers)


def _build(rig, params, object_geometry, object_pose, config: SimConfig, friction: float, backend: str, hulls):
    from photohoi_bench.sim.mujoco_backend import MujocoBackend
    from photohoi_bench.sim.scene_model import PhysicsScene, geometry_body_spec

    if backend not in GRASP_TEST_BACKENDS:
        raise SchemaError(f"backend: the grasp tests are implemented for {GRASP_TEST_BACKENDS}, got {backend!r}")
    if not (np.isfinite(friction) and friction > 0):
        raise SchemaError(f"friction: expected a positive coefficient, got {friction}")
    pose = _check_pose(object_pose)
    rig, wpos, wquat, fingers = _hand_targets(rig, params)
    body = geometry_body_spec("object", object_geometry.mesh, object_geometry.density_kg_m3, pose[:3, :3], pose[:3, 3],
                              config, hulls)
    ps = PhysicsScene(None, body, (), rig, wpos, wquat, fingers, float(friction))
    return MujocoBackend(ps, config)


class _Runner:
    """Thin stepping helpers over a built MujocoBackend (no per-step recording); the finger
    servos go through the judge's grip controller (:mod:`photohoi_bench.sim.grip`)."""

    def __init__(self, sim, config: SimConfig) -> None:
        import mujoco

        from photohoi_bench.sim.grip import backout_penetration, make_grip

        self._mj = mujoco
        self.sim = sim
        self.m, self.d = sim.model, sim.data
        self.config = config
        self.body = sim.object_body
        self.wrist = sim.wrist_body
        self.mocap = sim.mocap_index
        self.mass = sim.object_mass_kg
        self.bend = np.array([n.endswith(BEND_SUFFIX) for n in sim.hinge_names], dtype=np.float64)
        self.fingers0 = sim.physics_scene.fingers0.copy()
        self.backout: dict = {}
        if config.grip_backout:
            # the fingers start at the object's surface; their servo targets stay the posed grasp
            _, shift, self.backout = backout_penetration(sim, config, self.fingers0)
            self.backout["wrist_shift_m"] = shift.tolist()
        self.posed = self.fingers0.copy()
        self.grip = make_grip(sim, config, self.mass)
        self.lo, self.hi = self.m.actuator_ctrlrange[:, 0].copy(), self.m.actuator_ctrlrange[:, 1].copy()
        self.weight = 0.0
        self.steps = 0
        self.diverged, self.message = False, ""

    def com_in_wrist(self) -> np.ndarray:
        d = self.d
        r = d.xmat[self.wrist].reshape(3, 3)
        return r.T @ (d.xipos[self.body] - d.xpos[self.wrist])

    def contacts(self) -> int:
        return int(self.sim.contacts().hand_object)

    def run(self, n: int, fingers: np.ndarray | None = None, wrist_pos: np.ndarray | None = None,
            weight: np.ndarray | None = None) -> bool:
        """Step n times; per-step posed finger targets (n, J), wrist positions (n, 3) and grip
        engagement (n,) in [0, 1], or each held at its last value. The grip controller updates
        once per ``grip_tick_steps`` steps."""
        m, d, step = self.m, self.d, self._mj.mj_step
        k = self.mocap
        tick = max(1, int(self.config.grip_tick_steps))
        lo, hi = self.lo, self.hi
        for s in range(0, n, tick):
            e = min(n, s + tick)
            posed = fingers[s:e] if fingers is not None else np.broadcast_to(self.posed, (e - s, len(self.posed)))
            w = weight[s:e] if weight is not None else np.full(e - s, self.weight)
            ctrl = np.clip(self.grip.chunk(posed, w), lo, hi)
            for i in range(e - s):
                if wrist_pos is not None:
                    d.mocap_pos[k] = wrist_pos[s + i]
                d.ctrl[:] = ctrl[i]
                step(m, d)
            if fingers is not None:
                self.posed = fingers[e - 1]
            if weight is not None:
                self.weight = float(weight[e - 1])
        self.steps += n
        why = self.sim.check_divergence()
        if why is not None:
            self.diverged, self.message = True, why
            return False
        return True

    def damp_object(self, on: bool) -> None:
        """Quasi-static settling (``SimConfig.grip_settle_damping``): while on, the object's free
        joint is damped, so that an initial hand-object overlap pushes it out of the overlap
        and no further (an undamped object is thrown by the overlap's contact impulse)."""
        c = self.config
        dof = self.m.jnt_dofadr[self.m.body_jntadr[self.body]]
        lin = c.grip_settle_damping if on else 0.0
        self.m.dof_damping[dof:dof + 3] = lin
        self.m.dof_damping[dof + 3:dof + 6] = lin * SETTLE_ANGULAR_DAMPING_M2

    def engage(self) -> bool:
        """Ramp the grip in over ``grip_ramp_time`` and hold ``SQUEEZE_SETTLE_S`` (the posed
        targets held), the object damped (:meth:`damp_object`) meanwhile."""
        c = self.config
        n_ramp = max(1, int(round(c.grip_ramp_time / c.timestep)))
        n_hold = int(round(SQUEEZE_SETTLE_S / c.timestep))
        self.damp_object(True)
        try:
            if not self.run(n_ramp, weight=np.minimum((np.arange(n_ramp) + 1) / n_ramp, 1.0)):
                return False
            return self.run(n_hold)
        finally:
            self.damp_object(False)

    def squeeze(self) -> tuple[float, int]:
        """Gravity-free pre-squeeze (module docstring); returns (object displacement during it,
        contacts at its end)."""
        p0 = self.d.xipos[self.body].copy()
        self.engage()
        return float(np.linalg.norm(self.d.xipos[self.body] - p0)), self.contacts()

    def save(self) -> tuple:
        return _save(self.d), self.grip.state(), self.posed.copy(), self.weight

    def restore(self, state: tuple) -> None:
        _restore(self._mj, self.m, self.d, state[0])
        self.grip.restore(state[1])
        self.posed, self.weight = state[2].copy(), state[3]


def _save(d) -> dict:
    return {k: getattr(d, k).copy() for k in ("qpos", "qvel", "act", "ctrl", "qacc_warmstart", "mocap_pos", "mocap_quat",
                                                "xfrc_applied")} | {"time": float(d.time)}


def _restore(mujoco, m, d, state: dict) -> None:
    for k, v in state.items():
        if k == "time":
            d.time = v
        else:
            getattr(d, k)[:] = v
    mujoco.mj_forward(m, d)


# ---- the tests -----------------------------------------------------------------------------


def hold_test(rig, params, object_geometry, object_pose, *, backend: str = "mujoco", config: SimConfig | None = None,
              friction: float = 1.0, hulls=None, fail_fast: bool = False) -> HoldTestResult:
    """The six-direction hold test of one grasp (see the module docstring).

    Args:
        rig: the hand rig (``photohoi_bench.hand.default_rig``); ``params.scale`` != 1 rescales it.
        params: ``HandParams`` with batch 1, world frame.
        object_geometry: an ``ObjectGeometry`` (its watertight mesh in the object frame and density).
        object_pose: (4, 4) object-to-world rigid transform.
        backend: ``"mujoco"`` (the only backend implementing it).
        config: physics settings (default ``SimConfig()``).
        friction: sliding friction of every geom.
        hulls: optional convex pieces (trimesh) overriding the object's CoACD hulls.
        fail_fast: stop at the first direction that fails (the data engine only needs the
            verdict of a failing grasp); the directions not run keep displacement NaN and no
            contact. ``passed`` and a passing grasp's figures are the same either way.
    """
    config = config or SimConfig()
    wall0 = _time.perf_counter()
    sim = _build(rig, params, object_geometry, object_pose, config, friction, backend, hulls)
    build_s = _time.perf_counter() - wall0
    try:
        r = _Runner(sim, config)
        m, d = r.m, r.d
        m.opt.gravity[:] = 0.0  # the hand is weightless; the object's weight is an applied force
        squeeze_disp, squeeze_contacts = r.squeeze()
        n = len(HOLD_DIRECTIONS)
        disp = np.full(n, np.inf)
        contact = np.zeros(n, dtype=bool)
        if not r.diverged:
            state = r.save()
            p_start = r.com_in_wrist()
            n_hold = int(round(HOLD_DURATION_S / config.timestep))
            weight = r.mass * config.gravity
            for k, direction in enumerate(HOLD_DIRECTIONS):
                r.restore(state)
                d.xfrc_applied[r.body, :3] = weight * direction
                if not r.run(n_hold):
                    break
                disp[k] = float(np.linalg.norm(r.com_in_wrist() - p_start))
                contact[k] = r.contacts() > 0
                if fail_fast and not (contact[k] and disp[k] < HOLD_TOLERANCE_M):
                    disp[k + 1:] = np.nan
                    break
        sim_s = _time.perf_counter() - wall0 - build_s
        per = contact & (disp < HOLD_TOLERANCE_M)
        return HoldTestResult(
            passed=bool(per.all() and not r.diverged),
            per_direction_displacement_m=disp,
            per_direction_contact=contact,
            per_direction_passed=per,
            squeeze_displacement_m=squeeze_disp,
            squeeze_contacts=squeeze_contacts,
            mass_kg=r.mass,
            diverged=r.diverged,
            message=r.message,
            timing={"build_s": build_s, "sim_s": sim_s, "wall_s": _time.perf_counter() - wall0, "steps": r.steps},
        )
    finally:
        sim.close()


def _shake_path(start: np.ndarray, dt: float) -> tuple[np.ndarray, int]:
    """Wrist target positions (n, 3) of the lift-and-shake (module docstring) and the number of
    steps of the lift + pause."""
    from photohoi_bench.sim.controls import min_jerk

    n_lift = int(round(LIFT_TIME_S / dt))
    n_pause = int(round(LIFT_HOLD_S / dt))
    n_axis = int(round(SHAKE_CYCLES / SHAKE_FREQUENCY_HZ / dt))
    n_end = int(round(SHAKE_HOLD_S / dt))
    lift = start + np.outer(min_jerk((np.arange(n_lift) + 1) / n_lift), [0.0, 0.0, LIFT_HEIGHT_M])
    top = start + np.array([0.0, 0.0, LIFT_HEIGHT_M])
    t = (np.arange(n_axis) + 1) * dt
    total = n_axis * dt
    edge = 0.5 / SHAKE_FREQUENCY_HZ
    env = min_jerk(t / edge) * min_jerk((total - t) / edge)
    wave = SHAKE_AMPLITUDE_M * env * np.sin(2.0 * np.pi * SHAKE_FREQUENCY_HZ * t)
    shake_x = top + np.outer(wave, [1.0, 0.0, 0.0])
    shake_y = top + np.outer(wave, [0.0, 1.0, 0.0])
    path = np.vstack([lift, np.tile(top, (n_pause, 1)), shake_x, shake_y, np.tile(top, (n_end, 1))])
    return path, n_lift + n_pause


def lift_and_shake_test(rig, params, object_geometry, object_pose, *, backend: str = "mujoco",
                        config: SimConfig | None = None, friction: float = 1.0, hulls=None) -> LiftShakeResult:
    """Lift the grasp 10 cm, shake it along x then y, and check the object stays in the hand
    (see the module docstring). Arguments as :func:`hold_test`."""
    config = config or SimConfig()
    wall0 = _time.perf_counter()
    sim = _build(rig, params, object_geometry, object_pose, config, friction, backend, hulls)
    build_s = _time.perf_counter() - wall0
    try:
        r = _Runner(sim, config)
        m, d = r.m, r.d
        g = m.opt.gravity.copy()
        m.opt.gravity[:] = 0.0
        squeeze_disp, _ = r.squeeze()
        m.opt.gravity[:] = g
        path, n_lift = _shake_path(d.mocap_pos[r.mocap].copy(), config.timestep)
        p0 = r.com_in_wrist()
        worst, at_lift = 0.0, float("nan")
        i = 0
        while i < len(path) and not r.diverged:
            j = min(len(path), i + SHAKE_SAMPLE_STEPS)
            if not r.run(j - i, wrist_pos=path[i:j]):
                break
            dist = float(np.linalg.norm(r.com_in_wrist() - p0))
            worst = max(worst, dist)
            if i < n_lift <= j:
                at_lift = dist
            i = j
            if dist > SHAKE_DROPPED_M:
                break
        final = float(np.linalg.norm(r.com_in_wrist() - p0)) if not r.diverged else float("inf")
        contact = (r.contacts() > 0) if not r.diverged else False
        sim_s = _time.perf_counter() - wall0 - build_s
        return LiftShakeResult(
            passed=bool(contact and worst < SHAKE_TOLERANCE_M and not r.diverged),
            max_displacement_m=worst if not r.diverged else float("inf"),
            lift_displacement_m=at_lift,
            final_displacement_m=final,
            contact_at_end=bool(contact),
            squeeze_displacement_m=squeeze_disp,
            mass_kg=r.mass,
            diverged=r.diverged,
            message=r.message,
            timing={"build_s": build_s, "sim_s": sim_s, "wall_s": _time.perf_counter() - wall0, "steps": r.steps},
        )
    finally:
        sim.close()


@dataclass(frozen=True)
class PickupResult:
    """Outcome of :func:`pickup_test` (SI units).

    Attributes:
        passed: at the end the object's centre of mass is at least ``min_rise_m`` above its
            rest, touches the hand and not the table.
        rise_m: the centre of mass's height above its rest at the end.
        contact_at_end / table_contact_at_end: hand-object and object-table contact at the end.
        approach_displacement_m: how far the object moved while the hand approached with its
            open pre-shape: a large value means the hand knocked it.
        grasp_displacement_m: how far it had moved from its rest when the grip was engaged
            (after the closing, before the lift).
        max_slip_m: largest wrist-frame centre-of-mass displacement during lift and hold, from
            where it was when the lift began.
        preshape: the pre-shape rule (:data:`PICKUP_PRESHAPES`); preshape_shares: with "clear",
            the share of its grasp angles each digit (``grip.CHAINS`` order) approached with.
        mass_kg, diverged, message, timing: as :class:`HoldTestResult`.
    """

    passed: bool
    rise_m: float
    contact_at_end: bool
    table_contact_at_end: bool
    approach_displacement_m: float
    grasp_displacement_m: float
    max_slip_m: float
    mass_kg: float
    min_rise_m: float = PICKUP_LIFT_M - PICKUP_TOLERANCE_M
    preshape: str = "fixed"
    preshape_shares: tuple = ()
    diverged: bool = False
    message: str = ""
    timing: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "passed": bool(self.passed),
            "rise_m": float(self.rise_m),
            "preshape": self.preshape,
            "preshape_shares": [float(x) for x in self.preshape_shares],
            "contact_at_end": bool(self.contact_at_end),
            "table_contact_at_end": bool(self.table_contact_at_end),
            "approach_displacement_m": float(self.approach_displacement_m),
            "grasp_displacement_m": float(self.grasp_displacement_m),
            "max_slip_m": float(self.max_slip_m),
            "mass_kg": float(self.mass_kg),
            "min_rise_m": float(self.min_rise_m),
            "diverged": bool(self.diverged),
            "message": self.message,
            "timing": dict(self.timing),
        }


def approach_direction(rig, params, object_geometry, object_pose) -> np.ndarray:
    """(3,) unit direction along which the hand of ``params`` approaches the object: from the
    palm centre (mean of the wrist and the four MCP keypoints) to the object's centre of mass,
    never upwards (a hand is not brought up from under the table)."""
    from photohoi_bench.hand import forward
    from photohoi_bench.hand.constants import KEYPOINT_NAMES

    palm = [KEYPOINT_NAMES.index(n) for n in ("wrist", "index_mcp", "middle_mcp", "ring_mcp", "pinky_mcp")]
    kp = forward(rig, params.to_numpy()).keypoints[0]
    pose = _check_pose(object_pose)
    com = pose[:3, :3] @ np.asarray(object_geometry.mesh.center_mass) + pose[:3, 3]
    a = com - kp[palm].mean(0)
    a[2] = min(a[2], 0.0)
    n = np.linalg.norm(a)
    return a / n if n > 1e-9 else np.array([0.0, 0.0, -1.0])


def clear_preshape(sim, grasp: np.ndarray, path: np.ndarray, *, hand=None, top: float = PICKUP_PRESHAPE,
                   steps: int = PICKUP_CLEAR_STEPS, clearance: float = PICKUP_CLEARANCE_M
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The "clear" pick-up pre-shape: hinge targets (J,) and the share (5,) of its grasp angles
    kept per digit (``grip.CHAINS`` order). Per digit, the largest share in ``linspace(top, 0,
    steps)`` at which the digit's capsules stay ``clearance`` (m) from the object and the support
    at every wrist position of ``path`` (P, 3) (the hand's free joint moved there, its rotation
    kept); where none clears, the share with the largest clearance. ``hand``: the model's
    :func:`~photohoi_bench.sim.grip.mj_hand` (built if None). Reads a scratch copy of
    ``sim.data`` (positions only, ``mj_kinematics``); the simulation itself is untouched."""
    import mujoco

    from photohoi_bench.sim.grip import CHAINS, mj_hand

    hand = hand or mj_hand(sim)
    m = sim.model
    d = mujoco.MjData(m)
    mujoco.mj_copyData(d, m, sim.data)
    obstacles = np.flatnonzero(sim.object_geoms() | sim.support_geoms()).tolist()
    digits = [np.flatnonzero(hand.geom_chain == k).tolist() for k in range(len(CHAINS))]
    shares = np.linspace(top, 0.0, steps)
    reach = clearance + 0.05  # mj_geomDistance's distmax: farther is clear anyway
    # clearance (shares, digits): the smallest digit-obstacle distance over the path; a digit
    # is settled at the first share that clears, so later shares skip it
    dist = np.full((steps, len(digits)), np.inf)
    share = np.full(len(digits), np.nan)
    free = hand.free_qadr
    wrist0 = d.qpos[free:free + 3].copy()
    for i, f in enumerate(shares):
        d.qpos[hand.hinge_qadr] = f * grasp
        open_digits = [k for k in range(len(digits)) if np.isnan(share[k])]
        for p in path:
            d.qpos[free:free + 3] = wrist0 + (p - path[-1])
            mujoco.mj_kinematics(m, d)
            for k in open_digits:
                for g in digits[k]:
                    for o in obstacles:
                        dist[i, k] = min(dist[i, k], mujoco.mj_geomDistance(m, d, g, o, reach, None))
        for k in open_digits:
            if dist[i, k] >= clearance:
                share[k] = f
    unsettled = np.isnan(share)
    share[unsettled] = shares[np.argmax(dist[:, unsettled], axis=0)]
    per_hinge = np.where(hand.hinge_chain >= 0, share[np.maximum(hand.hinge_chain, 0)], top)
    return per_hinge * grasp, share


def _close_until_contact(r: _Runner, hand, path: np.ndarray) -> bool:
    """Run the closing ``path`` (n, J) of posed targets, a digit's targets held where they are
    from the grip tick at which it touches the object (the "contact" closing); ``hand``: the
    model's :func:`~photohoi_bench.sim.grip.mj_hand`."""
    from photohoi_bench.sim.grip import PALM, touching_chains

    held = np.zeros(PALM + 1, bool)  # per chain, the palm's entry unused
    path = path.copy()
    tick = max(1, int(r.config.grip_tick_steps))
    for i in range(0, len(path), tick):
        j = min(len(path), i + tick)
        if not r.run(j - i, fingers=path[i:j]):
            return False
        new = touching_chains(r.d, hand)
        new[PALM] = False
        new &= ~held
        if new.any():
            held |= new
            rows = np.isin(hand.hinge_chain, np.flatnonzero(new))
            path[j:, rows] = path[j - 1, rows]
    return True


def pickup_test(rig, params, object_geometry, object_pose, *, backend: str = "mujoco", config: SimConfig | None = None,
                friction: float = 1.0, hulls=None, table_height: float | None = None,
                approach=None, preshape: str = "fixed", closing: str = "full") -> PickupResult:
    """Tabletop pick-up: the object rests on a table at ``object_pose`` (4, 4) (the table top at
    its lowest point unless ``table_height`` is given); the hand starts ``PICKUP_BACKOFF_M``
    back along ``approach`` (default :func:`approach_direction`) from its grasp ``params`` (world
    frame, at the object's rest pose) with the open pre-shape (every hinge at
    ``PICKUP_PRESHAPE`` of its grasp angle), moves in (min-jerk, ``PICKUP_APPROACH_S``), closes
    to the grasp (``PICKUP_CLOSE_S``), engages the judge's grip, lifts ``PICKUP_LIFT_M`` in
    ``PICKUP_LIFT_S`` and holds ``PICKUP_HOLD_S``; gravity acts on the object throughout and the
    weld carries the hand. With ``SimConfig.grip_backout`` the grasp is first corrected out of
    the object (:func:`~photohoi_bench.sim.grip.backout_penetration`) at the grasp pose.
    Passes when the object ends at least ``PICKUP_LIFT_M - PICKUP_TOLERANCE_M`` above its rest,
    touching the hand and not the table."""
    from photohoi_bench.core.types import SupportSurface
    from photohoi_bench.sim.controls import min_jerk
    from photohoi_bench.sim.grip import mj_hand
    from photohoi_bench.sim.mujoco_backend import MujocoBackend
    from photohoi_bench.sim.scene_model import PhysicsScene, geometry_body_spec

    config = config or SimConfig()
    if backend not in GRASP_TEST_BACKENDS:
        raise SchemaError(f"backend: the grasp tests are implemented for {GRASP_TEST_BACKENDS}, got {backend!r}")
    if not (np.isfinite(friction) and friction > 0):
        raise SchemaError(f"friction: expected a positive coefficient, got {friction}")
    if preshape not in PICKUP_PRESHAPES:
        raise SchemaError(f"preshape: expected one of {PICKUP_PRESHAPES}, got {preshape!r}")
    if closing not in PICKUP_CLOSINGS:
        raise SchemaError(f"closing: expected one of {PICKUP_CLOSINGS}, got {closing!r}")
    wall0 = _time.perf_counter()
    pose = _check_pose(object_pose).copy()
    a = approach_direction(rig, params, object_geometry, pose) if approach is None else np.asarray(approach, float)
    a = a / np.linalg.norm(a)
    verts = object_geometry.mesh.vertices @ pose[:3, :3].T + pose[:3, 3]
    top = float(verts[:, 2].min()) if table_height is None else float(table_height)
    # the table top at PICKUP_TABLE_TOP (the MuJoCo scene has a floor at z = 0)
    lift = np.array([0.0, 0.0, PICKUP_TABLE_TOP - top])
    pose[:3, 3] += lift
    rig, wpos, wquat, fingers = _hand_targets(rig, params)
    wpos = wpos + lift
    body = geometry_body_spec("object", object_geometry.mesh, object_geometry.density_kg_m3, pose[:3, :3], pose[:3, 3],
                              config, hulls)
    xy = verts[:, :2].mean(0)
    support = SupportSurface(center_xy=xy, size=np.array([PICKUP_TABLE_SIZE_M, PICKUP_TABLE_SIZE_M]), top_height=PICKUP_TABLE_TOP)
    sim = MujocoBackend(PhysicsScene(support, body, (), rig, wpos, wquat, fingers, float(friction)), config)
    build_s = _time.perf_counter() - wall0
    try:
        import mujoco

        r = _Runner(sim, config)  # backs the grasp out of the object (at the grasp pose) if configured
        m, d = r.m, r.d
        free = sim.hand_free_qpos_adr
        if free < 0:
            raise RuntimeError("the hand has no free joint")
        grasp_wrist = d.mocap_pos[r.mocap].copy()
        grasp = r.fingers0.copy()
        start = grasp_wrist - PICKUP_BACKOFF_M * a
        shares = None
        hand = mj_hand(sim) if preshape == "clear" or closing == "contact" else None
        if preshape == "clear":  # the hand is still at its grasp pose (the free joint at grasp_wrist)
            path = start + np.outer(np.linspace(0.0, 1.0, PICKUP_CLEAR_SAMPLES), grasp_wrist - start)
            pre, shares = clear_preshape(sim, grasp, path, hand=hand)
        else:
            pre = PICKUP_PRESHAPE * grasp
        # teleport the hand to its start (weld pose and hinge angles), object untouched
        d.qpos[free:free + 3] += start - grasp_wrist
        d.mocap_pos[r.mocap] = start
        d.qpos[sim.hinge_qpos_adr] = pre
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        p_rest = d.xipos[r.body].copy()
        dt = config.timestep
        n_app = int(round(PICKUP_APPROACH_S / dt))
        n_close = int(round(PICKUP_CLOSE_S / dt))
        s = min_jerk((np.arange(n_app) + 1) / n_app)
        r.damp_object(True)  # the approach and the closing are quasi-static too (Runner.damp_object)
        ok = r.run(n_app, fingers=np.tile(pre, (n_app, 1)), wrist_pos=start + np.outer(s, grasp_wrist - start))
        approach_disp = float(np.linalg.norm(d.xipos[r.body] - p_rest))
        s = min_jerk((np.arange(n_close) + 1) / n_close)
        closing_path = pre + np.outer(s, grasp - pre)
        if closing == "contact":
            ok = ok and _close_until_contact(r, hand, closing_path)
        else:
            ok = ok and r.run(n_close, fingers=closing_path)
        ok = ok and r.engage()
        close_disp = float(np.linalg.norm(d.xipos[r.body] - p_rest))
        n_lift = int(round(PICKUP_LIFT_S / dt))
        n_hold = int(round(PICKUP_HOLD_S / dt))
        s = min_jerk((np.arange(n_lift) + 1) / n_lift)
        top_wrist = grasp_wrist + np.array([0.0, 0.0, PICKUP_LIFT_M])
        p0 = r.com_in_wrist()
        slip = 0.0
        path = np.vstack([grasp_wrist + np.outer(s, top_wrist - grasp_wrist), np.tile(top_wrist, (n_hold, 1))])
        i = 0
        while ok and i < len(path):
            j = min(len(path), i + SHAKE_SAMPLE_STEPS)
            ok = r.run(j - i, wrist_pos=path[i:j])
            slip = max(slip, float(np.linalg.norm(r.com_in_wrist() - p0)))
            i = j
        rise = float(d.xipos[r.body][2] - p_rest[2]) if not r.diverged else float("nan")
        c = sim.contacts() if not r.diverged else None
        contact = bool(c is not None and c.hand_object > 0)
        on_table = bool(c is not None and c.object_support > 0)
        min_rise = PICKUP_LIFT_M - PICKUP_TOLERANCE_M
        return PickupResult(
            passed=bool(not r.diverged and contact and not on_table and rise >= min_rise),
            rise_m=rise, contact_at_end=contact, table_contact_at_end=on_table, approach_displacement_m=approach_disp,
            grasp_displacement_m=close_disp,
            max_slip_m=slip, mass_kg=r.mass, preshape=preshape, preshape_shares=() if shares is None else tuple(shares),
            diverged=r.diverged, message=r.message,
            timing={"build_s": build_s, "sim_s": _time.perf_counter() - wall0 - build_s,
                    "wall_s": _time.perf_counter() - wall0, "steps": r.steps})
    finally:
        sim.close()



def state_params(state):
    """``HandParams`` (batch 1) and the rig of a ``core.types.HandState``."""
    from photohoi_bench.hand import default_rig, make_params

    rig = default_rig(state.side, float(state.scale))
    return rig, make_params(hand_pose=state.hand_pose[None], global_orient=state.global_orient[None],
                            transl=state.transl[None])
