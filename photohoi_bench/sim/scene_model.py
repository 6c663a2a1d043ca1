"""Backend-independent description of a replay scene: what every physics backend builds.

:func:`physics_scene` applies the trial conditions to the scene (the simulator sees the TRUE
scene: position/yaw jitter, scale and mass factors and friction of the interaction object;
recovery noise is what the method saw and plays no part here) and turns every scene object
into a rigid body made of convex hulls (CoACD, cached on disk and in memory) with the mass
properties of its watertight mesh: mass = volume x density (x the trial's mass factor),
centre of mass and inertia of the solid mesh (uniform density), so the hulls' overlap does not
change the mass.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass

import numpy as np

from photohoi_bench.core.types import HOISequence, Scene, SupportSurface, TrialConditions
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.geometry.convex import convex_decomposition
from photohoi_bench.hand import euler_to_qpos, hand_pose_to_euler
from photohoi_bench.hand.rig import rig_for
from photohoi_bench.hand.rig import HandRig
from photohoi_bench.objects import object_geometry

logger = logging.getLogger(__name__)

# Hulls smaller than this (m^3, = 1 mm^3) carry no useful contact and upset mesh compilers.
MIN_HULL_VOLUME = 1e-9
# coordinates are compared at this resolution (m) when hulls and vertices are put in order
ORDER_QUANTUM_M = 1e-7


@dataclass(frozen=True, eq=False)
class BodySpec:
    """A free rigid body: hulls (vertices (n_i, 3), faces (m_i, 3)) in the body frame (the
    object's canonical frame, scale applied), mass (kg), com (3,) and inertia (3, 3) about the
    com in the body frame, initial pose pos (3,) and quat (4,) wxyz."""

    instance_id: str
    hull_vertices: tuple[np.ndarray, ...]
    hull_faces: tuple[np.ndarray, ...]
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    pos: np.ndarray
    quat: np.ndarray
    scale: float


def ordered_hulls(body: BodySpec) -> list[tuple[np.ndarray, np.ndarray]]:
    """The body's hulls (vertices, faces) in a canonical order: hulls by their rounded centroid,
    vertices of each by their rounded coordinates, faces renumbered and sorted, so that the same hulls
    in another order (CoACD's output order, a cache hit against a fresh build) give a backend
    the same input (both backends build bodies from this order: a verdict must not depend on it)."""
    out = []
    for v, f in zip(body.hull_vertices, body.hull_faces):
        v = np.asarray(v, dtype=np.float64)
        key = np.round(v / ORDER_QUANTUM_M).astype(np.int64)
        order = np.lexsort(key.T[::-1])
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        f = rank[np.asarray(f, dtype=np.int64)]
        # each triangle starts at its lowest corner (winding kept), triangles in lexicographic order
        f = np.take_along_axis(f, (np.argmin(f, axis=1)[:, None] + np.arange(3)[None]) % 3, axis=1)
        out.append((v[order], f[np.lexsort(f.T[::-1])]))
    keys = [tuple(np.round(v.mean(axis=0) / ORDER_QUANTUM_M).astype(np.int64)) + (len(v),) for v, _ in out]
    return [out[i] for i in sorted(range(len(out)), key=lambda i: keys[i])]


@dataclass(frozen=True, eq=False)
class PhysicsScene:
    """Everything a backend needs: the support, the interaction object, the other objects,
    the hand rig (at the sequence's scale) with its frame-0 wrist pose and hinge angles, and
    the sliding friction of the trial.

    ``support=None`` builds a scene with neither table nor floor (the hand and the object in
    empty space: the static grasp tests of :mod:`photohoi_bench.sim.grasp_tests`; MuJoCo only).
    """

    support: SupportSurface | None
    target: BodySpec
    others: tuple[BodySpec, ...]
    rig: HandRig
    wrist_pos0: np.ndarray
    wrist_quat0: np.ndarray
    fingers0: np.ndarray
    friction: float


@functools.lru_cache(maxsize=64)
def _canonical_parts(object_id: str, params_key: tuple, threshold: float, max_hulls: int, resolution: int,
                     cache_dir: str | None):
    """Hulls and unit-density mass properties of an object's canonical mesh (cached)."""
    geom = object_geometry(object_id, dict(params_key))
    hulls = convex_decomposition(geom.mesh, threshold=threshold, max_convex_hull=max_hulls, resolution=resolution,
                                 cache_dir=cache_dir, name=object_id)
    kept = [h for h in hulls if h.volume > MIN_HULL_VOLUME] or hulls
    mesh = geom.mesh
    props = mesh.mass_properties  # at density 1 (trimesh default)
    verts = tuple(np.array(h.vertices, dtype=np.float64) for h in kept)
    faces = tuple(np.array(h.faces, dtype=np.int64) for h in kept)
    return (verts, faces, float(props["volume"]), np.array(props["center_mass"]), np.array(props["inertia"]),
            float(geom.density_kg_m3))


def body_spec(instance_id: str, object_id: str, params: dict, rotation: np.ndarray, translation: np.ndarray,
              scale: float, mass_factor: float, config) -> BodySpec:
    """A free body of a scene object at world pose (rotation (3, 3), translation (3,)) and
    isotropic ``scale`` about its canonical origin."""
    verts, faces, vol, com, inertia_unit, density = _canonical_parts(
        object_id, tuple(sorted((params or {}).items())), config.coacd_threshold, config.coacd_max_hulls,
        config.coacd_resolution, config.cache_dir)
    rho = density * mass_factor
    mass = rho * vol * scale**3
    # inertia of a uniformly scaled solid grows as s^5 (mass s^3 times length^2)
    inertia = rho * inertia_unit * scale**5
    return BodySpec(instance_id, tuple(v * scale for v in verts), faces, float(mass), com * scale, inertia,
                    np.asarray(translation, dtype=np.float64), rot.matrix_to_quat(np.asarray(rotation)), float(scale))


_GEOMETRY_PARTS: dict[tuple, tuple] = {}
_GEOMETRY_PARTS_MAX = 64


def geometry_body_spec(instance_id: str, mesh, density_kg_m3: float, rotation: np.ndarray, translation: np.ndarray,
                       config, hulls=None) -> BodySpec:
    """A free body of an arbitrary watertight mesh (object frame, m) at world pose (rotation
    (3, 3), translation (3,)): its CoACD hulls (``hulls``, a list of trimesh pieces, overrides
    them), mass = volume x ``density_kg_m3`` and the solid mesh's centre of mass and inertia.
    Hulls and unit-density mass properties are memoised per mesh content and CoACD settings,
    so that testing thousands of grasps of one object decomposes it once."""
    from photohoi_bench.geometry.mesh_io import mesh_digest

    key = (mesh_digest(mesh), config.coacd_threshold, config.coacd_max_hulls, config.coacd_resolution,
           config.cache_dir, hulls is None)
    parts = _GEOMETRY_PARTS.get(key) if hulls is None else None
    if parts is None:
        pieces = hulls if hulls is not None else convex_decomposition(
            mesh, threshold=config.coacd_threshold, max_convex_hull=config.coacd_max_hulls,
            resolution=config.coacd_resolution, cache_dir=config.cache_dir, name=instance_id)
        kept = [h for h in pieces if h.volume > MIN_HULL_VOLUME] or list(pieces)
        props = mesh.mass_properties  # at density 1
        parts = (tuple(np.array(h.vertices, dtype=np.float64) for h in kept),
                 tuple(np.array(h.faces, dtype=np.int64) for h in kept),
                 float(props["volume"]), np.array(props["center_mass"]), np.array(props["inertia"]))
        if hulls is None:
            if len(_GEOMETRY_PARTS) >= _GEOMETRY_PARTS_MAX:
                _GEOMETRY_PARTS.pop(next(iter(_GEOMETRY_PARTS)))
            _GEOMETRY_PARTS[key] = parts
    verts, faces, vol, com, inertia_unit = parts
    rho = float(density_kg_m3)
    return BodySpec(instance_id, verts, faces, rho * vol, com.copy(), rho * inertia_unit,
                    np.asarray(translation, dtype=np.float64), rot.matrix_to_quat(np.asarray(rotation, dtype=np.float64)), 1.0)


def yaw_matrix(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def true_object_pose(scene: Scene, instance_id: str, conditions: TrialConditions) -> tuple[np.ndarray, np.ndarray, float]:
    """The simulated (true) pose of the interaction object: (R (3, 3), t (3,), scale).

    Position jitter is added to the scene translation; yaw jitter turns the object about the
    vertical through its canonical origin; the scale factor multiplies the scene scale.
    """
    pose = scene.object(instance_id).pose
    r = yaw_matrix(conditions.object_yaw_jitter) @ pose.rotation_matrix
    return r, pose.translation + conditions.object_position_jitter, pose.scale * conditions.scale_factor


def wrist_targets(sequence: HOISequence, rig: HandRig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-frame wrist position (T, 3), wrist quaternion (T, 4) wxyz and finger hinge angles
    (T, J): the wrist transform of ``hand.forward`` (rotation = global_orient about the wrist
    joint at the origin, then + transl) and the rig's Euler hinge angles of ``hand_pose``."""
    hand = sequence.hand
    quat = rot.axis_angle_to_quat(np.asarray(hand.global_orient, dtype=np.float64))
    # keep consecutive quaternions on the same hemisphere (SLERP then takes the short way anyway)
    for t in range(1, len(quat)):
        if np.dot(quat[t], quat[t - 1]) < 0:
            quat[t] = -quat[t]
    fingers = euler_to_qpos(rig, hand_pose_to_euler(rig, np.asarray(hand.hand_pose, dtype=np.float64)))
    # the rig's wrist joint is the origin of the hand frame (rig.joints[0] = 0): forward()
    # puts it at transl, and scale acts about it
    pos = np.array(hand.transl, dtype=np.float64)
    return pos, quat, fingers


def physics_scene(scene: Scene, sequence: HOISequence, conditions: TrialConditions, config) -> PhysicsScene:
    """Convert a scene and a sequence's hand into a :class:`PhysicsScene`."""
    target_id = sequence.task.interaction_object
    r, t, s = true_object_pose(scene, target_id, conditions)
    tobj = scene.object(target_id)
    target = body_spec(target_id, tobj.object_id, tobj.params, r, t, s, conditions.mass_factor, config)
    others = []
    for obj in scene.objects:
        if obj.instance_id == target_id:
            continue
        others.append(body_spec(obj.instance_id, obj.object_id, obj.params, obj.pose.rotation_matrix,
                                obj.pose.translation, obj.pose.scale, 1.0, config))
    rig = rig_for(sequence.hand.side, float(sequence.hand.scale), sequence.hand.shape)
    pos, quat, fingers = wrist_targets(sequence, rig)
    return PhysicsScene(scene.support, target, tuple(others), rig, pos[0], quat[0], fingers[0], float(conditions.friction))
