"""The MuJoCo models of the replay, composed with ``dm_control.mjcf``.

- :func:`object_model`: a scene object as an attachable model: its CoACD convex hulls as mesh
  assets (``hull<i>``, inline vertices and faces, ``inertia="convex"``) and a geom per hull.
  :func:`attach_object` puts it on a free joint (``<id>/free``) with the mass, centre of mass
  and full inertia of its solid mesh on the attachment frame, which is therefore the object's
  body (named ``"<instance id>/"``).
- the rig: :func:`photohoi_bench.hand.export.rig_model` (capsules, hinges, servos, torque caps,
  skin mesh assets), attached on a free joint; its wrist body is the frame ``"hand/"``.
- :func:`scene_model`: the replay scene of a :class:`~photohoi_bench.sim.scene_model.PhysicsScene`
  assembled by attachment: floor and support (when there is one), the interaction object, the
  other objects, the mocap wrist target (``wrist_target``) with its soft weld to the wrist,
  the hand. Every geom carries the trial's friction and the servos carry the configured gain and
  force scales, so the exported XML is the simulated scene itself.

Attachment prefixes names with the model's name and a slash: hinge ``hand/index1_bend``,
servo ``hand/index1_bend_servo``, capsule ``hand/index1_col``, object body ``mug-1/``, its hulls
``mug-1/hull0``. :class:`SceneNames` lists the names the backend and the environment look up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from photohoi_bench.core.errors import PhotoHOIError
from photohoi_bench.hand.export import RIG_MODEL_NAME, attach_rig, hinge_names, rig_model
from photohoi_bench.sim.scene_model import BodySpec, PhysicsScene, ordered_hulls

SCENE_MODEL_NAME = "photohoi_replay"
MOCAP_BODY = "wrist_target"
WELD_NAME = "wrist_weld"
FLOOR_GEOM = "floor"
SUPPORT_GEOM = "support"
OBJECT_RGBA = (0.3, 0.5, 0.8, 1.0)
OBJECT_CONDIM = 4  # sliding + torsional friction
# weight of the rig's solref/solimp against the other geom's in a contact (MuJoCo's solmix): with
# SimConfig.finger_solref/solimp set, a finger's pad law governs its contacts, not an average
HAND_SOLMIX = 1000.0
FLOOR_SIZE = (0.0, 0.0, 1.0)  # an infinite plane (MuJoCo: size 0 = infinite; third = grid spacing)
FREE_JOINT = "free"
# MuJoCo's solimp has five numbers; SimConfig sets the first three, the last two are MuJoCo's defaults
SOLIMP_TAIL = (0.5, 2.0)


class ModelBuildError(PhotoHOIError, ValueError):
    """A scene cannot be composed into an MJCF model (e.g. an instance id that is not a valid
    MJCF name)."""


@dataclass(frozen=True)
class SceneNames:
    """Full MJCF names in a composed replay scene.

    target / others: the bodies of the interaction object and of the other objects (in
    ``PhysicsScene.others`` order); target_joint / other_joints their free joints; wrist: the
    hand's wrist body; hinges: the finger hinges in actuator order; mocap: the wrist target;
    floor / support: the static geoms (None without a support).
    """

    target: str
    target_joint: str
    others: tuple[str, ...]
    other_joints: tuple[str, ...]
    wrist: str
    hinges: tuple[str, ...]
    mocap: str
    floor: str | None
    support: str | None


def _check_name(name: str) -> str:
    if not name or "/" in name or name == RIG_MODEL_NAME or name.strip() != name:
        raise ModelBuildError(f"scene object instance id {name!r}: expected a non-empty MJCF name without '/' "
                              f"or spaces, other than {RIG_MODEL_NAME!r}")
    return name


def object_model(body: BodySpec):
    """A scene object's hulls as an attachable ``dm_control.mjcf`` model named by its instance id
    (geoms on the worldbody; :func:`attach_object` gives it its pose, joint and inertia), in
    :func:`~photohoi_bench.sim.scene_model.ordered_hulls`'s order (2 of 37 verdicts flipped when
    the same hulls came in reverse order, ``protocol/flips.py``)."""
    from dm_control import mjcf

    root = mjcf.RootElement(model=_check_name(body.instance_id))
    root.default.geom.set_attributes(condim=OBJECT_CONDIM, density=0, rgba=list(OBJECT_RGBA))
    for i, (v, f) in enumerate(ordered_hulls(body)):  # an order of its own: the verdict must not hang on CoACD's
        mesh = root.asset.add("mesh", name=f"hull{i}", vertex=np.ravel(v), face=np.ravel(f), inertia="convex")
        root.worldbody.add("geom", name=f"hull{i}", type="mesh", mesh=mesh)
    return root


def attach_object(parent, body: BodySpec, model=None):
    """Attach ``model`` (default :func:`object_model`) to ``parent`` as a free body at the body's
    pose with its solid-mesh mass properties. Returns the attachment frame (the object's body)."""
    model = object_model(body) if model is None else model
    frame = parent.attach(model)
    frame.pos, frame.quat = np.asarray(body.pos, np.float64), np.asarray(body.quat, np.float64)
    frame.add("freejoint", name=FREE_JOINT)
    i = body.inertia
    frame.add("inertial", pos=np.asarray(body.com, np.float64), mass=float(body.mass),
              fullinertia=[i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])
    return frame


def _solver_keyword(solver: str) -> str:
    return "CG" if solver.lower() == "cg" else solver.upper() if solver.lower() == "pgs" else solver.capitalize()


def scene_model(ps: PhysicsScene, config, visual_meshes: bool = False):
    """The replay scene (module docstring) as a ``dm_control.mjcf`` RootElement and its
    :class:`SceneNames`. ``visual_meshes`` adds the rig's skin pieces (the replay leaves them
    out: they take no part in the physics)."""
    from dm_control import mjcf

    root = mjcf.RootElement(model=SCENE_MODEL_NAME)
    root.compiler.angle = "radian"
    root.compiler.autolimits = True
    o = root.option
    o.timestep, o.integrator, o.solver, o.cone = config.timestep, config.integrator, _solver_keyword(config.solver), config.cone
    o.iterations, o.ls_iterations, o.impratio = config.iterations, config.ls_iterations, config.impratio
    o.gravity = [0.0, 0.0, -config.gravity]
    sup = ps.support
    floor = support = None
    if sup is not None:
        floor = root.worldbody.add("geom", name=FLOOR_GEOM, type="plane", size=list(FLOOR_SIZE)).name
        half = [sup.size[0] / 2, sup.size[1] / 2, sup.thickness / 2]
        centre = [sup.center_xy[0], sup.center_xy[1], sup.top_height - sup.thickness / 2]
        support = root.worldbody.add("geom", name=SUPPORT_GEOM, type="box", pos=centre, size=half,
                                     condim=OBJECT_CONDIM).name
    frames = [attach_object(root, b) for b in (ps.target, *ps.others)]
    root.worldbody.add("body", name=MOCAP_BODY, mocap=True, pos=np.asarray(ps.wrist_pos0, np.float64),
                       quat=np.asarray(ps.wrist_quat0, np.float64))
    hand = rig_model(ps.rig, visual_meshes=visual_meshes)
    for act in hand.actuator.all_children():
        act.kp, act.kv = act.kp * config.finger_gain_scale, act.kv * config.finger_gain_scale
        act.forcerange = np.asarray(act.forcerange) * config.finger_force_scale
    wrist = attach_rig(root, ps.rig, hand, wrist_pos=ps.wrist_pos0, wrist_quat=ps.wrist_quat0, free_joint=True)
    root.equality.add("weld", name=WELD_NAME, body1=MOCAP_BODY, body2=wrist, relpose=[0, 0, 0, 1, 0, 0, 0],
                      solref=[config.weld_timeconst, config.weld_dampratio],
                      solimp=[*config.weld_solimp, *SOLIMP_TAIL])
    # the trial's sliding friction on every geom (MuJoCo takes the max of a pair)
    friction = [ps.friction, config.torsional_friction, config.rolling_friction]
    for g in root.find_all("geom"):
        g.friction = friction
    if config.finger_solref is not None or config.finger_solimp is not None:
        for g in hand.find_all("geom"):
            if g.contype != 0 or g.conaffinity != 0:  # the collision capsules, not the skin
                g.solmix = HAND_SOLMIX
                if config.finger_solref is not None:
                    g.solref = list(config.finger_solref)
                if config.finger_solimp is not None:
                    g.solimp = [*config.finger_solimp, *SOLIMP_TAIL]
    hinge_els = [hand.find("joint", h) for h in hinge_names(ps.rig, prefix="")]
    names = SceneNames(
        target=frames[0].full_identifier, target_joint=frames[0].freejoint.full_identifier,
        others=tuple(f.full_identifier for f in frames[1:]),
        other_joints=tuple(f.freejoint.full_identifier for f in frames[1:]),
        wrist=wrist.full_identifier, hinges=tuple(j.full_identifier for j in hinge_els),
        mocap=MOCAP_BODY, floor=floor, support=support)
    return root, names
