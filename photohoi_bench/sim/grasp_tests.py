"""Static grasp tests in MuJoCo: the DexGraspNet-style hold test and a lift-and-shake test.

Both take one rig pose (``HandParams``, batch 1, world frame) and one object (an
``ObjectGeometry`` at a (4, 4) object-to-world pose) and build one MuJoCo model per call with the
replay backend's own model construction (:class:`~photohoi_bench.sim.mujoco_backend.MujocoBackend`
on a :class:`~photohoi_bench.sim.scene_model.PhysicsScene` without support): the rig's capsules
with its position servos and human-hand torque caps, the wrist held by the soft weld to a
stationary mocap target, the object a free body made of its CoACD hulls (cached) with mass =
mesh volume x the object's density and the solid mesh's inertia; no table, no floor, no other
object. Every geom carries the sliding friction ``friction`` (default 1.0; MuJoCo takes the max
of a pair). Nothing ties the object to the hand: it is held only by contact and friction. The
physics settings are those of :class:`~photohoi_bench.sim.contract.SimConfig` (2 ms implicit
steps, Newton solver, elliptic cones, impratio 10). Nothing is recorded per step: the results
carry the figures below only. A call is deterministic (a fresh model, fixed step count).

Pre-squeeze (both tests): a kinematic grasp pose encodes no squeeze force, so, like the replay's
``SimConfig.grip_bias`` (and DexGraspNet's joint targets moved past the contact), the servo
targets of every ``_bend`` hinge are raised by ``config.grip_bias`` (0.12 rad) of flexion, ramped
linearly over ``config.grip_ramp_time`` (0.2 s) and held for ``SQUEEZE_SETTLE_S`` more, with no
gravity acting. The state at the end of the squeeze is "rest at the grasp"; the object's motion
during it is reported as ``squeeze_displacement_m``.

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
    """Thin stepping helpers over a built MujocoBackend (no per-step recording)."""

    def __init__(self, sim, config: SimConfig) -> None:
        import mujoco

        self._mj = mujoco
        self.sim = sim
        self.m, self.d = sim.model, sim.data
        self.config = config
        self.body = sim._obj_body
        self.wrist = sim._wrist_body
        self.mocap = sim._mocap
        self.mass = float(self.m.body_mass[self.body])
        self.bend = np.array([n.endswith(BEND_SUFFIX) for n in sim.hinge_names], dtype=np.float64)
        self.fingers0 = sim.physics_scene.fingers0.copy()
        self.steps = 0
        self.diverged, self.message = False, ""

    def com_in_wrist(self) -> np.ndarray:
        d = self.d
        r = d.xmat[self.wrist].reshape(3, 3)
        return r.T @ (d.xipos[self.body] - d.xpos[self.wrist])

    def contacts(self) -> int:
        return int(self.sim.contacts().hand_object)

    def run(self, n: int, fingers: np.ndarray | None = None, wrist_pos: np.ndarray | None = None) -> bool:
        """Step n times; per-step finger targets (n, J) and wrist positions (n, 3) or held."""
        m, d, step = self.m, self.d, self._mj.mj_step
        k = self.mocap
        for i in range(n):
            if fingers is not None:
                d.ctrl[:] = fingers[i]
            if wrist_pos is not None:
                d.mocap_pos[k] = wrist_pos[i]
            step(m, d)
        self.steps += n
        why = self.sim.check_divergence()
        if why is not None:
            self.diverged, self.message = True, why
            return False
        return True

    def squeeze(self) -> tuple[np.ndarray, float, int]:
        """Gravity-free pre-squeeze (module docstring); returns (squeezed targets, object
        displacement during it, contacts at its end)."""
        c = self.config
        dt = c.timestep
        n_ramp = max(1, int(round(c.grip_ramp_time / dt)))
        n_hold = int(round(SQUEEZE_SETTLE_S / dt))
        ramp = np.minimum((np.arange(n_ramp) + 1) / n_ramp, 1.0)
        targets = self.fingers0[None] + c.grip_bias * ramp[:, None] * self.bend[None]
        lo, hi = self.m.actuator_ctrlrange[:, 0], self.m.actuator_ctrlrange[:, 1]
        targets = np.clip(targets, lo, hi)
        p0 = self.d.xipos[self.body].copy()
        self.run(n_ramp, targets)
        if not self.diverged:
            self.run(n_hold)
        return targets[-1], float(np.linalg.norm(self.d.xipos[self.body] - p0)), self.contacts()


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
        import mujoco

        r = _Runner(sim, config)
        m, d = r.m, r.d
        m.opt.gravity[:] = 0.0  # the hand is weightless; the object's weight is an applied force
        squeezed, squeeze_disp, squeeze_contacts = r.squeeze()
        n = len(HOLD_DIRECTIONS)
        disp = np.full(n, np.inf)
        contact = np.zeros(n, dtype=bool)
        if not r.diverged:
            state = _save(d)
            p_start = r.com_in_wrist()
            n_hold = int(round(HOLD_DURATION_S / config.timestep))
            weight = r.mass * config.gravity
            for k, direction in enumerate(HOLD_DIRECTIONS):
                _restore(mujoco, m, d, state)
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
        _, squeeze_disp, _ = r.squeeze()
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


def state_params(state):
    """``HandParams`` (batch 1) and the rig of a ``core.types.HandState``."""
    from photohoi_bench.hand import default_rig, make_params

    rig = default_rig(state.side, float(state.scale))
    return rig, make_params(hand_pose=state.hand_pose[None], global_orient=state.global_orient[None],
                            transl=state.transl[None])
