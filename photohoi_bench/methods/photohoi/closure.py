"""A grasp's closure, computed by the method itself from the geometry it sees (photohoi-v4's
selection criterion; an addition to the paper, which ranks by energy alone).

Pure numpy on the rig's collision capsules and the object's convex hulls (the cached CoACD
pieces the method sees of the recovered object; never the simulator):

- **contacts**: every capsule (palm piece, finger segment) whose surface comes within
  ``CONTACT_TOLERANCE_M`` of the hulls gives one contact at its closest axis sample, projected
  onto the surface; its inward normal is the hull SDF's gradient (central differences);
- **grasp wrench space** (Ferrari and Canny 1992): each contact's Coulomb cone (``FRICTION``, the
  protocol's lowest friction 0.7 rounded down) is linearised by ``CONE_EDGES`` unit forces; the
  wrenches (force, torque about the contacts' centroid / ``TORQUE_SCALE_M``) span a convex hull;
  the grasp is force closure when the origin is strictly inside, and its quality ``epsilon`` is
  the origin's distance to the nearest facet (the largest wrench of any direction the unit
  contact forces can resist); not closure: ``epsilon`` <= 0 (minus the distance outside);
- the **digits** in contact (thumb, fingers, palm), which a caller can require.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from photohoi_bench.hand.constants import FINGER_JOINTS
from photohoi_bench.hand.grasping import _radii, hull_sdf, posed_capsules

__all__ = ["CONTACT_TOLERANCE_M", "Closure", "closure", "closures", "contact_wrenches", "wrench_epsilon"]

CONTACT_TOLERANCE_M = 0.003  # a capsule this close to the surface touches (the squeeze closes it)
FRICTION = 0.6  # below the protocol's lowest friction (0.7): a margin for the linearised cone
CONE_EDGES = 8
TORQUE_SCALE_M = 0.05  # torques in N x (this many metres): household objects' grasp radius
GRADIENT_STEP_M = 5e-4


@dataclass(frozen=True)
class Closure:
    """The closure of one grasp: contact points (C, 3) and inward normals (C, 3) (object frame),
    the digits touching (``thumb``, ``index`` ..., ``palm``), and ``epsilon`` (> 0: force
    closure). The epsilon is computed when first read (:func:`wrench_epsilon`, a qhull in 6-D and
    nine tenths of a closure's cost), so that a selection reads it only where the earlier keys tie
    (:func:`..method.select_candidate`); ``epsilon_value`` fixes it instead (None: compute)."""

    points: np.ndarray
    normals: np.ndarray
    digits: tuple[str, ...]
    epsilon_value: float | None = None

    @functools.cached_property
    def epsilon(self) -> float:
        if self.epsilon_value is not None:
            return float(self.epsilon_value)
        return wrench_epsilon(self.points, self.normals)

    @property
    def opposed(self) -> bool:
        """The thumb or the palm against at least one finger (an opposition a person would use)."""
        d = set(self.digits)
        return bool(d & {"thumb", "palm"}) and bool(d & {"index", "middle", "ring", "pinky"})


def _digit_of(rig) -> list[str]:
    by_joint = {j: f for f, js in FINGER_JOINTS.items() for j in js}
    return [by_joint.get(c.joint, "palm") for c in rig.capsules]


def _gradient(points: np.ndarray, planes) -> np.ndarray:
    """(N, 3) unit outward SDF gradients of the hull union at points (N, 3)."""
    h = GRADIENT_STEP_M
    offs = np.concatenate([np.eye(3) * h, -np.eye(3) * h])
    d = hull_sdf((points[:, None] + offs[None]).reshape(-1, 3), planes).reshape(len(points), 6)
    g = (d[:, :3] - d[:, 3:]) / (2 * h)
    return g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-9)


def _cone_edges() -> tuple[np.ndarray, np.ndarray]:
    """(cos, sin) (CONE_EDGES,) of the cone edges' angles, each from the scalar call (the
    values the per-edge loop of the reference implementation used)."""
    phis = np.linspace(0.0, 2 * np.pi, CONE_EDGES, endpoint=False)
    return np.array([np.cos(p) for p in phis]), np.array([np.sin(p) for p in phis])


def contact_wrenches(points: np.ndarray, normals: np.ndarray, friction: float = FRICTION) -> np.ndarray:
    """(C x CONE_EDGES, 6) the linearised cones' unit-force wrenches (force, torque about the
    contacts' centroid / TORQUE_SCALE_M), contact-major (module docstring)."""
    centre = points.mean(0)
    n = np.asarray(normals, dtype=np.float64)
    helper = np.where((np.abs(n[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    a = np.cross(n, helper)
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = np.cross(n, a)
    cos, sin = _cone_edges()
    f = n[:, None] + friction * (cos[None, :, None] * a[:, None] + sin[None, :, None] * b[:, None])  # (C, E, 3)
    f /= np.linalg.norm(f, axis=2, keepdims=True)
    torque = np.cross((points - centre)[:, None], f) / TORQUE_SCALE_M
    return np.concatenate([f, torque], axis=2).reshape(-1, 6)


def wrench_epsilon(points: np.ndarray, normals: np.ndarray, friction: float = FRICTION) -> float:
    """Ferrari-Canny epsilon of contacts points (C, 3) with inward normals (C, 3) (module docstring)."""
    from scipy.spatial import ConvexHull, QhullError

    if len(points) < 2:
        return -1.0
    w = contact_wrenches(points, normals, friction)
    try:
        hull = ConvexHull(w, qhull_options="QJ")
    except (QhullError, ValueError):
        return -1.0
    # facets: normal . x + offset <= 0 inside; the origin's signed distance to each is offset
    dist = -hull.equations[:, -1]
    return float(dist.min())


def closure(rig, euler: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray, planes,
            tolerance: float = CONTACT_TOLERANCE_M) -> Closure:
    """The :class:`Closure` of a grasp: euler (15, 3), wrist_r (3, 3), wrist_t (3,) in the frame
    of the hull halfspaces ``planes``."""
    return closures(rig, np.asarray(euler)[None], np.asarray(wrist_r)[None], np.asarray(wrist_t)[None], planes,
                    tolerance)[0]


def _closure_from_distances(rig, pts: np.ndarray, d: np.ndarray, planes, tolerance: float) -> Closure:
    """The :class:`Closure` from posed capsule samples pts (C, S, 3) and their surface distances d (C, S)."""
    c = len(pts)
    best = d.argmin(1)
    near = d[np.arange(c), best]
    touching = np.flatnonzero(near <= tolerance)
    if len(touching) == 0:
        return Closure(np.zeros((0, 3)), np.zeros((0, 3)), ())  # wrench_epsilon: -1 without contacts
    axis = pts[touching, best[touching]]
    grad = _gradient(axis, planes)
    surface = axis - grad * (near[touching] + _radii(rig)[touching])[:, None]
    names = _digit_of(rig)
    digits = tuple(sorted({names[i] for i in touching}))
    return Closure(surface, -grad, digits)


def closures(rig, euler: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray, planes,
             tolerance: float = CONTACT_TOLERANCE_M) -> list[Closure]:
    """:func:`closure` of K grasps at once (euler (K, 15, 3), wrist_r (K, 3, 3), wrist_t (K, 3)):
    the same values, with one posing and one distance query for all (photohoi-v4's fast path)."""
    from photohoi_bench.methods.photohoi.optimize import _hull_sdf_gemm

    posed = posed_capsules(rig, np.asarray(euler))  # (K, C, S, 3)
    pts = [posed[i] @ np.asarray(wrist_r[i]).T + wrist_t[i] for i in range(len(posed))]
    k, c, s, _ = posed.shape
    d = _hull_sdf_gemm(np.concatenate([p.reshape(-1, 3) for p in pts]), planes).reshape(k, c, s) - _radii(rig)[None, :, None]
    return [_closure_from_distances(rig, pts[i], d[i], planes, tolerance) for i in range(k)]
