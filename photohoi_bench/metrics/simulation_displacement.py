"""ObMan-style simulation displacement (cm) of a static grasp, in MuJoCo.

The protocol of hassony2/obman_train ``simulation/simulate.py`` (also used by GraspTTA and
OakInk), redone in MuJoCo and independent of the project's replay backends (``sim/``):

- the hand is **static** (part of the world body): the rig's self-collision capsules posed at the
  grasp (default), and/or convex pieces given by the caller;
- the object is a **free body** made of its convex hulls (CoACD, cached), mass
  ``OBMAN_OBJECT_MASS_KG = 1 kg`` spread with the inertia of the object mesh;
- friction ``OBMAN_FRICTION = 3`` (both sides; MuJoCo takes the max), ``OBMAN_SOLVER_ITERATIONS =
  150``, time step ``OBMAN_TIMESTEP_S = 1/240 s``, ``OBMAN_STEPS = 35`` steps (0.146 s), gravity
  ``(0, 0, -9.81)`` m/s^2 in the world frame (ObMan applies gravity along the camera's image-down
  axis; pass ``gravity`` to reproduce that);
- the result is the distance travelled by the mean of the object's mesh vertices, in cm.

Differences from ObMan, on purpose or by engine: MuJoCo's soft contacts instead of Bullet's
(an object that starts inside the hand is pushed out over a few steps rather than at once), no
restitution (ObMan: 0.5 for the object; MuJoCo has no restitution coefficient), and the hand is
made of capsules/convex pieces instead of a static concave triangle mesh (MuJoCo collides meshes
through their convex hulls only). Free fall over the window is ``g dt^2 n (n + 1) / 2`` with
MuJoCo's semi-implicit Euler, 10.7 cm for 35 steps: values near that mean no support at all.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import trimesh

from photohoi_bench.core.errors import OptionalDependencyError, SchemaError

logger = logging.getLogger(__name__)

__all__ = [
    "OBMAN_FRICTION",
    "OBMAN_OBJECT_MASS_KG",
    "OBMAN_SOLVER_ITERATIONS",
    "OBMAN_STEPS",
    "OBMAN_TIMESTEP_S",
    "SimulationDisplacement",
    "free_fall_distance",
    "grasp_simulation_displacement",
    "simulation_displacement",
    "simulation_displacement_cm",
]

OBMAN_TIMESTEP_S = 1.0 / 240.0
OBMAN_STEPS = 35
OBMAN_FRICTION = 3.0
OBMAN_SOLVER_ITERATIONS = 150
OBMAN_OBJECT_MASS_KG = 1.0
GRAVITY = (0.0, 0.0, -9.81)


@dataclass(frozen=True)
class SimulationDisplacement:
    """Outcome of one displacement simulation.

    Attributes:
        displacement_m: distance travelled by the object's vertex mean (m).
        start: (3,) vertex mean at the start (world, m).
        end: (3,) vertex mean after the last step.
        steps, timestep_s: the window simulated.
    """

    displacement_m: float
    start: np.ndarray
    end: np.ndarray
    steps: int
    timestep_s: float

    @property
    def displacement_cm(self) -> float:
        return self.displacement_m * 100.0


def free_fall_distance(steps: int = OBMAN_STEPS, timestep: float = OBMAN_TIMESTEP_S, g: float = 9.81) -> float:
    """Distance (m) an unsupported body falls in ``steps`` semi-implicit Euler steps."""
    return g * timestep**2 * steps * (steps + 1) / 2.0


def _fmt(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(values))


def _model_xml(
    capsules: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
    hand_hulls: list[np.ndarray],
    object_hulls: list[np.ndarray],
    com: np.ndarray,
    inertia: np.ndarray,
    mass: float,
    friction: float,
    timestep: float,
    iterations: int,
    gravity,
) -> str:
    assets, world, body = [], [], []
    fr = f'friction="{friction:.6g} 0.005 0.0001"'
    if capsules is not None:
        start, end, radius = capsules
        for i, (a, b, r) in enumerate(zip(start, end, radius)):
            world.append(f'<geom name="hand_cap{i}" type="capsule" fromto="{_fmt(a)} {_fmt(b)}" size="{float(r):.9g}" {fr}/>')
    for i, v in enumerate(hand_hulls):
        assets.append(f'<mesh name="hand_hull{i}" vertex="{_fmt(v)}"/>')
        world.append(f'<geom name="hand_hull{i}" type="mesh" mesh="hand_hull{i}" {fr}/>')
    for i, v in enumerate(object_hulls):
        assets.append(f'<mesh name="obj_hull{i}" vertex="{_fmt(v)}"/>')
        body.append(f'<geom name="obj_hull{i}" type="mesh" mesh="obj_hull{i}" {fr}/>')
    full = f"{inertia[0, 0]:.9g} {inertia[1, 1]:.9g} {inertia[2, 2]:.9g} {inertia[0, 1]:.9g} {inertia[0, 2]:.9g} {inertia[1, 2]:.9g}"
    return f"""<mujoco model="obman_displacement">
  <compiler inertiafromgeom="false"/>
  <option timestep="{timestep:.9g}" iterations="{iterations}" gravity="{_fmt(gravity)}"/>
  <asset>{''.join(assets)}</asset>
  <worldbody>
    {''.join(world)}
    <body name="object">
      <freejoint/>
      <inertial pos="{_fmt(com)}" mass="{mass:.9g}" fullinertia="{full}"/>
      {''.join(body)}
    </body>
  </worldbody>
</mujoco>"""


def simulation_displacement(
    object_hulls: list[trimesh.Trimesh],
    *,
    object_mesh: trimesh.Trimesh | None = None,
    object_pose: np.ndarray | None = None,
    hand_capsules: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    hand_hulls: list[trimesh.Trimesh] | None = None,
    mass_kg: float = OBMAN_OBJECT_MASS_KG,
    friction: float = OBMAN_FRICTION,
    timestep: float = OBMAN_TIMESTEP_S,
    steps: int = OBMAN_STEPS,
    solver_iterations: int = OBMAN_SOLVER_ITERATIONS,
    gravity=GRAVITY,
) -> SimulationDisplacement:
    """Drop the object in the static hand and measure how far it moves.

    Args:
        object_hulls: convex pieces of the object, object frame (m).
        object_mesh: the watertight object mesh, object frame: its vertex mean is tracked and its
            inertia (scaled to ``mass_kg``) is used; default: the union of the hulls.
        object_pose: (4, 4) object-to-world rigid transform (default identity).
        hand_capsules: static hand capsules (start (C, 3), end (C, 3), radius (C,)), world frame.
        hand_hulls: static convex hand pieces, world frame.
        mass_kg, friction, timestep, steps, solver_iterations, gravity: the protocol (module
            docstring); defaults are ObMan's.

    Returns:
        :class:`SimulationDisplacement` (``displacement_cm`` is the reported value).
    """
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - mujoco is a core dependency
        raise OptionalDependencyError("simulation displacement needs mujoco (pip install mujoco)") from exc

    if not object_hulls:
        raise SchemaError("object_hulls: need at least one convex piece")
    pose = np.eye(4) if object_pose is None else np.asarray(object_pose, dtype=np.float64)
    if pose.shape != (4, 4):
        raise SchemaError(f"object_pose: expected (4, 4), got {pose.shape}")
    rot, trans = pose[:3, :3], pose[:3, 3]
    mesh = object_mesh if object_mesh is not None else trimesh.util.concatenate(
        [trimesh.convex.convex_hull(np.asarray(h.vertices)) for h in object_hulls]
    )
    props = trimesh.Trimesh(np.asarray(mesh.vertices), np.asarray(mesh.faces), process=False)
    volume = abs(float(props.volume))
    if volume <= 0:
        raise SchemaError("object_mesh: needs a positive volume for the inertia")
    # trimesh's inertia is for unit density: scale it to the requested mass, then to world axes
    inertia_obj = np.asarray(props.moment_inertia) * (mass_kg / volume)
    com = rot @ np.asarray(props.center_mass) + trans
    inertia = rot @ inertia_obj @ rot.T
    world_hulls = [np.asarray(h.vertices, dtype=np.float64) @ rot.T + trans for h in object_hulls]
    hand_pieces = [np.asarray(h.vertices, dtype=np.float64) for h in (hand_hulls or [])]
    if hand_capsules is not None:
        start, end, radius = (np.asarray(a, dtype=np.float64) for a in hand_capsules)
        hand_capsules = (start.reshape(-1, 3), end.reshape(-1, 3), radius.reshape(-1))
    xml = _model_xml(hand_capsules, hand_pieces, world_hulls, com, inertia, mass_kg, friction, timestep, solver_iterations, gravity)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    # the body frame starts at the world origin, so a vertex mean moves as x -> R x + p
    mean0 = np.asarray(mesh.vertices).mean(axis=0) @ rot.T + trans
    for _ in range(int(steps)):
        mujoco.mj_step(model, data)
    p = data.qpos[:3].copy()
    q = data.qpos[3:7].copy()
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, q)
    mean1 = r.reshape(3, 3) @ mean0 + p
    if not np.all(np.isfinite(mean1)):
        raise RuntimeError("simulation displacement diverged (non-finite object pose)")
    return SimulationDisplacement(float(np.linalg.norm(mean1 - mean0)), mean0, mean1, int(steps), float(timestep))


def grasp_simulation_displacement(
    rig,
    params,
    object_mesh: trimesh.Trimesh,
    *,
    object_pose: np.ndarray | None = None,
    object_hulls: list[trimesh.Trimesh] | None = None,
    cache_dir=None,
    **kwargs,
) -> SimulationDisplacement:
    """:func:`simulation_displacement` for one rig pose (``params`` with batch 1).

    The hand is the rig's posed self-collision capsules (palm and phalanges); the object's hulls
    default to its cached CoACD decomposition.
    """
    from photohoi_bench.geometry.convex import convex_decomposition
    from photohoi_bench.hand.collision import posed_capsules

    ps, pe, rad = posed_capsules(rig, params)
    if ps.shape[0] != 1:
        raise SchemaError(f"params: expected one hand pose (batch 1), got {ps.shape[0]}")
    hulls = object_hulls if object_hulls is not None else convex_decomposition(object_mesh, cache_dir=cache_dir)
    return simulation_displacement(hulls, object_mesh=object_mesh, object_pose=object_pose,
                                   hand_capsules=(ps[0], pe[0], rad[0]), **kwargs)


def simulation_displacement_cm(rig, params, object_mesh: trimesh.Trimesh, **kwargs) -> float:
    """The registry's callable: :func:`grasp_simulation_displacement` in cm."""
    return grasp_simulation_displacement(rig, params, object_mesh, **kwargs).displacement_cm
