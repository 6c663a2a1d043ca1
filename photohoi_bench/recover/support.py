"""Support-aware scene optimisation (paper Eq. support_plane and Eq. support_optimization).

Independently recovered objects float above or sink into the table when assembled. This module

1. fits the support plane ``pi = {x : n^T x + d = 0, |n| = 1}`` (Eq. support_plane) to points of
   the support's upward-facing surface: RANSAC for the inliers, then a least-squares (SVD) refit
   on them (:func:`fit_support_plane`); for the table box the points are its top face
   (:func:`support_surface_points`);
2. optimises each non-support object's scalar displacement ``delta_i`` along ``n`` with rotation
   and scale fixed (Eq. support_optimization, :func:`optimize_support_contact`)::

       min_delta  sum_i  L_sup^i + lambda_pen L_pen^i + lambda_reg delta_i^2
       L_sup^i = (min_k h_ik + delta_i)^2                  (bottom touches the plane)
       L_pen^i = mean_k relu(-(h_ik + delta_i))^2          (no vertex below the plane)
       h_ik    = n^T x_ik + d, x_ik the object's world vertices at the initial pose

   solved jointly with torch L-BFGS. With ``lambda_reg`` = :data:`LAMBDA_REG` the regulariser
   moves the optimum by ``|gap| lambda_reg / (1 + lambda_reg)`` (0.02 mm for a 2 cm gap): it only
   breaks ties, contact wins.

The support set ``I_sup`` is the table; objects stacked on other objects are not modelled (every
protocol scene has its objects on the table).
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import numpy as np
import torch

from photohoi_bench.core.types import Scene, SceneObject, SupportSurface

logger = logging.getLogger(__name__)

__all__ = [
    "SupportPlane",
    "SupportReport",
    "fit_support_plane",
    "support_surface_points",
    "object_plane_heights",
    "optimize_support_contact",
    "support_gaps",
    "LAMBDA_PEN",
    "LAMBDA_REG",
]

#: weight of the penetration term L_pen (Eq. support_optimization)
LAMBDA_PEN = 10.0
#: weight of the displacement regulariser delta^2 (Eq. support_optimization)
LAMBDA_REG = 1e-3
#: RANSAC inlier distance (m) of the plane fit
RANSAC_INLIER_M = 1e-3
#: RANSAC hypotheses
RANSAC_ITERATIONS = 64
#: points whose normal is within this angle of "up" belong to the upward-facing surface
UPWARD_NORMAL_COS = np.cos(np.radians(30.0))
#: L-BFGS iterations of the displacement optimisation
LBFGS_ITERATIONS = 50
#: sampling pitch (m) of the table's top face
SUPPORT_SAMPLE_PITCH_M = 0.02


@dataclass(frozen=True)
class SupportPlane:
    """The plane of Eq. support_plane: {x : normal . x + offset = 0}, ``normal`` (3,) unit, pointing up."""

    normal: np.ndarray
    offset: float

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) -> (N,) signed distance n^T x + d (positive above the support)."""
        return np.asarray(points, dtype=np.float64) @ self.normal + self.offset


@dataclass(frozen=True)
class SupportReport:
    """What the optimisation did: per object displacement and gap before/after (m).

    ``gap`` is the signed distance of the object's lowest vertex to the plane: > 0 floats,
    < 0 penetrates.
    """

    plane: SupportPlane
    displacements: dict[str, float]
    gaps_before: dict[str, float]
    gaps_after: dict[str, float]
    iterations: int

    @property
    def max_abs_gap_after(self) -> float:
        return max((abs(g) for g in self.gaps_after.values()), default=0.0)


def support_surface_points(support: SupportSurface, pitch: float = SUPPORT_SAMPLE_PITCH_M) -> tuple[np.ndarray, np.ndarray]:
    """Points and outward normals of the table box surface: ((N, 3), (N, 3)).

    The box is the support's top slab (its top face at ``top_height``). All six faces are
    sampled, so a caller must select the upward-facing ones (as :func:`fit_support_plane` does).
    """
    cx, cy = support.center_xy
    sx, sy = support.size
    zt, zb = support.top_height, support.top_height - support.thickness
    nx, ny = max(2, int(np.ceil(sx / pitch)) + 1), max(2, int(np.ceil(sy / pitch)) + 1)
    gx, gy = np.meshgrid(np.linspace(cx - sx / 2, cx + sx / 2, nx), np.linspace(cy - sy / 2, cy + sy / 2, ny))
    top = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, zt)], 1)
    bottom = top.copy()
    bottom[:, 2] = zb
    sides_z = np.linspace(zb, zt, 3)
    xs, ys = np.linspace(cx - sx / 2, cx + sx / 2, nx), np.linspace(cy - sy / 2, cy + sy / 2, ny)
    side_pts, side_n = [], []
    for z in sides_z:
        for x in xs:
            side_pts += [[x, cy - sy / 2, z], [x, cy + sy / 2, z]]
            side_n += [[0, -1, 0], [0, 1, 0]]
        for y in ys:
            side_pts += [[cx - sx / 2, y, z], [cx + sx / 2, y, z]]
            side_n += [[-1, 0, 0], [1, 0, 0]]
    pts = np.vstack([top, bottom, np.array(side_pts)])
    normals = np.vstack([np.tile([0.0, 0.0, 1.0], (len(top), 1)), np.tile([0.0, 0.0, -1.0], (len(bottom), 1)), np.array(side_n, dtype=float)])
    # a tilted support: rotate the box about its top centre so that +z maps to support.normal
    rot = _rotation_from_z(np.asarray(support.normal, dtype=float))
    centre = support.plane_point
    return (pts - centre) @ rot.T + centre, normals @ rot.T


def _rotation_from_z(n: np.ndarray) -> np.ndarray:
    """(3, 3) rotation taking +z to the unit vector n (identity for n = +z)."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, n)
    c = float(np.dot(z, n))
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1 + c)


def fit_support_plane(
    points: np.ndarray,
    normals: np.ndarray | None = None,
    *,
    up: np.ndarray | None = None,
    inlier_m: float = RANSAC_INLIER_M,
    iterations: int = RANSAC_ITERATIONS,
    seed: int = 0,
) -> SupportPlane:
    """Eq. support_plane: robust plane through the upward-facing support points.

    Args:
        points: (N, 3) surface points of the support object.
        normals: (N, 3) their outward normals; when given, only points whose normal is within
            30 degrees of ``up`` are used (the support's top surface).
        up: (3,) the scene's vertical (default +z); the returned normal points to its side.
        inlier_m: RANSAC inlier distance (m).
        iterations: RANSAC hypotheses (3-point samples, seeded).

    Returns:
        The least-squares (SVD) plane of the largest RANSAC inlier set; ``normal`` unit, with
        ``normal . up > 0``.
    """
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=np.float64)
    pts = np.asarray(points, dtype=np.float64)
    if normals is not None:
        keep = np.asarray(normals, dtype=np.float64) @ (up / np.linalg.norm(up)) >= UPWARD_NORMAL_COS
        pts = pts[keep]
    if len(pts) < 3:
        raise ValueError(f"fit_support_plane: need >= 3 upward-facing points, got {len(pts)}")
    rng = np.random.default_rng(seed)
    best = np.ones(len(pts), dtype=bool)
    best_count = -1
    for _ in range(iterations):
        a, b, c = pts[rng.choice(len(pts), 3, replace=False)]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n)
        if norm < 1e-12:
            continue
        n /= norm
        inliers = np.abs((pts - a) @ n) <= inlier_m
        count = int(inliers.sum())
        if count > best_count:
            best, best_count = inliers, count
    sel = pts[best]
    centroid = sel.mean(axis=0)
    _, _, vt = np.linalg.svd(sel - centroid, full_matrices=False)
    n = vt[-1]
    if np.dot(n, up) < 0:
        n = -n
    return SupportPlane(normal=n, offset=float(-np.dot(n, centroid)))


def object_plane_heights(obj: SceneObject, plane: SupportPlane) -> np.ndarray:
    """(V,) signed plane distances h_ik of the object's world mesh vertices (Eq. support_optimization)."""
    from photohoi_bench.objects import build_object

    verts = np.asarray(build_object(obj.object_id, obj.params).mesh.vertices)
    return plane.signed_distance(obj.pose.apply(verts))


def _objective(delta: torch.Tensor, heights: list[torch.Tensor], lambda_pen: float, lambda_reg: float) -> torch.Tensor:
    """Eq. support_optimization summed over objects; ``delta`` (K,), heights[i] (V_i,)."""
    total = delta.new_zeros(())
    for i, h in enumerate(heights):
        moved = h + delta[i]
        l_sup = moved.min() ** 2
        l_pen = torch.relu(-moved).pow(2).mean()
        total = total + l_sup + lambda_pen * l_pen + lambda_reg * delta[i] ** 2
    return total


def optimize_support_contact(
    scene: Scene,
    *,
    plane: SupportPlane | None = None,
    lambda_pen: float = LAMBDA_PEN,
    lambda_reg: float = LAMBDA_REG,
    iterations: int = LBFGS_ITERATIONS,
) -> tuple[Scene, SupportReport]:
    """Eq. support_optimization: move each object along the support normal onto the support.

    Rotation and scale stay fixed: ``T_i = (R_i, t_i + delta_i n, s_i)``.

    Args:
        scene: the assembled scene (its support is the table, ``I_sup``).
        plane: the support plane; fitted from the table's top face (Eq. support_plane) if None.
        lambda_pen, lambda_reg: the weights of Eq. support_optimization.
        iterations: L-BFGS iterations (strong-Wolfe line search).

    Returns:
        The refined scene and a :class:`SupportReport` (gaps in metres).
    """
    if plane is None:
        pts, normals = support_surface_points(scene.support)
        plane = fit_support_plane(pts, normals, up=np.asarray(scene.support.normal, dtype=float))
    ids = [o.instance_id for o in scene.objects]
    heights_np = [object_plane_heights(o, plane) for o in scene.objects]
    heights = [torch.as_tensor(h, dtype=torch.float64) for h in heights_np]
    delta = torch.zeros(len(ids), dtype=torch.float64, requires_grad=True)
    opt = torch.optim.LBFGS([delta], lr=1.0, max_iter=iterations, line_search_fn="strong_wolfe", tolerance_grad=1e-14, tolerance_change=1e-16)

    def closure():
        opt.zero_grad()
        loss = _objective(delta, heights, lambda_pen, lambda_reg)
        loss.backward()
        return loss

    opt.step(closure)
    d = delta.detach().numpy()
    n = plane.normal
    new_objects = tuple(
        dataclasses.replace(o, pose=o.pose.with_translation(o.pose.translation + float(d[i]) * n)) for i, o in enumerate(scene.objects)
    )
    report = SupportReport(
        plane=plane,
        displacements={k: float(v) for k, v in zip(ids, d)},
        gaps_before={k: float(h.min()) for k, h in zip(ids, heights_np)},
        gaps_after={k: float(h.min() + v) for k, h, v in zip(ids, heights_np, d)},
        iterations=int(opt.state[opt._params[0]].get("n_iter", 0)),
    )
    logger.info("support optimisation: max |gap| %.3g mm -> %.3g mm", 1e3 * max(map(abs, report.gaps_before.values())), 1e3 * report.max_abs_gap_after)
    return dataclasses.replace(scene, objects=new_objects), report


def support_gaps(scene: Scene, plane: SupportPlane | None = None) -> dict[str, float]:
    """Signed gap (m) of every object's lowest vertex to the support plane (> 0 floats)."""
    if plane is None:
        pts, normals = support_surface_points(scene.support)
        plane = fit_support_plane(pts, normals)
    return {o.instance_id: float(object_plane_heights(o, plane).min()) for o in scene.objects}
