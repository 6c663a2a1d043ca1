"""The offline RGB-D recovery backend ``rgbd-v1``: depth + intrinsics + instance masks -> Scene.

It stands in for the paper's SAM 3D reconstruction (Eq. sam3d_recovery) where the photo comes
with a depth map (an RGB-D camera, a rendered photo, or a monocular depth model):

1. **Support plane** (Eq. support_plane): RANSAC + SVD refit
   (:func:`~photohoi_bench.recover.support.fit_support_plane`) on the table's points, the
   back-projected pixels that lie in no object mask (masks dilated by ``mask_margin_px``). The
   inlier distance adapts to the depth noise (3 x the robust residual spread, 2 mm .. 2 cm).
   Without a camera pose the world frame is made from the plane: z = its normal, the table top
   at ``top_height``, x = the camera's x axis projected onto the table, the origin under the
   point where the optical axis meets the table.
2. **Partial clouds**: each mask (eroded by ``mask_erode_px`` against flying pixels) with its
   depth, back-projected into the support frame S (the plane is z = 0).
3. **Completion by the library object** of the recognised category (label -> library id): the
   canonical mesh is placed resting on the plane, ``x_S = s Rz(yaw) q + (t_x, t_y, 0)``, and
   (yaw, s, t_x, t_y) are fitted to the partial cloud by ICP against the model points that the
   camera would see at the current pose (back-face culling + a z-buffer), each step solved in
   closed form (2-D Procrustes for yaw, then linear least squares for s and t). Yaw starts from
   ``yaw_hypotheses`` values (fewer for rotationally symmetric objects: :func:`rotational_symmetry`),
   the best few are refined, and the winner has the lowest score = trimmed RMS residual (mm) +
   ``spill_weight`` x the fraction of visible model points that would cover table pixels the
   camera sees as table.
4. **Fallback for unknown categories**: the cloud's convex hull with its footprint projected onto
   the table; ``completion="symmetric"`` first mirrors a cloud whose back is unseen about the
   vertical plane through its farthest points (the silhouette of a convex object seen from the
   side). The hull is written as a mesh file and referenced as ``mesh:PATH``.

Limitations: objects are assumed upright, resting on the support (yaw about the support normal
only: every protocol scene is so); stacked objects and tilted poses are not modelled. The library
object is fitted at its default variant parameters unless ``shape_samples`` > 0.
"""

from __future__ import annotations

import functools
import hashlib
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from photohoi_bench.core.colors import NAMED_COLORS
from photohoi_bench.core.types import Camera, RigidPose, Scene, SceneObject, SimilarityTransform, SupportSurface
from photohoi_bench.recover.contract import Photo, PhotoError, SceneRecovery, label_to_instance_ids
from photohoi_bench.recover.support import SupportPlane, _rotation_from_z, fit_support_plane

logger = logging.getLogger(__name__)

__all__ = ["RGBDRecovery", "ObjectFit", "backproject", "rotational_symmetry", "fit_library_object", "complete_partial_cloud"]

#: table height given to a recovered scene whose camera pose is unknown (the protocol tables')
DEFAULT_TOP_HEIGHT = 0.75


def backproject(depth: np.ndarray, K: np.ndarray, mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Pixels with depth -> ((N, 3) camera-frame points, (N, 2) int rows/cols); pixel centres at +0.5."""
    valid = depth > 0
    if mask is not None:
        valid &= mask
    rows, cols = np.nonzero(valid)
    z = depth[rows, cols].astype(np.float64)
    x = (cols + 0.5 - K[0, 2]) * z / K[0, 0]
    y = (rows + 0.5 - K[1, 2]) * z / K[1, 1]
    return np.stack([x, y, z], axis=1), np.stack([rows, cols], axis=1)


def _rz(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@functools.lru_cache(maxsize=64)
def rotational_symmetry(object_id: str) -> int:
    """Symmetry of a library object about its vertical (canonical z) axis: 0 = continuous, else the order n (1 = none).

    Measured on the mesh: rotating it by 2 pi / n about z moves its surface by less than 1 mm
    (mean distance of rotated surface samples to the surface); continuous if 27 and 45 degrees both pass.
    """
    import trimesh

    from photohoi_bench.objects import build_object

    mesh = build_object(object_id).mesh
    pts = np.asarray(mesh.sample(1500, seed=0))

    def moves(deg: float) -> float:
        # distance of the rotated samples to the unrotated surface (not to samples: no sampling floor)
        return float(trimesh.proximity.closest_point(mesh, pts @ _rz(np.radians(deg)).T)[1].mean())

    tol = 1e-3
    if moves(27.0) < tol and moves(45.0) < tol:
        return 0
    for n in (4, 2):
        if moves(360.0 / n) < tol:
            return n
    return 1


@dataclass(frozen=True)
class _View:
    """The camera seen from the support frame S: x_cam = A x_S + b; ``free`` (H, W) table pixels with their depth."""

    K: np.ndarray
    A: np.ndarray
    b: np.ndarray
    center_S: np.ndarray
    free: np.ndarray
    depth: np.ndarray
    cell_px: float
    full_cloud: bool = False

    def to_cam(self, pts: np.ndarray) -> np.ndarray:
        return pts @ self.A.T + self.b

    def visible(self, pts: np.ndarray, normals: np.ndarray, tol: float = 5e-3) -> np.ndarray:
        """(N,) bool: facing the camera and first along its pixel ray (a z-buffer of ``cell_px`` cells)."""
        if self.full_cloud:  # the data covers the whole object (a reconstruction): match every point
            return np.ones(len(pts), dtype=bool)
        facing = np.einsum("ij,ij->i", self.center_S - pts, normals) > 0
        pc = self.to_cam(pts)
        z = pc[:, 2]
        ok = facing & (z > 1e-3)
        u = self.K[0, 0] * pc[:, 0] / np.maximum(z, 1e-6) + self.K[0, 2]
        v = self.K[1, 1] * pc[:, 1] / np.maximum(z, 1e-6) + self.K[1, 2]
        cu = np.floor(u / self.cell_px).astype(np.int64)
        cv = np.floor(v / self.cell_px).astype(np.int64)
        if not ok.any():
            return ok
        cu0, cv0 = cu[ok].min(), cv[ok].min()
        w = cu[ok].max() - cu0 + 1
        key = np.where(ok, (cv - cv0) * w + (cu - cu0), 0)
        zbuf = np.full(int(key.max()) + 1, np.inf)
        np.minimum.at(zbuf, key[ok], z[ok])
        return ok & (z <= zbuf[key] + tol)

    def spill(self, pts: np.ndarray) -> float:
        """Fraction of ``pts`` that would hide table pixels seen as table (the model is too big or misplaced)."""
        if not len(pts):
            return 1.0
        pc = self.to_cam(pts)
        z = np.maximum(pc[:, 2], 1e-6)
        h, w = self.free.shape
        col = np.floor(self.K[0, 0] * pc[:, 0] / z + self.K[0, 2]).astype(np.int64)
        row = np.floor(self.K[1, 1] * pc[:, 1] / z + self.K[1, 2]).astype(np.int64)
        inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
        bad = np.zeros(len(pts), dtype=bool)
        r, c = row[inside], col[inside]
        bad[inside] = self.free[r, c] & (z[inside] < self.depth[r, c] - 0.01)
        return float(bad.mean())


@dataclass(frozen=True)
class ObjectFit:
    """A fitted library object in the support frame: x_S = scale Rz(yaw) q + (t_xy, 0)."""

    yaw: float
    scale: float
    t_xy: np.ndarray
    rms_m: float
    spill: float
    score: float
    params: dict


def _solve_similarity_4dof(q: np.ndarray, p: np.ndarray, s_bounds: tuple[float, float], fixed_yaw: float | None) -> tuple[float, float, np.ndarray]:
    """Closed-form argmin_{yaw, s, t_xy} sum |s Rz(yaw) q + (t, 0) - p|^2 over pairs (q_i, p_i)."""
    qb, pb = q[:, :2].mean(0), p[:, :2].mean(0)
    a, b = q[:, :2] - qb, p[:, :2] - pb
    if fixed_yaw is None:
        yaw = float(np.arctan2(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])))
    else:
        yaw = fixed_yaw
    r2 = _rz(yaw)[:2, :2]
    ra = a @ r2.T
    num = np.sum(b * ra) + np.sum(q[:, 2] * p[:, 2])
    den = np.sum(a * a) + np.sum(q[:, 2] ** 2)
    s = float(np.clip(num / max(den, 1e-12), *s_bounds))
    t = pb - s * (r2 @ qb)
    return yaw, s, t


def fit_library_object(
    partial: np.ndarray,
    model_points: np.ndarray,
    model_normals: np.ndarray,
    view: _View,
    *,
    symmetry: int = 1,
    yaw_hypotheses: int = 24,
    keep_best: int = 3,
    coarse_iterations: int = 6,
    fine_iterations: int = 16,
    scale_bounds: tuple[float, float] = (0.5, 2.0),
    spill_weight: float = 30.0,
    initial_poses: Sequence[tuple[float, float, np.ndarray]] = (),
) -> ObjectFit:
    """Fit (yaw, s, t_xy) of a canonical model (``model_points`` (M, 3) with normals) to a
    partial cloud (N, 3) in the support frame (see the module docstring, step 3).

    ``initial_poses``: extra (yaw, scale, t_xy) starts (another backend's estimate).
    """
    from scipy.spatial import cKDTree

    n_yaw = 1 if symmetry == 0 else max(1, yaw_hypotheses // max(symmetry, 1))
    period = 2 * np.pi / max(symmetry, 1)
    continuous = symmetry == 0

    def run(yaw: float, s: float, t: np.ndarray, iters: int):
        rms = np.inf
        for _ in range(iters):
            r = _rz(yaw)
            xw = s * model_points @ r.T + np.array([t[0], t[1], 0.0])
            vis = view.visible(xw, model_normals @ r.T)
            if vis.sum() < 10:
                vis = np.ones(len(xw), dtype=bool)
            xv, nv = xw[vis], (model_normals @ r.T)[vis]
            d, idx = cKDTree(xv).query(partial)
            cut = max(float(np.quantile(d, 0.9)), 2e-3)
            keep = d <= cut
            # Point-to-plane: pair each data point with its foot on the matched point's tangent
            # plane, so the fit is not limited by the model's sampling density.
            x, n, p = xv[idx[keep]], nv[idx[keep]], partial[keep]
            foot = p - np.einsum("ij,ij->i", p - x, n)[:, None] * n
            q = ((foot - np.array([t[0], t[1], 0.0])) @ r) / s
            yaw, s, t = _solve_similarity_4dof(q, p, scale_bounds, yaw if continuous else None)
        r = _rz(yaw)
        xw = s * model_points @ r.T + np.array([t[0], t[1], 0.0])
        nw = model_normals @ r.T
        vis = view.visible(xw, nw)
        if vis.sum() < 10:
            vis = np.ones(len(xw), dtype=bool)
        d, idx = cKDTree(xw[vis]).query(partial)
        # Residual: point-to-plane near the surface (no sampling floor), point-to-point beyond.
        plane_d = np.abs(np.einsum("ij,ij->i", partial - xw[vis][idx], nw[vis][idx]))
        res = np.where(d <= 2 * spacing * s, plane_d, d)
        rms = float(np.sqrt(np.mean(np.minimum(res, np.quantile(res, 0.9)) ** 2)))
        spill = view.spill(xw[vis])
        return yaw, s, t, rms, spill, 1e3 * rms + spill_weight * spill

    spacing = float(np.median(cKDTree(model_points).query(model_points, k=2)[0][:, 1]))
    centre = np.median(partial[:, :2], axis=0)
    ext = np.ptp(model_points, axis=0)
    # An elongated object seen in part (occluded, or cut by the image border) may extend
    # either way from what is seen: also start shifted along its long axis.
    seen = float(np.ptp(partial[:, :2], axis=0).max())
    shift = max(0.0, (ext[0] - seen) / 2) if ext[0] > 1.5 * ext[1] else 0.0
    offsets = (0.0, shift, -shift) if shift > 0.01 else (0.0,)
    starts = []
    for k in range(n_yaw):
        yaw0 = k * period / n_yaw
        r = _rz(yaw0)
        xw = model_points @ r.T + np.array([centre[0], centre[1], 0.0])
        vis = view.visible(xw, model_normals @ r.T)
        # The visible side's centroid sits off the object's axis, towards the camera: correct for it.
        t0 = centre + (partial[:, :2].mean(0) - (xw[vis][:, :2].mean(0) if vis.any() else centre))
        for off in offsets:
            starts.append(run(yaw0, 1.0, t0 + off * r[:2, 0], coarse_iterations))
    for yaw0, s0, t0 in initial_poses:
        starts.append(run(float(yaw0), float(s0), np.asarray(t0, dtype=float), coarse_iterations))
    if logger.isEnabledFor(logging.DEBUG):
        logger.debug("fit starts (yaw deg, s, rms mm, spill, score): %s", [(round(np.degrees(x[0])), round(x[1], 3), round(1e3 * x[3], 2), round(x[4], 3), round(x[5], 2)) for x in starts])
    starts.sort(key=lambda x: x[-1])
    best = min((run(y, s, t, fine_iterations) for y, s, t, *_ in starts[:keep_best]), key=lambda x: x[-1])
    yaw, s, t, rms, spill, score = best
    return ObjectFit(float(np.mod(yaw, 2 * np.pi)), float(s), np.asarray(t, dtype=float), rms, spill, score, {})


def complete_partial_cloud(partial: np.ndarray, view_xy: np.ndarray, mode: str = "symmetric"):
    """Unknown category: a watertight hull of the partial cloud (N, 3) in the support frame.

    Returns (mesh in its canonical frame: xy bbox centred, resting on z = 0; (3,) offset of that
    frame's origin in the support frame).
    """
    import trimesh

    if mode not in ("symmetric", "convex"):
        raise PhotoError(f"completion: expected 'symmetric' or 'convex', got {mode!r}")
    pts = partial.copy()
    pts[:, 2] = np.maximum(pts[:, 2], 0.0)
    if mode == "symmetric":
        v = np.asarray(view_xy, dtype=float) / max(np.linalg.norm(view_xy), 1e-9)
        perp = np.array([-v[1], v[0]])
        along, across = pts[:, :2] @ v, pts[:, :2] @ perp
        # A back that is seen (a top face from above) already spans the depth: no mirror then.
        if np.ptp(along) < 0.8 * np.ptp(across):
            c = float(np.quantile(along, 0.98))
            mirrored = pts.copy()
            mirrored[:, :2] -= 2 * (along - c)[:, None] * v[None, :]
            pts = np.vstack([pts, mirrored])
    base = pts.copy()
    base[:, 2] = 0.0
    hull = trimesh.Trimesh(np.vstack([pts, base])).convex_hull
    lo, hi = hull.bounds
    offset = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 0.0])
    hull.apply_translation(-offset)
    if hull.volume <= 0 or not hull.is_watertight:
        raise PhotoError("completion: the partial cloud is degenerate (flat or too few points)")
    return hull, offset


def _color_name(rgb: np.ndarray, mask: np.ndarray) -> str:
    """The NAMED_COLORS word nearest the mask's bright pixels (shading darkens the rest)."""
    px = rgb[mask].astype(np.float64) / 255.0
    if not len(px):
        return ""
    lum = px.mean(1)
    bright = px[lum >= np.quantile(lum, 0.6)]
    c = np.median(bright, axis=0)
    names = list(NAMED_COLORS)
    ref = np.array([NAMED_COLORS[n][:3] for n in names])
    # Compare chromaticity and brightness separately: lighting scales brightness.
    dist = np.linalg.norm(ref / ref.sum(1, keepdims=True) - c / max(c.sum(), 1e-6), axis=1) * 3 + 0.5 * np.abs(ref.mean(1) - c.mean())
    return names[int(np.argmin(dist))]


class RGBDRecovery(SceneRecovery):
    """The ``rgbd-v1`` backend (module docstring). Deterministic given ``seed``.

    Args:
        yaw_hypotheses, keep_best, coarse_iterations, fine_iterations: the pose search.
        max_points: partial-cloud points kept per object (random subset, seeded).
        model_points: surface samples of the library model.
        table_points: table points used for the plane fit.
        mask_erode_px, mask_margin_px: erosion of object masks, dilation before taking table points.
        completion: "symmetric" or "convex" (unknown categories).
        mesh_dir: where completed hulls are written (default: the cache dir's ``recovered/``).
        top_height: table height of a world frame made from the plane (no camera pose).
        shape_samples: extra library variants (``sample_params``) tried per object.
        scene_id: id of the recovered scene.
    """

    name = "rgbd-v1"

    def __init__(
        self,
        *,
        yaw_hypotheses: int = 24,
        keep_best: int = 3,
        coarse_iterations: int = 6,
        fine_iterations: int = 16,
        max_points: int = 1500,
        model_points: int = 3000,
        table_points: int = 20000,
        mask_erode_px: int = 1,
        mask_margin_px: int = 3,
        completion: str = "symmetric",
        mesh_dir: str | None = None,
        top_height: float = DEFAULT_TOP_HEIGHT,
        shape_samples: int = 0,
        refine_support: bool = True,
        scene_id: str = "photo",
        seed: int = 0,
    ) -> None:
        if completion not in ("symmetric", "convex"):
            raise PhotoError(f"rgbd-v1: completion: expected 'symmetric' or 'convex', got {completion!r}")
        self.yaw_hypotheses, self.keep_best = yaw_hypotheses, keep_best
        self.coarse_iterations, self.fine_iterations = coarse_iterations, fine_iterations
        self.max_points, self.model_points, self.table_points = max_points, model_points, table_points
        self.mask_erode_px, self.mask_margin_px = mask_erode_px, mask_margin_px
        self.completion, self.mesh_dir, self.top_height = completion, mesh_dir, top_height
        self.shape_samples, self.refine_support, self.scene_id, self.seed = shape_samples, refine_support, scene_id, seed

    # -- steps ----------------------------------------------------------------------------
    def _check(self, photo: Photo) -> None:
        missing = [n for n, v in (("depth", photo.depth), ("masks", photo.masks)) if v is None]
        if missing:
            raise PhotoError(f"{photo.source}: rgbd-v1 needs {' and '.join(missing)} (use the models-v1 backend for a plain RGB photo)")

    def _world_frame(self, photo: Photo, K: np.ndarray, table_cam: np.ndarray, rng) -> tuple[RigidPose, SupportPlane, float]:
        """Camera-to-world pose, the plane in world coordinates, and the inlier distance used."""
        pose = photo.camera_pose
        up = np.array([0.0, 0.0, 1.0])
        pts = table_cam if pose is None else pose.apply(table_cam)
        if pose is None:
            up = np.array([0.0, -1.0, 0.0])  # image up
        if len(pts) < 50:
            raise PhotoError(f"{photo.source}: depth: only {len(pts)} table pixels outside the masks; the support plane needs more")
        if len(pts) > self.table_points:
            pts = pts[rng.choice(len(pts), self.table_points, replace=False)]
        coarse = fit_support_plane(pts, up=up, inlier_m=0.01, iterations=200, seed=self.seed)
        res = np.abs(coarse.signed_distance(pts))
        spread = 1.4826 * float(np.median(res[res < 0.02])) if np.any(res < 0.02) else 0.01
        inlier = float(np.clip(3 * spread, 2e-3, 2e-2))
        plane = fit_support_plane(pts, up=up, inlier_m=inlier, iterations=200, seed=self.seed)
        if pose is None:
            n, d = plane.normal, plane.offset
            if d < 0:  # the camera must be above the table
                n, d = -n, -d
            t_hit = -d / n[2] if n[2] < -1e-6 else None
            origin = np.array([0.0, 0.0, t_hit]) if t_hit and t_hit > 0 else -d * n
            x = np.array([1.0, 0.0, 0.0]) - n[0] * n
            x /= np.linalg.norm(x)
            rot = np.stack([x, np.cross(n, x), n])  # rows: world axes in camera coordinates
            pose = RigidPose(rot, -rot @ origin + np.array([0.0, 0.0, self.top_height]))
            nw = rot @ n
            plane = SupportPlane(nw, float(d - nw @ pose.translation))
        return pose, plane, inlier

    def recover_initial(self, photo: Photo, task_objects: Sequence[str] | None = None, *, clouds_cam: dict[int, np.ndarray] | None = None):
        """See :meth:`SceneRecovery.recover_initial`; ``clouds_cam`` {mask index: (N, 3) camera-frame
        points of the whole object} replaces the depth-derived partial clouds (the ``sam3d`` adapter)."""
        from scipy import ndimage

        self._check(photo)
        rng = np.random.default_rng(self.seed)
        K = photo.intrinsics_or_default()
        depth = photo.depth
        assert photo.masks is not None and depth is not None
        union = photo.masks.any(0)
        near_objects = ndimage.binary_dilation(union, iterations=self.mask_margin_px) if self.mask_margin_px else union
        table_cam, table_px = backproject(depth, K, ~near_objects)
        pose, plane, inlier = self._world_frame(photo, K, table_cam, rng)
        r_s = _rotation_from_z(plane.normal)
        c_s = -plane.offset * plane.normal
        to_s = lambda pw: (pw - c_s) @ r_s  # noqa: E731 - world -> support frame
        # x_cam = R_wc^T (R_s x_S + c_s - t_wc)
        A = pose.rotation_matrix.T @ r_s
        b = pose.rotation_matrix.T @ (c_s - pose.translation)
        free = (depth > 0) & ~near_objects
        ids = label_to_instance_ids(photo.labels)
        wanted = set(task_objects) if task_objects else None
        objects, fits = [], {}
        table_w = pose.apply(table_cam)
        table_in = np.abs(plane.signed_distance(table_w)) <= max(inlier, 5e-3)
        extent_pts = [table_w[table_in][:, :2]] if table_in.any() else []
        for i, (iid, obj_id) in enumerate(ids):
            label = photo.labels[i]
            if wanted is not None and not ({iid, label, obj_id} & wanted):
                continue
            mask = photo.masks[i]
            core = ndimage.binary_erosion(mask, iterations=self.mask_erode_px) if self.mask_erode_px else mask
            if core.sum() < 0.5 * mask.sum():  # a thin object (a spoon handle): erosion would erase it
                core = mask
            pc = clouds_cam[i] if clouds_cam is not None and i in clouds_cam else backproject(depth, K, core)[0]
            if len(pc) < 20:
                raise PhotoError(f"{photo.source}: masks[{i}] ({label}): only {len(pc)} pixels with depth; cannot recover the object")
            ps = to_s(pose.apply(pc))
            ps = ps[ps[:, 2] > -0.01]
            if len(ps) > self.max_points:
                ps = ps[rng.choice(len(ps), self.max_points, replace=False)]
            rows, cols = np.nonzero(mask)
            bbox_px = max(np.ptp(rows), np.ptp(cols), 1)
            view = _View(K, A, b, r_s.T @ (pose.translation - c_s), free, depth, cell_px=max(1.0, bbox_px / 40.0),
                         full_cloud=clouds_cam is not None and i in clouds_cam)
            color = _color_name(photo.rgb, mask)
            if obj_id is not None:
                so, info = self._fit_known(obj_id, ps, view, rng)
                rot = r_s @ _rz(so.yaw)
                t = c_s + r_s @ np.array([so.t_xy[0], so.t_xy[1], 0.0])
                sobj = SceneObject(iid, obj_id, SimilarityTransform(rot, t, so.scale), params=so.params, color=color, attributes={"label": label})
            else:
                sobj, info = self._complete_unknown(iid, ps, view, r_s, c_s, color, label)
            objects.append(sobj)
            fits[iid] = {"label": label, "points": int(len(ps)), **info}
            lo_hi = sobj.pose.apply(np.array([[0.0, 0.0, 0.0]]))[:, :2]
            extent_pts.append(lo_hi)
        support = self._support(plane, extent_pts, objects)
        h, w = depth.shape
        camera = Camera(w, h, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), pose)
        scene = Scene(self.scene_id, support, tuple(objects), camera, (), f"recovered from {photo.source} by rgbd-v1")
        return scene, plane, fits

    def _fit_known(self, obj_id: str, ps: np.ndarray, view: _View, rng) -> tuple[ObjectFit, dict]:
        from photohoi_bench.objects import build_object, get_object

        variants = [{}] + [get_object(obj_id).sample_params(rng) for _ in range(self.shape_samples)]
        best = None
        for params in variants:
            geom = build_object(obj_id, params)
            pts, faces = _sample(geom.mesh, self.model_points, self.seed)
            normals = np.asarray(geom.mesh.face_normals)[faces]
            fit = fit_library_object(
                ps, pts, normals, view, symmetry=rotational_symmetry(obj_id) if not obj_id.startswith("mesh:") else 1,
                yaw_hypotheses=self.yaw_hypotheses, keep_best=self.keep_best,
                coarse_iterations=self.coarse_iterations, fine_iterations=self.fine_iterations,
            )
            fit = ObjectFit(fit.yaw, fit.scale, fit.t_xy, fit.rms_m, fit.spill, fit.score, dict(params))
            if best is None or fit.score < best.score:
                best = fit
        assert best is not None
        return best, {"method": "library-fit", "object_id": obj_id, "rms_mm": 1e3 * best.rms_m, "spill": best.spill, "scale": best.scale}

    def _complete_unknown(self, iid, ps, view: _View, r_s, c_s, color, label):
        import trimesh

        from photohoi_bench.core.cache import default_cache_dir

        view_xy = ps[:, :2].mean(0) - view.center_S[:2]
        mesh, offset = complete_partial_cloud(ps, view_xy, self.completion)
        folder = Path(self.mesh_dir) if self.mesh_dir else default_cache_dir() / "recovered"
        folder.mkdir(parents=True, exist_ok=True)
        digest = hashlib.sha256(np.ascontiguousarray(mesh.vertices).tobytes()).hexdigest()[:16]
        path = folder / f"{iid}-{digest}.ply"
        if not path.exists():
            trimesh.Trimesh(mesh.vertices, mesh.faces).export(path)
        t = c_s + r_s @ offset
        sobj = SceneObject(iid, f"mesh:{path}", SimilarityTransform(r_s, t, 1.0), color=color, attributes={"label": label})
        logger.info("rgbd-v1: %s (%r) is no library category; %s completion -> %s", iid, label, self.completion, path)
        return sobj, {"method": f"{self.completion}-hull", "object_id": sobj.object_id, "volume_cm3": 1e6 * float(mesh.volume)}

    def _support(self, plane: SupportPlane, extent_pts: list[np.ndarray], objects: list[SceneObject]) -> SupportSurface:
        from photohoi_bench.recover.scene_files import scene_object_mesh

        pts = [p for p in extent_pts if len(p)]
        for o in objects:
            pts.append(np.asarray(scene_object_mesh(o).bounds)[:, :2])
        allp = np.vstack(pts)
        lo, hi = np.quantile(allp, 0.005, axis=0), np.quantile(allp, 0.995, axis=0)
        for o in objects:  # the footprint of every object lies on the table
            bb = np.asarray(scene_object_mesh(o).bounds)[:, :2]
            lo, hi = np.minimum(lo, bb[0]), np.maximum(hi, bb[1])
        lo, hi = lo - 0.02, hi + 0.02
        centre = (lo + hi) / 2
        n = plane.normal
        top = float((-plane.offset - n[0] * centre[0] - n[1] * centre[1]) / n[2])
        return SupportSurface("table", centre, hi - lo, top, 0.04, n / np.linalg.norm(n))


def _sample(mesh, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    pts, faces = trimesh.sample.sample_surface(mesh, count, seed=seed)
    return np.asarray(pts), np.asarray(faces)
