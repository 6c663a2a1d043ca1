"""The judge's grip controller: how the rig's finger servos turn a kinematic grasp into a grip.

A kinematic grasp pose (a method's output or a person's captured hand) encodes no squeeze force,
and real labels are off by millimetres: some fingers hover a few mm off the surface, others
start inside the object. Every physics test of the judge (the replay of the protocol, the hold
test, lift-and-shake and the tabletop pick-up of :mod:`photohoi_bench.sim.grasp_tests`, the data
engine's validation through them) drives the finger servos through this one controller, so that
every method and every human grasp is gripped alike. Its settings are fields of
:class:`~photohoi_bench.sim.contract.SimConfig` (``grip_*``); changing the controller or its
defaults bumps :data:`JUDGE_VERSION`, which is recorded with every replay and report.

Modes (``SimConfig.grip_mode``):

- ``"bias"`` (judge-v1): every ``_bend`` hinge target is raised by a fixed ``grip_bias``
  (0.12 rad) while the grip is engaged, open loop (like DexGraspNet's validator, which moves
  its joint targets past the contact along the contact normals; Wang et al., ICRA 2023,
  ``isaac_validator``).
- ``"contact"`` (judge-v2, the default): close until contact, under human torque caps. Each
  finger chain (index, middle, ring, pinky, thumb) carries one scalar ``extra`` (rad) along its
  closing direction (its flexion hinges; with ``grip_thumb_opposition``, on by default, the
  thumb's twist/spread hinges too, weighted by how much each moves the thumb tip towards the
  finger tips' centroid). When the grip engages every chain starts at ``grip_contact_floor``
  (0.12 rad, judge-v1's bias: no chain squeezes less than under judge-v1). Every
  ``grip_tick_steps`` physics steps the chain's summed normal contact force on the object is
  read: below ``grip_force_n + grip_load_share x m g`` (m the object's mass: people scale grip
  force with the load they feel, Johansson & Westling 1984) the chain keeps closing at
  ``grip_rate`` rad/s; with ``grip_release_ratio`` > 0, above that many times the target force
  it opens at the same rate (force regulation; 0 = never opens, the default). ``extra`` stays in [``-grip_max_open``, ``grip_max_extra``]: the bound on the
  closing is what keeps a loose or an offset grasp from being closed onto the object by the
  judge (a finger at most ~0.35 rad past its pose, about 1-2 cm of fingertip travel), the
  opening lets a finger posed inside the object back off towards its surface. The servos keep
  their human torque caps (``hand.export``: MCP 1.5, PIP 0.8, DIP 0.4 N m ...), so no chain
  squeezes harder than a hand can.
- What the loop does in practice (measured in session 11, ``docs/judge.md``): ``extra`` is
  integrated from the first engaged step, while the engagement ramp (``grip_ramp_time``, 0.2 s)
  still scales what reaches the servos. The applied closing ``weight x extra`` stays small, the
  chains read little force, and at 2 rad/s most chains reach ``grip_max_extra`` before the ramp
  ends: the default is a squeeze to the bound, not a regulated force. ``grip_close_in_ramp=False``
  holds every chain at the floor until the ramp is complete, then regulates. On the same draws
  that literal loop held 10 of 20 human grasps (default 14) and carried 10 of 20 good controls
  (default 9), so the judge keeps the default; the switch exists to reproduce the comparison.
- Back-out of initial penetration (``grip_backout``, the static tests only, where the hand is
  spawned at the grasp pose rather than closing onto the object): before the first physics
  step, every finger chain whose capsules start more than ``grip_backout_tol_m`` inside the
  object is opened (its flexion scaled down by bisection) to the least flexion that removes the
  penetration, and the whole hand is moved out of the object along the deepest palm contact's
  normal by at most ``grip_palm_backout_max_m``. Without it MuJoCo resolves a mm-deep overlap in
  one step and throws the object (D-Grasp, Christen et al. CVPR 2022, and ManipTrans, Li et al.
  CVPR 2025, likewise start their controllers from a pose corrected to the surface).

The closed loop reads the engine's contacts per finger chain: MuJoCo's per-geom contacts, or
PyBullet's contact points per link (the thumb's opposition weights there come from the rig's
own kinematics, equal to MuJoCo's Jacobian weights to 1e-6). It runs on the backends in
``SimConfig.grip_contact_backends``, by default MuJoCo only: on PyBullet the same closed loop
carried 7 of 166 broken controls (loose, one-sided and 2 cm-off pinches of thin objects) that
the bias grip rejects, so PyBullet keeps the ``"bias"`` grip (logged once per replay).

- Quasi-static settling (``grip_settle_damping``, static tests, off by default): the object's
  free joint is damped while the grip engages.

The default was chosen on the human grasps of ``../shared/data/human-grasps`` (one grasp per
object, 20 grasps; ``python -m photohoi_bench.metrics.human_calibration --per-object 1 --grips
...``): share that hold AND pass the tabletop pick-up, bias 15 %, contact 20 %, contact + thumb
opposition 25 %, contact + palm back-out 15 %, contact + floor 20 %, contact + floor + thumb
opposition 30 % (the default; its lift-and-shake share is the lowest, 35 % against bias's 60 %).
The differences are one or two grasps of 20: no variant changes the picture, which is set by
the fitted hands' overlap with the objects (``reports/calibration/human-grasps-*.md``,
``docs/judge.md``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

logger = logging.getLogger(__name__)

__all__ = ["CHAINS", "GRIP_MODES", "JUDGE_VERSION", "PALM", "GripController", "MjHand", "backout_penetration",
           "chain_of_name", "contact_chains", "hand_object_pair_chains", "make_grip", "mj_hand", "open_loop_bias",
           "touching_chains"]

#: version of the judge (grip controller + its settings, the physics model, the success conditions);
#: recorded in every replay, store and report. judge-v2.1 = judge-v2's grip with the bodies' hulls in one
#: canonical order on MuJoCo too (``sim.scene_model.ordered_hulls``; before, CoACD's output order reached
#: the model); judge-v2.2 = judge-v2.1's physics, with SCR's ``placement_supported`` counting the goal
#: object's contacts too (``metrics.task``; before, an object resting on a goal plate or in a goal bowl
#: failed it)
JUDGE_VERSION = "judge-v2.2"
#: the judge's version label for results stored before versions were recorded
JUDGE_UNRECORDED = "unrecorded (before judge-v2)"
GRIP_MODES = ("bias", "contact")
#: backends the closed-loop grip can read contacts from (``SimConfig.grip_contact_backends`` picks
#: where it runs; elsewhere the bias grip)
CONTACT_GRIP_BACKENDS = ("mujoco", "pybullet")
CHAINS = ("index", "middle", "ring", "pinky", "thumb")
BEND_SUFFIX = "_bend"
#: bisection steps of the finger back-out (2^-8 of the flexion: < 0.01 rad)
BACKOUT_BISECTIONS = 8
#: palm back-out: translations tried (each along the deepest palm contact's normal)
PALM_BACKOUT_STEPS = 6


def chain_of_name(name: str) -> int:
    """Index in :data:`CHAINS` of a hinge / body / geom name of the rig, or -1 (palm, wrist)."""
    # the rig's names carry the finger's word after a prefix ("hand/index1_bend", "hand_right_thumb2")
    for k, c in enumerate(CHAINS):
        if c in name:
            return k
    return -1


def open_loop_bias(hinge_names, bias: float) -> np.ndarray:
    """(J,) the judge-v1 grip: ``bias`` on every ``_bend`` hinge, 0 elsewhere."""
    return bias * np.array([n.endswith(BEND_SUFFIX) for n in hinge_names], dtype=np.float64)


@dataclass
class MjHand:
    """Indices of the rig in a compiled MuJoCo model (:func:`mj_hand`; built once per controller,
    grasp test or environment)."""

    hinge_qadr: np.ndarray  # (J,)
    hinge_dof: np.ndarray  # (J,)
    hinge_chain: np.ndarray  # (J,) chain index, -1 none
    geom_chain: np.ndarray  # (ngeom,) chain index of a hand geom, 5 = palm, -1 not the hand
    object_geoms: np.ndarray  # (ngeom,) bool
    free_qadr: int  # the hand's free joint qpos address (-1 if none)
    tip_bodies: np.ndarray  # (5,) distal body of each chain
    pair_chain: np.ndarray  # (ngeom, ngeom) hand_object_pair_chains
    elliptic: bool  # the model's friction cones (normal_forces)

    def __post_init__(self) -> None:
        # contact_chains' gather: pair_chain flat, indexed by (g1, g2) @ geom_stride = g1 * ngeom + g2
        self.pair_flat = self.pair_chain.ravel()
        self.geom_stride = np.array([len(self.pair_chain), 1], dtype=np.int32)


PALM = len(CHAINS)


def hand_object_pair_chains(geom_chain: np.ndarray, object_geoms: np.ndarray) -> np.ndarray:
    """(ngeom, ngeom) int8: for a contact between geoms (g1, g2), the chain of its hand side when
    one is a hand geom (``geom_chain`` (ngeom,) >= 0) and the other the object's (``object_geoms``
    (ngeom,) bool), else -1; an object geom is never the hand's. One gather per contact read
    classifies every contact at once."""
    hand = (geom_chain >= 0) & ~object_geoms
    out = np.full((len(geom_chain), len(geom_chain)), -1, dtype=np.int8)
    hand_first = hand[:, None] & object_geoms[None, :]
    out[hand_first] = np.broadcast_to(geom_chain[:, None], out.shape)[hand_first]
    object_first = object_geoms[:, None] & hand[None, :]
    out[object_first] = np.broadcast_to(geom_chain[None, :], out.shape)[object_first]
    return out


def mj_hand(sim) -> MjHand:
    import mujoco

    m = sim.model
    hinges = sim.hinge_names
    jnt = mujoco.mjtObj.mjOBJ_JOINT
    jid = [mujoco.mj_name2id(m, jnt, h) for h in hinges]
    wrist = sim.wrist_body
    root = m.body_rootid[m.geom_bodyid]
    hand_root = m.body_rootid[wrist]
    gchain = np.full(m.ngeom, -1, dtype=np.int64)
    for g in range(m.ngeom):
        if root[g] != hand_root or m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0:
            continue
        b = m.geom_bodyid[g]
        c = chain_of_name(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or "")
        gchain[g] = PALM if c < 0 else c
    obj = sim.object_geoms()
    free = sim.hand_free_qpos_adr
    tips = []
    for c in CHAINS:
        ids = [b for b in range(m.nbody) if chain_of_name(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or "")
               == CHAINS.index(c)]
        tips.append(max(ids) if ids else wrist)  # deepest body of the chain (bodies are in tree order)
    return MjHand(np.array([m.jnt_qposadr[j] for j in jid]), np.array([m.jnt_dofadr[j] for j in jid]),
                   np.array([chain_of_name(h) for h in hinges]), gchain, obj, free, np.array(tips),
                   hand_object_pair_chains(gchain, obj), sim.elliptic)


def contact_chains(d, hand: MjHand, contact=None) -> np.ndarray:
    """(ncon,) per contact now, the chain of its hand side when it is a hand-object contact, else
    -1 (one ``take`` from the flat ``hand.pair_chain``: fancy indexing by the two columns costs
    several times as much, on a read the grip makes every tick). ``contact``: ``d.contact``,
    when the caller has read it already."""
    return hand.pair_flat.take((d.contact if contact is None else contact).geom.dot(hand.geom_stride))


def touching_chains(d, hand: MjHand) -> np.ndarray:
    """(6,) bool: which chains (five fingers, then the palm) touch the object now."""
    out = np.zeros(PALM + 1, bool)
    if d.ncon:
        chain = contact_chains(d, hand)
        out[chain[chain >= 0]] = True
    return out


def _chain_contacts(m, d, hand: MjHand, force: bool, buf: np.ndarray, depths: bool = True):
    """Per chain (6: five fingers + palm): summed normal force (N) if ``force``, and, if
    ``depths`` (else None, None), the deepest penetration (m, >= 0) of hand-object contacts now with the direction
    that moves that chain out of the object (6, 3) (zeros otherwise). Read from the contact
    arrays at once: a Python loop over ``d.contact[i]`` cost more than the physics step."""
    con = d.contact
    pair = contact_chains(d, hand, con)  # (ncon,)
    hits = (pair >= 0).nonzero()[0]
    if len(hits) and force:  # bincount adds in contact order, as an unbuffered np.add.at onto zeros does
        from photohoi_bench.sim.mujoco_backend import normal_forces

        f = np.bincount(pair[hits], weights=normal_forces(m, d, hits, buf, hand.elliptic, con), minlength=PALM + 1)
    else:
        f = np.zeros(PALM + 1)
    if not depths:  # the grip's read every tick: forces alone
        return f, None, None
    depth = np.zeros(PALM + 1)
    normal = np.zeros((PALM + 1, 3))
    if len(hits) == 0:
        return f, depth, normal
    chain = pair[hits].astype(np.int64)  # the hand side's chain
    first = hand.object_geoms[d.contact.geom[hits, 0]]  # normal from geom1 (object) to geom2 (hand)
    pen = -d.contact.dist[hits]
    for c in np.unique(chain).tolist():
        mine = np.flatnonzero(chain == c)
        j = mine[np.argmax(pen[mine])]  # the first of the deepest, as a strict > loop keeps
        if pen[j] > 0.0:
            depth[c] = pen[j]
            normal[c] = (1.0 if first[j] else -1.0) * d.contact.frame[hits[j], :3]
    return f, depth, normal


def _closing_directions(m, d, hand: MjHand, hinge_names, thumb_opposition: bool) -> np.ndarray:
    """(5, J) closing direction of every chain: +1 on its flexion hinges; the thumb's other
    hinges weighted by how much they move its tip towards the finger tips' centroid."""
    import mujoco

    dirs = np.zeros((len(CHAINS), len(hinge_names)))
    bend = np.array([n.endswith(BEND_SUFFIX) for n in hinge_names])
    for c in range(len(CHAINS)):
        dirs[c, (hand.hinge_chain == c) & bend] = 1.0
    if thumb_opposition:
        t = CHAINS.index("thumb")
        tip = hand.tip_bodies[t]
        centroid = np.mean([d.xpos[b] for b in hand.tip_bodies[:t]], axis=0)
        u = centroid - d.xpos[tip]
        if np.linalg.norm(u) > 1e-6:
            jacp = np.zeros((3, m.nv))
            mujoco.mj_jacBody(m, d, jacp, None, tip)
            k = np.flatnonzero(hand.hinge_chain == t)
            g = jacp[:, hand.hinge_dof[k]].T @ (u / np.linalg.norm(u))  # (n_thumb,) tip speed towards it
            if np.abs(g).max() > 1e-9:
                g = g / np.abs(g).max()
                # flexion hinges keep closing at full weight; the others follow the gradient
                dirs[t, k] = np.where(bend[k], 1.0, g)
    return dirs


def backout_penetration(sim, config, fingers: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
    """Kinematic back-out of initial penetration (module docstring) of a MuJoCo backend whose hand
    sits at its build pose with hinge angles ``fingers`` (J,). Moves the hand in ``sim.data``
    (hinge qpos opened to the surface, the whole hand and its mocap target shifted out) and
    returns (the opened hinge angles (J,), the wrist shift (3,) m, a summary dict: per-chain
    penetration before/after in m). The servo targets are the caller's: the judge keeps the
    posed angles, so a finger that started inside squeezes from the surface."""
    import mujoco

    m, d = sim.model, sim.data
    hand = mj_hand(sim)
    buf = np.zeros(6)
    bend = np.array([n.endswith(BEND_SUFFIX) for n in sim.hinge_names])
    q = np.asarray(fingers, dtype=np.float64).copy()
    lo, hi = m.jnt_range[[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, h) for h in sim.hinge_names]].T

    def probe(qq: np.ndarray):
        d.qpos[hand.hinge_qadr] = qq
        mujoco.mj_forward(m, d)
        return _chain_contacts(m, d, hand, False, buf)

    _, depth0, _ = probe(q)
    tol = config.grip_backout_tol_m
    for c in range(len(CHAINS) if config.grip_backout_fingers else 0):
        if depth0[c] <= tol:
            continue
        sel = (hand.hinge_chain == c) & bend
        base = q.copy()
        good, bad = 0.0, 1.0  # flexion fraction kept: 0 = straight (assumed free), 1 = as posed
        best = None
        for _ in range(BACKOUT_BISECTIONS):
            mid = 0.5 * (good + bad)
            trial = base.copy()
            trial[sel] = np.clip(base[sel] * mid, lo[sel], hi[sel])
            _, dep, _ = probe(trial)
            if dep[c] <= tol:
                good, best = mid, trial
            else:
                bad = mid
        if best is None:  # straight still penetrates (the palm is in the object): keep the least-deep
            trial = base.copy()
            trial[sel] = np.clip(0.0, lo[sel], hi[sel])
            _, dep, _ = probe(trial)
            best = trial if dep[c] < depth0[c] else base
        q = best
    shift = np.zeros(3)
    if config.grip_palm_backout_max_m > 0 and hand.free_qadr >= 0:
        for _ in range(PALM_BACKOUT_STEPS):
            _, dep, nrm = probe(q)
            k = int(np.argmax(dep))
            room = config.grip_palm_backout_max_m - np.linalg.norm(shift)
            if dep[k] <= tol or room <= 0:
                break
            step = nrm[k] * min(dep[k], room)
            shift += step
            d.qpos[hand.free_qadr:hand.free_qadr + 3] += step
            d.mocap_pos[sim.mocap_index] += step
    _, depth1, _ = probe(q)
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    return q, shift, {"penetration_before_m": depth0.tolist(), "penetration_after_m": depth1.tolist()}


class _MujocoContacts:
    """The grip's two reads on a MuJoCo backend: per-geom contacts and the thumb's body Jacobian."""

    def __init__(self, sim) -> None:
        self.m, self.d = sim.model, sim.data
        self.hand = mj_hand(sim)
        self.hinge_names = tuple(sim.hinge_names)
        self.lo = self.m.actuator_ctrlrange[:, 0].copy()
        self.hi = self.m.actuator_ctrlrange[:, 1].copy()
        self._buf = np.zeros(6)

    def chain_forces(self) -> np.ndarray:
        return _chain_contacts(self.m, self.d, self.hand, True, self._buf, depths=False)[0]

    def closing_directions(self, thumb_opposition: bool) -> np.ndarray:
        return _closing_directions(self.m, self.d, self.hand, self.hinge_names, thumb_opposition)


class _PybulletContacts:
    """The grip's two reads on a PyBullet backend: the contact points of the hand's links with
    the object (link -> chain by name, as MuJoCo's bodies), and the thumb's opposition weights
    from the rig's own kinematics at the simulated hinge angles (PyBullet's floating-base
    Jacobian is in the base's inertial frame; the weights are frame-free dot products)."""

    def __init__(self, sim) -> None:
        self.p, self.cid = sim.bullet, sim.client_id
        self.hand_uid, self.obj_uid = sim.hand_uid, sim.object_uid
        self.joints = list(sim.joint_indices)
        self.hinge_names = tuple(sim.hinge_names)
        self.rig = sim.physics_scene.rig
        n = self.p.getNumJoints(self.hand_uid, physicsClientId=self.cid)
        chain = np.full(n + 1, PALM, dtype=np.int64)  # entry link + 1; the base (-1) is the palm
        for j in range(n):
            c = chain_of_name(self.p.getJointInfo(self.hand_uid, j, physicsClientId=self.cid)[12].decode())
            chain[j + 1] = PALM if c < 0 else c
        self.link_chain = chain
        info = [self.p.getJointInfo(self.hand_uid, j, physicsClientId=self.cid) for j in self.joints]
        self.lo = np.array([i[8] for i in info], dtype=np.float64)
        self.hi = np.array([i[9] for i in info], dtype=np.float64)

    def chain_forces(self) -> np.ndarray:
        f = np.zeros(PALM + 1)
        for pt in self.p.getContactPoints(bodyA=self.hand_uid, bodyB=self.obj_uid, physicsClientId=self.cid):
            f[self.link_chain[pt[3] + 1]] += pt[9]  # linkIndexA, normalForce
        return f

    def closing_directions(self, thumb_opposition: bool) -> np.ndarray:
        q = np.array([s[0] for s in self.p.getJointStates(self.hand_uid, self.joints, physicsClientId=self.cid)])
        return fk_closing_directions(self.rig, self.hinge_names, q, thumb_opposition)


def fk_closing_directions(rig, hinge_names, q: np.ndarray, thumb_opposition: bool, eps: float = 1e-6) -> np.ndarray:
    """(5, J) closing directions (as :func:`_closing_directions`) from the rig's kinematics at
    hinge angles q (J,): the thumb's non-flexion hinges weighted by how fast each moves the
    thumb's distal joint towards the finger distal joints' centroid (central differences)."""
    from photohoi_bench.hand.constants import FINGER_JOINTS
    from photohoi_bench.hand.export import qpos_to_euler
    from photohoi_bench.hand.kinematics import forward_kinematics
    from photohoi_bench.hand.params import euler_to_local_rotations

    dirs = np.zeros((len(CHAINS), len(hinge_names)))
    bend = np.array([n.endswith(BEND_SUFFIX) for n in hinge_names])
    chain = np.array([chain_of_name(n) for n in hinge_names])
    for c in range(len(CHAINS)):
        dirs[c, (chain == c) & bend] = 1.0
    if not thumb_opposition:
        return dirs
    t = CHAINS.index("thumb")
    k = np.flatnonzero(chain == t)
    batch = np.repeat(q[None], 1 + 2 * len(k), 0)  # q, then q +- eps on each thumb hinge
    batch[1 + 2 * np.arange(len(k)), k] += eps
    batch[2 + 2 * np.arange(len(k)), k] -= eps
    local = euler_to_local_rotations(rig, qpos_to_euler(rig, batch))
    rots = np.concatenate([np.broadcast_to(np.eye(3), (len(batch), 1, 3, 3)), local], 1)
    _, pos = forward_kinematics(rots, rig.joints)
    tip = pos[:, FINGER_JOINTS["thumb"][-1]]
    centroid = np.mean([pos[0, FINGER_JOINTS[c][-1]] for c in CHAINS[:t]], axis=0)
    u = centroid - tip[0]
    if np.linalg.norm(u) <= 1e-6:
        return dirs
    g = ((tip[1::2] - tip[2::2]) / (2 * eps)) @ (u / np.linalg.norm(u))
    if np.abs(g).max() > 1e-9:
        g = g / np.abs(g).max()
        dirs[t, k] = np.where(bend[k], 1.0, g)
    return dirs


class GripController:
    """Closed-loop ``"contact"`` grip of one simulation (module docstring), on MuJoCo (per-geom
    contacts) or PyBullet (per-link contact points).

    Call :meth:`chunk` before every run of at most ``grip_tick_steps`` physics steps with their
    posed hinge targets (n, J) and the grip's engagement (n,) in [0, 1] (0 outside the grasp
    phases, ramps at their ends); it reads the contacts once, updates every chain, and returns
    the servo targets (n, J) of those steps.
    """

    _closing_of: tuple | None = None  # (extra as a list, dirs, extra @ dirs) of the last chunk

    def __init__(self, sim, config, object_mass_kg: float) -> None:
        self.reader = _MujocoContacts(sim) if getattr(sim, "name", "") == "mujoco" else _PybulletContacts(sim)
        self.config = config
        self.hinge_names = tuple(sim.hinge_names)
        self.force_target = config.grip_force_n + config.grip_load_share * object_mass_kg * config.gravity
        self.extra = np.zeros(len(CHAINS))
        self.dirs: np.ndarray | None = None
        self.lo, self.hi = self.reader.lo, self.reader.hi
        self.last_force = np.zeros(len(CHAINS))

    def state(self) -> tuple:
        return self.extra.copy(), None if self.dirs is None else self.dirs.copy()

    def restore(self, state: tuple) -> None:
        self.extra, dirs = state[0].copy(), state[1]
        self.dirs = None if dirs is None else dirs.copy()

    def _closing(self) -> np.ndarray:
        """(J,) ``extra @ dirs``, the hinge offsets of the chains' closing, computed again only when
        either changed (a chain inside its force band or at a limit keeps its extra, tick after tick)."""
        extra = self.extra.tolist()
        if self._closing_of is None or self._closing_of[1] is not self.dirs or self._closing_of[0] != extra:
            self._closing_of = (extra, self.dirs, self.extra @ self.dirs)
        return self._closing_of[2]

    def chunk(self, posed: np.ndarray, weight: np.ndarray) -> np.ndarray:
        c = self.config
        if weight[0] <= 0.0 and weight[-1] <= 0.0:
            self.extra[:] = 0.0
            self.dirs = None
            return posed
        if self.dirs is None:  # directions fixed when the grip engages; every chain starts at the floor
            self.dirs = self.reader.closing_directions(c.grip_thumb_opposition)
            self.extra[:] = c.grip_contact_floor
        f = self.reader.chain_forces()[:len(CHAINS)]
        self.last_force = f
        if c.grip_close_in_ramp or weight[0] >= 1.0:
            dq = c.grip_rate * c.timestep * len(weight)
            target, ratio = self.force_target, c.grip_release_ratio
            release, lo, hi = ratio * target, -c.grip_max_open, c.grip_max_extra
            # each chain closes below the target force, opens above the release force, within its
            # limits: the values of the (5,) array expression, in Python floats (a call every grip
            # tick; five numpy calls on five numbers cost more than the physics between ticks)
            self.extra = np.array([min(max(e + (dq if fc < target else 0.0) - (dq if ratio > 0 and fc > release else 0.0),
                                           lo), hi) for e, fc in zip(self.extra.tolist(), f.tolist())])
        out = np.multiply.outer(weight, self._closing())
        out += posed
        np.maximum(out, self.lo, out=out)  # np.clip's values, in place, without its dispatch cost
        return np.minimum(out, self.hi, out=out)


class _BiasGrip:
    """The open-loop judge-v1 grip (also the fallback of backends without contact access)."""

    def __init__(self, hinge_names, config) -> None:
        self.bias = open_loop_bias(hinge_names, config.grip_bias)
        self.last_force = np.zeros(len(CHAINS))

    def state(self) -> tuple:
        return ()

    def restore(self, state: tuple) -> None:
        pass

    def chunk(self, posed: np.ndarray, weight: np.ndarray) -> np.ndarray:
        return posed + weight[:, None] * self.bias[None, :]


def make_grip(sim, config, object_mass_kg: float):
    """The grip controller of ``config.grip_mode`` for a built backend (closed loop on the backends
    of ``config.grip_contact_backends``, the ``"bias"`` grip elsewhere)."""
    if config.grip_mode not in GRIP_MODES:
        raise ValueError(f"SimConfig.grip_mode: expected one of {GRIP_MODES}, got {config.grip_mode!r}")
    unknown = set(config.grip_contact_backends) - set(CONTACT_GRIP_BACKENDS)
    if unknown:
        raise ValueError(f"SimConfig.grip_contact_backends: {sorted(unknown)} not among {CONTACT_GRIP_BACKENDS}")
    if config.grip_mode == "contact":
        if getattr(sim, "name", "") in config.grip_contact_backends:
            return GripController(sim, config, object_mass_kg)
        logger.info("backend %s: the closed-loop grip is off here (SimConfig.grip_contact_backends); "
                    "using the open-loop 'bias' grip", getattr(sim, "name", "?"))
    return _BiasGrip(sim.hinge_names, config)
