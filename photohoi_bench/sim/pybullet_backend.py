"""The PyBullet backend: the same scene as the MuJoCo one, through PyBullet's API.

- floor plane, the support as a static box; every scene object a free body made of its convex
  hulls (written once per replay as a multi-object OBJ, which PyBullet loads as a compound of
  convex hulls), with the solid mesh's mass, centre of mass and principal inertia;
- the rig from ``hand.to_urdf`` (22 revolute joints, capsules), its base (the wrist) held by a
  fixed constraint to a moving world frame with ``maxForce = wrist_max_force`` (N), updated every
  step with ``changeConstraint``; finger joints in POSITION_CONTROL made to act like the rig's
  spring servos (the MuJoCo ones): time constant kv / kp, force limit re-set every step to the
  spring's torque, capped at the rig's torque caps (see ``VELOCITY_GAIN``);
- Bullet multiplies the two friction coefficients of a pair, so every body gets sqrt(mu) and
  every pair ends with the trial's mu;
- the solver runs ``SOLVER_ITERATIONS_FACTOR`` x ``SimConfig.iterations`` iterations;
- nothing arbitrary reaches the engine: the principal frame of a body with equal moments and the
  order of its hulls and hull vertices are canonical (``_principal``, :func:`~photohoi_bench.sim.scene_model.ordered_hulls`), so
  that the verdict does not depend on the LAPACK build or on the hull order.

PyBullet's base pose is its centre-of-mass frame; this module converts to and from the body
frames that the rest of the package uses.
"""

from __future__ import annotations

import logging
import os
import tempfile

import numpy as np

from photohoi_bench.core.errors import OptionalDependencyError
from photohoi_bench.core.types import HOISequence, Scene, TrialConditions
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import hinge_names as rig_hinge_names
from photohoi_bench.hand import to_urdf
from photohoi_bench.hand.export import KV_OVER_KP, SATURATION_ERROR
from photohoi_bench.sim.contract import Backend, ContactSummary, SimConfig, SimState, StepTargets
from photohoi_bench.sim.scene_model import BodySpec, PhysicsScene, ordered_hulls, physics_scene

logger = logging.getLogger(__name__)

# PyBullet's finger motor is a velocity constraint: its target velocity is
# position_gain * error / dt + velocity_gain * (0 - qdot), held with at most the motor's force.
# The rig's servos are springs (hand.export: tau = kp error - kv qdot, capped): the gain below
# gives the constraint the spring's time constant kv / kp, and the force limit is re-set every
# step to the spring's torque kp (|error| + kv/kp |qdot|) (capped), so that a finger blocked by the
# object squeezes with the torque the MuJoCo servo would apply, not with its cap.
VELOCITY_GAIN = 1.0
# principal moments closer than this (relative) are one degenerate moment (see _principal)
DEGENERATE_REL_TOL = 1e-6
# components of a unit axis below this are zero (sign and tie rules of _principal)
AXIS_ZERO = 1e-9
# Bullet's sequential-impulse solver needs this many times SimConfig.iterations (MuJoCo's Newton
# iterations) before the friction of a multi-finger grasp converges: at 50 or 100 iterations a
# 0.5 kg box slipped out of the scripted good grasp in every one of 6 equivalent base frames,
# at 200 it held in all 6 (so did the can and the bottle)
SOLVER_ITERATIONS_FACTOR = 4
# mass (kg) and inertia (kg m^2) given to the URDF's intermediate hinge links
INTERMEDIATE_LINK_MASS = 0.005
INTERMEDIATE_LINK_INERTIA = 1e-6


def _import_pybullet():
    try:
        import pybullet
    except ImportError as exc:
        raise OptionalDependencyError("the PyBullet backend needs the 'pybullet' package "
                                      "(pip install 'photohoi-bench[pybullet]' or pip install pybullet)") from exc
    return pybullet


def _xyzw(q_wxyz) -> list[float]:
    q = np.asarray(q_wxyz, dtype=np.float64)
    return [float(q[1]), float(q[2]), float(q[3]), float(q[0])]


def _wxyz(q_xyzw) -> np.ndarray:
    return np.array([q_xyzw[3], q_xyzw[0], q_xyzw[1], q_xyzw[2]], dtype=np.float64)


def _first_sign(col: np.ndarray) -> np.ndarray:
    """``col`` with its first clearly non-zero component made positive."""
    k = int(np.flatnonzero(np.abs(col) > AXIS_ZERO)[0])
    return col if col[k] > 0 else -col


def _principal(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments (3,) ascending and axes (3, 3) (a proper rotation) of an inertia tensor,
    chosen by a rule that does not depend on the LAPACK build.

    Eigenvectors are defined up to sign, and those of equal moments (a can, a square box: any
    body with a symmetry axis) up to any rotation in their plane; which one ``eigh`` returns
    differs between BLAS kernels and CPUs. PyBullet's base frame IS this frame, so an arbitrary
    choice changed the contact processing and so the verdict of a marginal grasp from machine to
    machine (tests/test_sim_pybullet.py::test_good_grasp_carries[cylinder] failed on fresh
    machines). Here: every axis has its first non-zero component positive; moments within
    DEGENERATE_REL_TOL of each other are made equal and their plane gets the body axes projected
    into it (the body axis most orthogonal to the odd axis first); three equal moments give the
    body frame itself."""
    w, v = np.linalg.eigh(0.5 * (inertia + inertia.T))
    tol = DEGENERATE_REL_TOL * max(float(np.abs(w).max()), 1e-300)
    if w[2] - w[0] <= tol:
        return np.full(3, max(float(w.mean()), 1e-12)), np.eye(3)
    axes = np.stack([_first_sign(v[:, k]) for k in range(3)], axis=1)
    pair = (0, 1) if w[1] - w[0] <= tol else (1, 2) if w[2] - w[1] <= tol else None
    if pair is not None:
        odd = axes[:, 3 - sum(pair)]
        # the body axis most orthogonal to the odd one (ties within AXIS_ZERO: the lowest index)
        k = int(np.flatnonzero(np.abs(odd) <= np.abs(odd).min() + AXIS_ZERO)[0])
        u = np.eye(3)[k] - odd[k] * odd
        u /= np.linalg.norm(u)
        axes[:, pair[0]], axes[:, pair[1]] = u, np.cross(odd, u)
        w[list(pair)] = w[list(pair)].mean()
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    return np.maximum(w, 1e-12), axes


class _Body:
    """Frames of one free body: body frame <-> PyBullet's inertial frame."""

    def __init__(self, uid: int, com: np.ndarray, r_inertial: np.ndarray) -> None:
        self.uid, self.com, self.r_in = uid, com, r_inertial


class PybulletBackend(Backend):
    """PyBullet replay scene (see the module docstring)."""

    name = "pybullet"

    def __init__(self, ps: PhysicsScene, config: SimConfig) -> None:
        p = _import_pybullet()
        self._p = p
        self.config = config
        self.physics_scene = ps
        self._cid = p.connect(p.DIRECT)
        self._tmp = tempfile.TemporaryDirectory(prefix="photohoi_pb_")
        c = self._cid
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -config.gravity, physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=config.timestep, numSolverIterations=SOLVER_ITERATIONS_FACTOR * config.iterations,
                                    numSubSteps=0,
                                    deterministicOverlappingPairs=1, physicsClientId=c)
        mu = float(np.sqrt(ps.friction))
        self._friction = (mu, float(np.sqrt(config.torsional_friction)), float(np.sqrt(config.rolling_friction)))
        floor = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
        self._floor = p.createMultiBody(0, floor, physicsClientId=c)
        sup = ps.support
        box = p.createCollisionShape(p.GEOM_BOX, halfExtents=[sup.size[0] / 2, sup.size[1] / 2, sup.thickness / 2],
                                     physicsClientId=c)
        self._table = p.createMultiBody(0, box, basePosition=[sup.center_xy[0], sup.center_xy[1], sup.top_height - sup.thickness / 2],
                                        physicsClientId=c)
        for uid in (self._floor, self._table):
            self._set_friction(uid, -1)
        self._obj = self._make_body(ps.target)
        self._others = [self._make_body(b) for b in ps.others]
        self.object_id = ps.target.instance_id
        self.other_ids = tuple(b.instance_id for b in ps.others)
        self._make_hand(ps)
        self._steps = 0

    # ---- construction ------------------------------------------------------------------
    def _set_friction(self, uid: int, link: int) -> None:
        lat, spin, roll = self._friction
        self._p.changeDynamics(uid, link, lateralFriction=lat, spinningFriction=spin, rollingFriction=roll,
                               physicsClientId=self._cid)

    def _make_body(self, body: BodySpec) -> _Body:
        p, c = self._p, self._cid
        path = os.path.join(self._tmp.name, f"{body.instance_id}.obj")
        lines, base = [], 1
        for i, (v, f) in enumerate(ordered_hulls(body)):
            lines.append(f"o hull{i}")
            lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in v]
            lines += [f"f {a + base} {b + base} {d + base}" for a, b, d in f]
            base += len(v)
        with open(path, "w") as fh:
            fh.write("\n".join(lines) + "\n")
        moments, axes = _principal(body.inertia)
        # PyBullet's base frame is the principal inertial frame (com, axes); the hulls are in the
        # body frame: x_base = axes^T (x_body - com)
        shape = p.createCollisionShape(p.GEOM_MESH, fileName=path, collisionFramePosition=(-(axes.T @ body.com)).tolist(),
                                       collisionFrameOrientation=_xyzw(rot.matrix_to_quat(axes.T)), physicsClientId=c)
        r_body = rot.quat_to_matrix(body.quat)
        com_world = body.pos + r_body @ body.com
        uid = p.createMultiBody(body.mass, shape, basePosition=com_world.tolist(),
                                baseOrientation=_xyzw(rot.matrix_to_quat(r_body @ axes)), physicsClientId=c)
        p.changeDynamics(uid, -1, localInertiaDiagonal=moments.tolist(), physicsClientId=c)
        self._set_friction(uid, -1)
        return _Body(uid, np.asarray(body.com), axes)

    def _make_hand(self, ps: PhysicsScene) -> None:
        p, c, cfg = self._p, self._cid, self.config
        path = os.path.join(self._tmp.name, "hand.urdf")
        with open(path, "w") as fh:
            fh.write(to_urdf(ps.rig))
        hand = p.loadURDF(path, useFixedBase=False, physicsClientId=c)
        self._hand = hand
        info = p.getDynamicsInfo(hand, -1, physicsClientId=c)
        self._hand_com = np.array(info[3])
        self._hand_r_in = rot.quat_to_matrix(_wxyz(info[4]))
        names = rig_hinge_names(ps.rig)
        self.hinge_names = tuple(names)
        by_name = {}
        for j in range(p.getNumJoints(hand, physicsClientId=c)):
            ji = p.getJointInfo(hand, j, physicsClientId=c)
            by_name[ji[1].decode()] = (j, ji[10])  # index, max force
            self._set_friction(hand, j)
        self._set_friction(hand, -1)
        self._joints = [by_name[n][0] for n in names]
        self._forces = np.array([by_name[n][1] * cfg.finger_force_scale for n in names])
        # the URDF's effort is the cap; kp reaches it at SATURATION_ERROR (hand.export)
        self._kp = np.array([by_name[n][1] for n in names]) / SATURATION_ERROR * cfg.finger_gain_scale
        self._position_gain = cfg.timestep / KV_OVER_KP
        for j in range(-1, p.getNumJoints(hand, physicsClientId=c)):
            p.changeDynamics(hand, j, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
            if j >= 0 and p.getJointInfo(hand, j, physicsClientId=c)[12].decode().endswith("_link"):
                # the URDF's massless-like links between the hinges of one MANO joint (1e-4 kg,
                # 1e-9 kg m^2) make Bullet's articulation solver blow up; give them a few grams
                p.changeDynamics(hand, j, mass=INTERMEDIATE_LINK_MASS,
                                 localInertiaDiagonal=[INTERMEDIATE_LINK_INERTIA] * 3, physicsClientId=c)
        self._set_wrist_pose(ps.wrist_pos0, ps.wrist_quat0)
        for j, q in zip(self._joints, ps.fingers0):
            p.resetJointState(hand, j, float(q), physicsClientId=c)
        # parent frame: the link frame seen from PyBullet's base (inertial) frame
        r_in = self._hand_r_in
        self._constraint = p.createConstraint(
            hand, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0],
            parentFramePosition=(-(r_in.T @ self._hand_com)).tolist(),
            childFramePosition=np.asarray(ps.wrist_pos0).tolist(),
            parentFrameOrientation=_xyzw(rot.matrix_to_quat(r_in.T)),
            childFrameOrientation=_xyzw(ps.wrist_quat0), physicsClientId=c)
        p.changeConstraint(self._constraint, maxForce=cfg.wrist_max_force, physicsClientId=c)
        self._servo(ps.fingers0)

    def _set_wrist_pose(self, pos, quat) -> None:
        r = rot.quat_to_matrix(quat)
        com = np.asarray(pos) + r @ self._hand_com
        self._p.resetBasePositionAndOrientation(self._hand, com.tolist(), _xyzw(rot.matrix_to_quat(r @ self._hand_r_in)),
                                                physicsClientId=self._cid)

    def _servo(self, targets) -> None:
        p, c = self._p, self._cid
        n = len(self._joints)
        targets = np.asarray(targets, dtype=np.float64)
        js = p.getJointStates(self._hand, self._joints, physicsClientId=c)
        q = np.array([s[0] for s in js])
        qd = np.array([s[1] for s in js])
        force = np.minimum(self._kp * (np.abs(targets - q) + KV_OVER_KP * np.abs(qd)), self._forces)
        p.setJointMotorControlArray(self._hand, self._joints, p.POSITION_CONTROL,
                                    targetPositions=targets.tolist(), forces=force.tolist(),
                                    positionGains=[self._position_gain] * n, velocityGains=[VELOCITY_GAIN] * n,
                                    physicsClientId=c)

    @classmethod
    def build(cls, scene: Scene, sequence: HOISequence, conditions: TrialConditions, config: SimConfig) -> PybulletBackend:
        return cls(physics_scene(scene, sequence, conditions, config), config)

    # ---- the contract ------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self._steps * self.config.timestep

    @property
    def object_mass_kg(self) -> float:
        """The interaction object's simulated mass (the grip's force target scales with it)."""
        return float(self._p.getDynamicsInfo(self._obj.uid, -1, physicsClientId=self._cid)[0])

    # ---- handles for the judge's own PyBullet-side reader (the grip's contact points) --------
    @property
    def bullet(self):
        """The ``pybullet`` module this backend drives (its calls take ``client_id``)."""
        return self._p

    @property
    def client_id(self) -> int:
        """This backend's own physics client (DIRECT)."""
        return self._cid

    @property
    def hand_uid(self) -> int:
        return self._hand

    @property
    def object_uid(self) -> int:
        return self._obj.uid

    @property
    def joint_indices(self) -> tuple[int, ...]:
        """The finger hinges' joint indices in the hand's multibody, in ``hinge_names`` order."""
        return tuple(self._joints)

    def step(self, targets: StepTargets) -> int:
        p, c, cid, f = self._p, self._cid, self._constraint, self.config.wrist_max_force
        for i in range(len(targets)):
            p.changeConstraint(cid, jointChildPivot=targets.wrist_pos[i].tolist(),
                               jointChildFrameOrientation=_xyzw(targets.wrist_quat[i]), maxForce=f, physicsClientId=c)
            self._servo(targets.fingers[i])
            p.stepSimulation(physicsClientId=c)
        self._steps += len(targets)
        return len(targets)

    def _pose(self, b: _Body) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        p, c = self._p, self._cid
        pos, orn = p.getBasePositionAndOrientation(b.uid, physicsClientId=c)
        lin, ang = p.getBaseVelocity(b.uid, physicsClientId=c)
        r = rot.quat_to_matrix(_wxyz(orn)) @ b.r_in.T
        origin = np.array(pos) - r @ b.com
        v = np.array(lin) + np.cross(np.array(ang), origin - np.array(pos))
        return origin, rot.matrix_to_quat(r), v, np.array(ang)

    def state(self) -> SimState:
        p, c = self._p, self._cid
        op, oq, ov, ow = self._pose(self._obj)
        others = [self._pose(b) for b in self._others]
        hp, hq = p.getBasePositionAndOrientation(self._hand, physicsClientId=c)
        r = rot.quat_to_matrix(_wxyz(hq)) @ self._hand_r_in.T
        wrist = np.array(hp) - r @ self._hand_com
        js = p.getJointStates(self._hand, self._joints, physicsClientId=c)
        k = len(others)
        return SimState(
            time=self.time, object_pos=op, object_quat=oq, object_linvel=ov, object_angvel=ow,
            wrist_pos=wrist, wrist_quat=rot.matrix_to_quat(r), finger_qpos=np.array([s[0] for s in js]),
            other_pos=np.array([o[0] for o in others]).reshape(k, 3), other_quat=np.array([o[1] for o in others]).reshape(k, 4),
            other_linvel=np.array([o[2] for o in others]).reshape(k, 3), other_angvel=np.array([o[3] for o in others]).reshape(k, 3),
        )

    def _count(self, a: int, b: int) -> tuple[int, float]:
        pts = self._p.getContactPoints(bodyA=a, bodyB=b, physicsClientId=self._cid)
        return len(pts), float(sum(pt[9] for pt in pts))

    def contacts(self) -> ContactSummary:
        h, o = self._hand, self._obj.uid
        n_ho, f_ho = self._count(h, o)
        return ContactSummary(
            hand_object=n_ho, hand_object_force=f_ho, object_support=self._count(o, self._table)[0],
            hand_support=self._count(h, self._table)[0],
            hand_other=np.array([self._count(h, b.uid)[0] for b in self._others], dtype=np.int64),
            object_other=np.array([self._count(o, b.uid)[0] for b in self._others], dtype=np.int64),
        )

    def check_divergence(self) -> str | None:
        p, c = self._p, self._cid
        for uid in [self._hand, self._obj.uid] + [b.uid for b in self._others]:
            pos, _ = p.getBasePositionAndOrientation(uid, physicsClientId=c)
            lin, ang = p.getBaseVelocity(uid, physicsClientId=c)
            if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(lin)) and np.all(np.isfinite(ang))):
                return f"non-finite state at t = {self.time:.3f} s"
            if np.linalg.norm(lin) > self.config.max_speed:
                return f"a body moves at {np.linalg.norm(lin):.3g} m/s (> max_speed {self.config.max_speed} m/s) at t = {self.time:.3f} s"
            if np.linalg.norm(ang) > self.config.max_angular_speed:
                return (f"a body spins at {np.linalg.norm(ang):.3g} rad/s (> max_angular_speed "
                        f"{self.config.max_angular_speed} rad/s) at t = {self.time:.3f} s")
        js = p.getJointStates(self._hand, self._joints, physicsClientId=c)
        if not np.all(np.isfinite([s[0] for s in js] + [s[1] for s in js])):
            return f"non-finite finger joint state at t = {self.time:.3f} s"
        return None

    def close(self) -> None:
        if getattr(self, "_cid", None) is not None:
            try:
                self._p.disconnect(physicsClientId=self._cid)
            finally:
                self._cid = None
                self._tmp.cleanup()
