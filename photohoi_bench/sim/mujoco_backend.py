"""The MuJoCo backend (primary).

Model (composed with ``dm_control.mjcf`` by :mod:`photohoi_bench.sim.mjcf_models`, compiled once
per replay; the hulls come from the CoACD cache):

- floor plane at z = 0 and the support as a static box whose top face is the table top (neither
  when ``PhysicsScene.support`` is None: the grasp tests of :mod:`photohoi_bench.sim.grasp_tests`);
- every scene object an attached model on a free joint made of its convex hulls (mesh geoms)
  with the mass, centre of mass and inertia of its solid mesh (``<inertial>``), condim 4
  (sliding + torsional friction);
- the rig of :mod:`photohoi_bench.hand` (``rig_model``: 22 hinges with position servos and
  human-hand torque caps, capsule collision) attached on a free joint, its wrist pulled to a mocap
  body by a soft weld (``solref = (weld_timeconst, weld_dampratio)``); the mocap body follows the
  sequence. Nothing ties the object to the hand: it moves only through contacts.
- every geom gets the trial's sliding friction (MuJoCo combines a pair by the max, so hand and
  object must carry the same value for the trial's coefficient to be the one in effect).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from photohoi_bench.core.errors import OptionalDependencyError, PhotoHOIError
from photohoi_bench.core.types import HOISequence, Scene, TrialConditions
from photohoi_bench.sim.contract import Backend, ContactSummary, SimConfig, SimState, StepTargets
from photohoi_bench.sim.mjcf_models import SceneNames, scene_model
from photohoi_bench.sim.scene_model import PhysicsScene, physics_scene

logger = logging.getLogger(__name__)

# geom categories used to classify contacts
_HAND, _OBJECT, _SUPPORT, _FLOOR, _OTHER0 = 0, 1, 2, 3, 4


class SimulationBuildError(PhotoHOIError, RuntimeError):
    """A replay scene could not be compiled into a physics model."""


def _import_mujoco():
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - mujoco is a core dependency
        raise OptionalDependencyError("the MuJoCo backend needs the 'mujoco' package (pip install mujoco)") from exc
    return mujoco


def compile_scene(ps: PhysicsScene, config: SimConfig, visual_meshes: bool = False):
    """(MjModel, SceneNames, mjcf RootElement) of a physics scene."""
    mujoco = _import_mujoco()
    root, names = scene_model(ps, config, visual_meshes=visual_meshes)
    try:
        model = mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())
    except ValueError as exc:
        raise SimulationBuildError(f"MuJoCo could not compile the replay scene: {exc}") from exc
    return model, names, root


def normal_forces(model, data, contacts: np.ndarray, buf: np.ndarray, elliptic: bool | None = None,
                  contact=None) -> np.ndarray:
    """Normal force (N) of each of ``contacts`` (K,) indices into ``data.contact``: (K,).

    With elliptic cones a contact's normal force is its first constraint force, which is what
    ``mj_contactForce`` copies out (0 for an excluded contact, efc_address -1); reading
    ``efc_force`` at once saves a Python call per contact. Pyramidal cones must be decoded, so
    they go through ``mj_contactForce`` (``buf`` (6,) its output). ``elliptic``: the model's
    cone, when the caller has it (reading ``model.opt.cone`` costs more than the gather);
    ``contact``: ``data.contact``, when the caller has read it already."""
    if len(contacts) == 0:
        return np.zeros(0)
    if elliptic is None:
        elliptic = is_elliptic(model)
    if elliptic:
        adr = (data.contact if contact is None else contact).efc_address.take(contacts)
        if np.minimum.reduce(adr) >= 0:  # no contact excluded (the common case, in one call)
            return data.efc_force.take(adr)
        excluded = adr < 0
        if excluded.all():  # no constraint row to read (efc_force may be empty)
            return np.zeros(len(contacts))
        return np.where(excluded, 0.0, data.efc_force[np.maximum(adr, 0)])
    import mujoco

    out = np.empty(len(contacts))
    for k, i in enumerate(contacts.tolist()):
        mujoco.mj_contactForce(model, data, i, buf)
        out[k] = buf[0]
    return out


def is_elliptic(model) -> bool:
    """Whether the model's friction cones are elliptic (``normal_forces``' fast path)."""
    import mujoco

    return bool(model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC)


class MujocoBackend(Backend):
    """MuJoCo replay scene (see the module docstring)."""

    name = "mujoco"

    def __init__(self, ps: PhysicsScene, config: SimConfig) -> None:
        mujoco = _import_mujoco()
        self._mj = mujoco
        self.config = config
        self.physics_scene = ps
        self.model, self.names, self.mjcf_model = compile_scene(ps, config)
        m = self.model
        names: SceneNames = self.names
        hinges = names.hinges
        self.data = mujoco.MjData(m)
        self.object_id = ps.target.instance_id
        self.other_ids = tuple(b.instance_id for b in ps.others)
        self.hinge_names = tuple(hinges)
        name2id = lambda kind, n: mujoco.mj_name2id(m, kind, n)
        body = mujoco.mjtObj.mjOBJ_BODY
        self._obj_body = name2id(body, names.target)
        self._other_bodies = np.array([name2id(body, n) for n in names.others], dtype=np.int64)
        self._wrist_body = name2id(body, names.wrist)
        self._mocap = int(m.body_mocapid[name2id(body, names.mocap)])
        jnt = mujoco.mjtObj.mjOBJ_JOINT
        self._hinge_qadr = np.array([m.jnt_qposadr[name2id(jnt, h)] for h in hinges], dtype=np.int64)
        self._obj_dof = int(m.jnt_dofadr[name2id(jnt, names.target_joint)])
        self._other_dof = np.array([m.jnt_dofadr[name2id(jnt, n)] for n in names.other_joints], dtype=np.int64)
        self._free_dofs = np.array([m.jnt_dofadr[j] for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE],
                                   dtype=np.int64)
        self._free_vel = (self._free_dofs[:, None] + np.arange(6)).ravel()  # the free joints' 6 velocities
        hand_free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
                     and m.jnt_bodyid[j] == self._wrist_body]
        self._hand_free_qadr = int(m.jnt_qposadr[hand_free[0]]) if hand_free else -1
        # actuator k drives hinge k (rig_model writes them in the same order)
        act_joint = m.actuator_trnid[:, 0]
        if not np.array_equal(m.jnt_qposadr[act_joint], self._hinge_qadr):
            raise SimulationBuildError("finger actuators are not in hinge order")
        # geom -> category
        cat = np.full(m.ngeom, -1, dtype=np.int64)
        root = m.body_rootid[m.geom_bodyid]
        cat[root == m.body_rootid[self._wrist_body]] = _HAND
        cat[m.geom_bodyid == self._obj_body] = _OBJECT
        for k, b in enumerate(self._other_bodies):
            cat[m.geom_bodyid == b] = _OTHER0 + k
        for geom_name, kind in ((names.support, _SUPPORT), (names.floor, _FLOOR)):
            if geom_name is not None:  # absent in a scene without support
                cat[name2id(mujoco.mjtObj.mjOBJ_GEOM, geom_name)] = kind
        self._geom_cat = cat
        self._ncat = _OTHER0 + len(self.other_ids)
        # (ngeom * ngeom,) category-pair code of a contact, 1 + min * ncat + max, 0 where either geom
        # has no category (bincount's bin 0), flat at g1 * ngeom + g2: one gather per contact read
        # instead of a minimum, a maximum and a product
        lo, hi = np.minimum.outer(cat, cat), np.maximum.outer(cat, cat)
        self._pair_code = np.where(lo >= 0, 1 + lo * self._ncat + hi, 0).astype(np.int32).ravel()
        self._geom_stride = np.array([m.ngeom, 1], dtype=np.int32)  # (g1, g2) @ stride: the flat pair index
        # state(): the object, the wrist and the others read with one gather per array
        self._state_bodies = np.concatenate([[self._obj_body, self._wrist_body], self._other_bodies]).astype(np.int64)
        self._state_free_bodies = np.delete(self._state_bodies, 1)  # the free bodies, rows of _state_vel
        self._state_vel = np.concatenate([[self._obj_dof], self._other_dof]).astype(np.int64)[:, None] + np.arange(6)
        self.elliptic = is_elliptic(m)
        self._bad_warnings = [mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
                              mujoco.mjtWarning.mjWARN_BADQVEL]
        self._bad_warning_idx_list = [int(w) for w in self._bad_warnings]
        self._steps = 0
        self._force = np.zeros(6)
        # frame 0: hand at its first pose, servos holding it
        d = self.data
        d.qpos[self._hinge_qadr] = ps.fingers0
        d.ctrl[:] = ps.fingers0
        d.mocap_pos[self._mocap] = ps.wrist_pos0
        d.mocap_quat[self._mocap] = ps.wrist_quat0
        mujoco.mj_forward(m, d)
        # live views into MjData (its buffers never move): an attribute read of MjData builds a new
        # array object each time, a cost the readers below pay several times a control period
        self._xpos, self._xquat, self._xmat = d.xpos, d.xquat, d.xmat
        self._qpos, self._qvel, self._warning_number = d.qpos, d.qvel, d.warning.number

    @classmethod
    def build(cls, scene: Scene, sequence: HOISequence, conditions: TrialConditions, config: SimConfig) -> MujocoBackend:
        return cls(physics_scene(scene, sequence, conditions, config), config)

    @property
    def time(self) -> float:
        # counted here: MuJoCo resets data.time when it resets a diverged simulation
        return self._steps * self.config.timestep

    @property
    def object_mass_kg(self) -> float:
        """The interaction object's simulated mass (the grip's force target scales with it)."""
        return float(self.model.body_mass[self._obj_body])

    # ---- handles for the judge's own MuJoCo-side readers (grip, grasp tests, environment) ----
    @property
    def wrist_body(self) -> int:
        """Body id of the hand's root (the wrist, on its free joint)."""
        return self._wrist_body

    @property
    def object_body(self) -> int:
        """Body id of the interaction object."""
        return self._obj_body

    @property
    def mocap_index(self) -> int:
        """Index into ``data.mocap_pos`` / ``mocap_quat`` of the wrist's target."""
        return self._mocap

    @property
    def hand_free_qpos_adr(self) -> int:
        """qpos address of the hand's free joint (position, then quaternion), -1 if it has none."""
        return self._hand_free_qadr

    @property
    def hinge_qpos_adr(self) -> np.ndarray:
        """(J,) qpos address of every finger hinge, in ``hinge_names`` order (a copy)."""
        return self._hinge_qadr.copy()

    def object_geoms(self) -> np.ndarray:
        """(ngeom,) bool: the interaction object's geoms."""
        return self._geom_cat == _OBJECT

    def support_geoms(self) -> np.ndarray:
        """(ngeom,) bool: the support's geoms (none in a scene without support)."""
        return self._geom_cat == _SUPPORT

    def step(self, targets: StepTargets) -> int:
        return self.step_rows(targets.wrist_pos, targets.wrist_quat, targets.fingers)

    def step_rows(self, wp: np.ndarray, wq: np.ndarray, fg: np.ndarray) -> int:
        """:meth:`step` with the targets' arrays, wrist_pos (n, 3), wrist_quat (n, 4), fingers (n, J)
        (the environment steps a period's rows in chunks, without a StepTargets per chunk)."""
        m, d, mj_step = self.model, self.data, self._mj.mj_step
        mp, mq, ctrl, k = d.mocap_pos, d.mocap_quat, d.ctrl, self._mocap
        for i in range(len(wp)):
            mp[k] = wp[i]
            mq[k] = wq[i]
            ctrl[:] = fg[i]
            mj_step(m, d)
        self._steps += len(wp)
        return len(wp)

    def state(self) -> SimState:
        rows = self._state_bodies  # the object, the wrist, the others
        # take: fancy indexing's copies at a third of its cost (a read every record and control
        # period); the fields are views of these copies
        pos, quat = self._xpos.take(rows, 0), self._xquat.take(rows, 0)
        vel = self._qvel.take(self._state_vel)  # (1 + K, 6) free-joint velocities of the object and the others
        # free-joint angular velocity is in the body frame; one stacked matmul, the values of a
        # matmul per body (numpy's stacked loop; einsum's sums differ in the last bit)
        ang = np.matmul(self._xmat.take(self._state_free_bodies, 0).reshape(-1, 3, 3), vel[:, 3:6, None])[..., 0]
        # positional: SimState's field order (time, object pos / quat / linvel / angvel, wrist pos /
        # quat, finger qpos, other pos / quat / linvel / angvel); keywords cost twice as much
        return SimState(self._steps * self.config.timestep, pos[0], quat[0], vel[0, :3], ang[0], pos[1], quat[1],
                        self._qpos.take(self._hinge_qadr), pos[2:], quat[2:], vel[1:, :3], ang[1:])

    def contacts(self) -> ContactSummary:
        d = self.data
        n = d.ncon
        k = len(self.other_ids)
        if n == 0:
            z = np.zeros(k, dtype=np.int64)
            return ContactSummary(0, 0.0, 0, 0, z, z.copy())
        con = d.contact
        code = self._pair_code.take(con.geom.dot(self._geom_stride))  # (n,) the pairs' category codes
        nc = self._ncat
        counts = np.bincount(code, minlength=nc * nc + 1)[1:].reshape(nc, nc)  # bin 0: uncategorised pairs
        force = 0.0
        if counts.item(_HAND, _OBJECT):  # the hand touches the object: sum its contacts' normal forces
            hand_obj = (code == 1 + _HAND * nc + _OBJECT).nonzero()[0]
            for f in normal_forces(self.model, d, hand_obj, self._force, self.elliptic, con).tolist():
                force += f  # in contact order, as a loop over mj_contactForce sums
        # positional, in ContactSummary's field order (hand_object, hand_object_force, object_support,
        # hand_support, hand_other, object_other): keywords cost twice as much
        return ContactSummary(counts.item(_HAND, _OBJECT), force, counts.item(_OBJECT, _SUPPORT),
                              counts.item(_HAND, _SUPPORT), counts[_HAND, _OTHER0:_OTHER0 + k].copy(),
                              counts[_OBJECT, _OTHER0:_OTHER0 + k].copy())

    def check_divergence(self) -> str | None:
        d, qpos, qvel = self.data, self._qpos, self._qvel
        counts = self._warning_number.tolist()  # (mjNWARNING,) counts
        if any([counts[w] for w in self._bad_warning_idx_list]):
            for w in self._bad_warnings:
                if d.warning[w].number > 0:
                    return f"MuJoCo warning {self._mj.mjtWarning(w).name} (dof {d.warning[w].lastinfo}) at t = {self.time:.3f} s"
        # a sum of squares is finite iff every term is (an overflow needs |q| ~ 1e154, far past
        # max_speed, and only takes the exact slow path)
        if not math.isfinite(qpos.dot(qpos) + qvel.dot(qvel)):
            if not (np.all(np.isfinite(qpos)) and np.all(np.isfinite(qvel))):
                return f"non-finite state at t = {self.time:.3f} s"
        qv = qvel.take(self._free_vel).reshape(-1, 2, 3)  # (free bodies, linear / angular, 3)
        if not len(qv):
            return None
        # the fastest body's speed is the square root of the largest squared speed (sqrt is
        # monotonic and correctly rounded, math's as numpy's): one root per check, not one per body
        lin2, ang2 = np.maximum.reduce(np.add.reduce(qv * qv, axis=2), axis=0).tolist()
        if math.sqrt(lin2) <= self.config.max_speed and math.sqrt(ang2) <= self.config.max_angular_speed:
            return None
        speeds = np.sqrt(np.einsum("bkj,bkj->bk", qv, qv))
        for v, w in speeds:
            if v > self.config.max_speed:
                return f"a free body moves at {v:.3g} m/s (> max_speed {self.config.max_speed} m/s) at t = {self.time:.3f} s"
            if w > self.config.max_angular_speed:
                return (f"a free body spins at {w:.3g} rad/s (> max_angular_speed {self.config.max_angular_speed} rad/s) "
                        f"at t = {self.time:.3f} s")
        return None

    def close(self) -> None:
        self.model = None  # type: ignore[assignment]
        self.data = None  # type: ignore[assignment]
        self._xpos = self._xquat = self._xmat = self._qpos = self._qvel = self._warning_number = None
