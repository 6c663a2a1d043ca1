"""Signed distance grids of watertight meshes, cached on disk.

:class:`SDFGrid` samples the signed distance (metres, negative inside) of a watertight mesh on a
regular grid: ``values[i, j, k]`` is the SDF at ``origin + pitch * (i, j, k)``. Queries
interpolate trilinearly (numpy, or torch and differentiable w.r.t. the points).

How the grid is computed (:func:`build_sdf`):

- **Sign**: ray-parity inside test (embree through trimesh when available) along three fixed,
  non-axis-aligned rays per point; points where the three disagree (a ray grazing an edge or
  vertex) are decided by the exact generalised winding number (solid angles), so the sign is
  robust for any watertight mesh.
- **Distance**: exact point-to-triangle distance for every grid point within ``3 * pitch`` of
  the surface (candidates from a KD-tree bound, so no triangle is missed). Farther points use
  the distance to the nearest of dense surface samples (spacing <= ``pitch / 2`` on every
  triangle); that value is never below the true distance and exceeds it by at most the sample
  spacing, in practice by about ``spacing^2 / (2 d)`` < ``pitch / 24``.
- Outside the grid box, queries return the value at the nearest grid point plus the distance to
  it (an upper bound of the true SDF, continuous, with gradient pointing away from the box).

Cache: ``<cache dir>/sdf/<key>.npz`` with key = mesh digest + pitch + padding + format version.
"""

from __future__ import annotations

import contextlib
import logging
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from photohoi_bench.core.cache import cache_key, resolve_cache_dir
from photohoi_bench.core.errors import MeshError
from photohoi_bench.geometry.mesh_io import is_watertight, mesh_digest

if TYPE_CHECKING:  # torch is imported lazily: numpy-only users do not pay for it
    import torch

logger = logging.getLogger(__name__)

__all__ = [
    "SDFGrid",
    "build_sdf",
    "compute_sdf",
    "inside_mesh",
    "winding_number",
    "point_triangle_distance",
    "sdf_query_torch",
]

_FORMAT_VERSION = 1
_EXACT_BAND_PITCHES = 3.0
_MID_RANGE = 2.0  # fine samples up to this many exact bands (6 pitches)
DEFAULT_MAX_CELLS = 256**3


@dataclass(frozen=True, eq=False)
class SDFGrid:
    """A signed distance grid (metres, negative inside).

    Attributes:
        origin: (3,) float64, world position of grid point (0, 0, 0).
        pitch: grid spacing in metres.
        values: (Nx, Ny, Nz) float32, SDF at ``origin + pitch * (i, j, k)``.
    """

    origin: np.ndarray
    pitch: float
    values: np.ndarray

    def __post_init__(self) -> None:
        origin = np.asarray(self.origin, dtype=np.float64).reshape(3)
        values = np.asarray(self.values, dtype=np.float32)
        if values.ndim != 3 or min(values.shape) < 2:
            raise ValueError(f"SDFGrid.values must be (Nx, Ny, Nz) with N >= 2, got {values.shape}")
        if not (np.isfinite(self.pitch) and self.pitch > 0):
            raise ValueError(f"SDFGrid.pitch must be positive, got {self.pitch}")
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "pitch", float(self.pitch))

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(n) for n in self.values.shape)  # type: ignore[return-value]

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) world coordinates of the first and last grid points."""
        return np.stack([self.origin, self.origin + self.pitch * (np.array(self.shape) - 1)])

    def grid_points(self) -> np.ndarray:
        """(Nx, Ny, Nz, 3) world positions of all grid points."""
        axes = [self.origin[d] + self.pitch * np.arange(n) for d, n in enumerate(self.shape)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)

    # -- numpy queries -------------------------------------------------------------------------

    def _cells(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        p = np.asarray(points, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"points must be (N, 3), got {p.shape}")
        hi = np.array(self.shape, dtype=np.float64) - 1
        u = (p - self.origin) / self.pitch
        uc = np.clip(u, 0.0, hi)
        i0 = np.minimum(np.floor(uc).astype(np.int64), np.array(self.shape) - 2)
        t = uc - i0
        outside = (u - uc) * self.pitch  # offset from the clamped point, zero inside the box
        return i0, t, outside, u

    def _corners(self, i0: np.ndarray) -> np.ndarray:
        """(N, 2, 2, 2) values at the 8 corners of each point's cell."""
        v = self.values
        i, j, k = i0[:, 0], i0[:, 1], i0[:, 2]
        c = np.empty((len(i0), 2, 2, 2), dtype=np.float64)
        for a in (0, 1):
            for b in (0, 1):
                for d in (0, 1):
                    c[:, a, b, d] = v[i + a, j + b, k + d]
        return c

    def query(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (N,) float64 at points (N, 3), trilinear inside the grid box."""
        i0, t, outside, _ = self._cells(points)
        c = self._corners(i0)
        tx, ty, tz = t[:, 0, None, None], t[:, 1, None], t[:, 2]
        cx = c[:, 0] * (1 - tx) + c[:, 1] * tx  # (N, 2, 2)
        cy = cx[:, 0] * (1 - ty) + cx[:, 1] * ty  # (N, 2)
        val = cy[:, 0] * (1 - tz) + cy[:, 1] * tz
        return val + np.linalg.norm(outside, axis=1)

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """Gradient (N, 3) of :meth:`query` (1/m * m = unitless), exact for the interpolant."""
        i0, t, outside, _ = self._cells(points)
        c = self._corners(i0)
        tx, ty, tz = t[:, 0], t[:, 1], t[:, 2]

        def lerp(a: np.ndarray, b: np.ndarray, s: np.ndarray) -> np.ndarray:
            return a * (1 - s) + b * s

        # derivatives of the trilinear form along each axis, per unit of grid index
        dx = lerp(lerp(c[:, 1, 0, 0] - c[:, 0, 0, 0], c[:, 1, 0, 1] - c[:, 0, 0, 1], tz),
                  lerp(c[:, 1, 1, 0] - c[:, 0, 1, 0], c[:, 1, 1, 1] - c[:, 0, 1, 1], tz), ty)
        dy = lerp(lerp(c[:, 0, 1, 0] - c[:, 0, 0, 0], c[:, 0, 1, 1] - c[:, 0, 0, 1], tz),
                  lerp(c[:, 1, 1, 0] - c[:, 1, 0, 0], c[:, 1, 1, 1] - c[:, 1, 0, 1], tz), tx)
        dz = lerp(lerp(c[:, 0, 0, 1] - c[:, 0, 0, 0], c[:, 0, 1, 1] - c[:, 0, 1, 0], ty),
                  lerp(c[:, 1, 0, 1] - c[:, 1, 0, 0], c[:, 1, 1, 1] - c[:, 1, 1, 0], ty), tx)
        g = np.stack([dx, dy, dz], axis=1) / self.pitch
        # clamped axes do not vary with the point; the outside term takes over there
        g[outside != 0] = 0.0
        dist = np.linalg.norm(outside, axis=1)
        out = dist > 0
        g[out] += outside[out] / dist[out, None]
        return g

    def normals(self, points: np.ndarray) -> np.ndarray:
        """Unit outward normals (N, 3): normalised :meth:`gradient` (zero where it vanishes)."""
        g = self.gradient(points)
        n = np.linalg.norm(g, axis=1, keepdims=True)
        return np.divide(g, n, out=np.zeros_like(g), where=n > 0)

    # -- torch ---------------------------------------------------------------------------------

    def torch_buffers(
        self, device: "torch.device | str | None" = None, dtype: "torch.dtype | None" = None
    ) -> tuple["torch.Tensor", "torch.Tensor"]:
        """(values (Nx, Ny, Nz), origin (3,)) as tensors, to reuse across :func:`sdf_query_torch`."""
        import torch

        dtype = dtype or torch.float32
        values = torch.as_tensor(self.values).to(device=device, dtype=dtype)
        origin = torch.as_tensor(self.origin).to(device=device, dtype=dtype)
        return values, origin

    def query_torch(self, points: "torch.Tensor") -> "torch.Tensor":
        """Signed distance (..., ) at points (..., 3); differentiable w.r.t. ``points``."""
        values, origin = self.torch_buffers(points.device, points.dtype)
        return sdf_query_torch(values, origin, self.pitch, points)

    # -- files ---------------------------------------------------------------------------------

    def save(self, path: str | os.PathLike) -> None:
        """Write to an NPZ file atomically (origin, pitch, values, format)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(
                    fh,
                    origin=self.origin,
                    pitch=np.float64(self.pitch),
                    values=self.values,
                    format=np.int64(_FORMAT_VERSION),
                )
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise

    @classmethod
    def load(cls, path: str | os.PathLike) -> "SDFGrid":
        """Read a grid written by :meth:`save`."""
        try:
            with np.load(path, allow_pickle=False) as data:
                fmt = int(data["format"])
                if fmt != _FORMAT_VERSION:
                    raise ValueError(f"format {fmt}, expected {_FORMAT_VERSION}")
                return cls(origin=data["origin"], pitch=float(data["pitch"]), values=data["values"])
        except (OSError, KeyError, ValueError) as exc:
            raise MeshError(f"{path}: not a valid SDF grid file ({exc})") from exc


def sdf_query_torch(
    values: "torch.Tensor", origin: "torch.Tensor", pitch: float, points: "torch.Tensor"
) -> "torch.Tensor":
    """Trilinear SDF lookup, the torch twin of :meth:`SDFGrid.query`.

    Args:
        values: (Nx, Ny, Nz) grid values.
        origin: (3,) world position of grid point (0, 0, 0).
        pitch: grid spacing (m).
        points: (..., 3) query points, same dtype/device as ``values``.

    Returns:
        (...,) signed distances; gradients flow to ``points`` (not through the cell index).
    """
    import torch

    shape = points.shape[:-1]
    p = points.reshape(-1, 3)
    n = torch.tensor(values.shape, device=p.device)
    hi = (n - 1).to(p.dtype)
    u = (p - origin) / pitch
    uc = torch.minimum(torch.maximum(u, torch.zeros_like(u)), hi)
    i0 = torch.minimum(torch.floor(uc.detach()).long(), n - 2)
    t = uc - i0.to(p.dtype)
    nx, ny, nz = values.shape
    flat = values.reshape(-1)
    ix, iy, iz = i0[:, 0], i0[:, 1], i0[:, 2]

    def at(a: int, b: int, d: int) -> "torch.Tensor":
        return flat[((ix + a) * ny + (iy + b)) * nz + (iz + d)]

    tx, ty, tz = t[:, 0], t[:, 1], t[:, 2]
    c00 = at(0, 0, 0) * (1 - tx) + at(1, 0, 0) * tx
    c01 = at(0, 0, 1) * (1 - tx) + at(1, 0, 1) * tx
    c10 = at(0, 1, 0) * (1 - tx) + at(1, 1, 0) * tx
    c11 = at(0, 1, 1) * (1 - tx) + at(1, 1, 1) * tx
    c0 = c00 * (1 - ty) + c10 * ty
    c1 = c01 * (1 - ty) + c11 * ty
    val = c0 * (1 - tz) + c1 * tz
    off = (u - uc) * pitch
    d2 = (off * off).sum(dim=1)
    # sqrt has an infinite derivative at 0: only take it where the point is outside the box
    tiny = torch.finfo(p.dtype).tiny
    dist = torch.where(d2 > 0, torch.sqrt(torch.clamp(d2, min=tiny)), torch.zeros_like(d2))
    return (val + dist).reshape(shape)


# ----------------------------------------------------------------------------------------------
# exact geometry
# ----------------------------------------------------------------------------------------------


def point_triangle_distance(
    p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
) -> np.ndarray:
    """Exact Euclidean distance (M,) from points p (M, 3) to triangles (a, b, c), each (M, 3).

    Voronoi-region classification (Ericson, Real-Time Collision Detection, 5.1.5), vectorised.
    Degenerate triangles fall back to the nearest vertex/edge.
    """
    ab, ac, ap = b - a, c - a, p - a
    d1 = np.einsum("ij,ij->i", ab, ap)
    d2 = np.einsum("ij,ij->i", ac, ap)
    bp = p - b
    d3 = np.einsum("ij,ij->i", ab, bp)
    d4 = np.einsum("ij,ij->i", ac, bp)
    cp = p - c
    d5 = np.einsum("ij,ij->i", ab, cp)
    d6 = np.einsum("ij,ij->i", ac, cp)
    vc = d1 * d4 - d3 * d2
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4

    def safe(num: np.ndarray, den: np.ndarray) -> np.ndarray:
        return np.divide(num, den, out=np.zeros_like(num), where=den != 0)

    cond = [
        (d1 <= 0) & (d2 <= 0),
        (d3 >= 0) & (d4 <= d3),
        (vc <= 0) & (d1 >= 0) & (d3 <= 0),
        (d6 >= 0) & (d5 <= d6),
        (vb <= 0) & (d2 >= 0) & (d6 <= 0),
        (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),
    ]
    v_ab = safe(d1, d1 - d3)[:, None]
    w_ac = safe(d2, d2 - d6)[:, None]
    w_bc = safe(d4 - d3, (d4 - d3) + (d5 - d6))[:, None]
    denom = va + vb + vc
    v = safe(vb, denom)[:, None]
    w = safe(vc, denom)[:, None]
    choices = [a, b, a + v_ab * ab, c, a + w_ac * ac, b + w_bc * (c - b)]
    q = a + ab * v + ac * w
    for cnd, ch in zip(reversed(cond), reversed(choices)):
        q = np.where(cnd[:, None], ch, q)
    dist = np.linalg.norm(p - q, axis=1)
    # a zero-area triangle reaching the interior branch: use its vertices instead
    degen = (denom == 0) & ~np.any(np.stack(cond), axis=0)
    if degen.any():
        dv = np.stack([np.linalg.norm(p - x, axis=1) for x in (a, b, c)], axis=1)
        dist[degen] = dv[degen].min(axis=1)
    return dist


def winding_number(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Generalised winding number (N,) of points (N, 3) w.r.t. triangles (F, 3).

    ~1 inside, ~0 outside a closed outward-oriented surface (Van Oosterom-Strackee solid angle).
    Costs O(N F): meant for the few points a ray test cannot decide.
    """
    points = np.asarray(points, dtype=np.float64)
    out = np.zeros(len(points))
    tri = vertices[faces]  # (F, 3, 3)
    chunk = max(1, int(4e6 // max(len(faces), 1)))
    for s in range(0, len(points), chunk):
        r = tri[None, :, :, :] - points[s : s + chunk, None, None, :]  # (n, F, 3, 3)
        a, b, c = r[:, :, 0], r[:, :, 1], r[:, :, 2]
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        det = np.einsum("nfi,nfi->nf", a, np.cross(b, c))
        den = (
            la * lb * lc
            + np.einsum("nfi,nfi->nf", a, b) * lc
            + np.einsum("nfi,nfi->nf", b, c) * la
            + np.einsum("nfi,nfi->nf", c, a) * lb
        )
        out[s : s + chunk] = np.arctan2(det, den).sum(axis=1) / (2 * np.pi)
    return out


_RAY_DIRECTIONS = np.array(
    [
        [0.4395064455, 0.617598629942, 0.652231566745],
        [-0.7071067812, 0.1414213562, 0.6928203230],
        [0.2672612419, -0.8017837257, -0.5345224838],
    ]
)


def inside_mesh(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Robust inside test (N,) bool for a watertight mesh: 3-ray parity vote + winding number."""
    points = np.asarray(points, dtype=np.float64)
    result = np.zeros(len(points), dtype=bool)
    lo, hi = mesh.bounds
    cand = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1))
    if len(cand) == 0:
        return result
    p = points[cand]
    votes = np.zeros((len(cand), len(_RAY_DIRECTIONS)), dtype=bool)
    for k, d in enumerate(_RAY_DIRECTIONS):
        d = d / np.linalg.norm(d)
        _, ray_idx, _ = mesh.ray.intersects_location(
            p, np.tile(d, (len(p), 1)), multiple_hits=True
        )
        votes[:, k] = np.bincount(ray_idx, minlength=len(p)) % 2 == 1
    unanimous = votes.all(axis=1) | (~votes).all(axis=1)
    inside = votes[:, 0].copy()
    undecided = np.flatnonzero(~unanimous)
    if len(undecided):
        w = winding_number(np.asarray(mesh.vertices), np.asarray(mesh.faces), p[undecided])
        inside[undecided] = w > 0.5
    result[cand] = inside
    return result


def _surface_samples(
    vertices: np.ndarray, faces: np.ndarray, spacing: float
) -> tuple[np.ndarray, float]:
    """Points (S, 3) on every triangle on a barycentric lattice with edge spacing <= ``spacing``.

    Also returns the covering radius bound h: every surface point is within h of a sample
    (a lattice sub-triangle with longest edge e keeps all its points within e / sqrt(3) of a
    corner). Exact duplicates (shared vertices/edges) are removed: they stall KD-trees.
    """
    tri = vertices[faces]
    edge = np.max(np.linalg.norm(tri[:, [1, 2, 0]] - tri, axis=2), axis=1)
    n_sub = np.maximum(1, np.ceil(edge / spacing).astype(np.int64))
    h = float(np.max(edge / n_sub)) / np.sqrt(3.0)
    out = [vertices]
    for n in np.unique(n_sub):
        if n == 1:
            continue  # corners only: already in `vertices`
        sel = tri[n_sub == n]
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        mask = (i + j) <= n
        bi, bj = i[mask] / n, j[mask] / n
        bary = np.stack([1 - bi - bj, bi, bj], axis=1)  # (k, 3)
        out.append(np.einsum("kc,fcd->fkd", bary, sel).reshape(-1, 3))
    return np.unique(np.vstack(out), axis=0), h


def _unsigned_distance(
    mesh: trimesh.Trimesh, points: np.ndarray, spacing: float, band: float
) -> np.ndarray:
    """Unsigned distance (N,) to the surface: exact within ``band``, sample-based beyond.

    Two sample levels keep the KD-tree queries cheap (nearest-neighbour search on surface samples
    slows down with the distance to the surface): every point is first measured against coarse
    samples (spacing ``4 * spacing``); points that may lie within ``_MID_RANGE * band`` are
    re-measured against fine samples (``spacing``); points within ``band`` get the exact
    point-triangle distance.
    """
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    coarse_samples, h_coarse = _surface_samples(vertices, faces, 4.0 * spacing)
    d_ub, _ = cKDTree(coarse_samples).query(points, workers=-1)
    # every surface point is within h_coarse of a coarse sample: d_true >= d_ub - h_coarse
    reach = _MID_RANGE * band
    mid = np.flatnonzero(d_ub - h_coarse <= reach)
    h_fine = h_coarse
    if len(mid):
        fine_samples, h_fine = _surface_samples(vertices, faces, spacing)
        # the bound stops the search early for points that turn out farther than `reach`
        d_fine, _ = cKDTree(fine_samples).query(
            points[mid], workers=-1, distance_upper_bound=reach + spacing
        )
        d_ub[mid] = np.minimum(d_ub[mid], d_fine)
    # d_true >= d_ub - h_fine: this catches every point whose true distance is within band
    near = np.flatnonzero(d_ub - h_fine <= band)
    if len(near) == 0:
        return d_ub
    # long triangles (flat box sides) would inflate every candidate ball: split them; the
    # distance to the surface is unchanged since the split triangles cover the same set
    edges = np.linalg.norm(vertices[faces[:, [1, 2, 0]]] - vertices[faces], axis=2)
    max_edge = max(band / 3.0, 2.0 * float(np.median(edges)))
    if edges.max() > max_edge:
        vertices, faces = trimesh.remesh.subdivide_to_size(vertices, faces, max_edge=max_edge)
    tri = vertices[faces]
    centroid = tri.mean(axis=1)
    radius = np.max(np.linalg.norm(tri - centroid[:, None], axis=2), axis=1)
    r_max = float(radius.max())
    tree = cKDTree(centroid)
    exact = d_ub.copy()
    chunk = 20000
    for s in range(0, len(near), chunk):
        idx = near[s : s + chunk]
        # any triangle closer than d_ub has its centroid within d_ub + r_max
        cands = tree.query_ball_point(points[idx], d_ub[idx] + r_max + 1e-12, workers=-1)
        lens = np.fromiter((len(c) for c in cands), dtype=np.int64, count=len(cands))
        if lens.sum() == 0:
            continue
        tri_ids = np.fromiter((t for c in cands for t in c), dtype=np.int64, count=int(lens.sum()))
        pt_ids = np.repeat(np.arange(len(idx)), lens)
        # drop triangles whose bounding sphere is already farther than the upper bound
        gap = np.linalg.norm(points[idx][pt_ids] - centroid[tri_ids], axis=1) - radius[tri_ids]
        ok = gap <= d_ub[idx][pt_ids] + 1e-12
        tri_ids, pt_ids = tri_ids[ok], pt_ids[ok]
        d = point_triangle_distance(
            points[idx][pt_ids], tri[tri_ids, 0], tri[tri_ids, 1], tri[tri_ids, 2]
        )
        best = np.full(len(idx), np.inf)
        np.minimum.at(best, pt_ids, d)
        exact[idx] = np.minimum(exact[idx], best)
    return exact


def compute_sdf(
    mesh: trimesh.Trimesh, points: np.ndarray, *, spacing: float, band: float
) -> np.ndarray:
    """Signed distance (N,) of points (N, 3) to a watertight mesh (see the module docstring)."""
    d = _unsigned_distance(mesh, np.asarray(points, dtype=np.float64), spacing, band)
    inside = inside_mesh(mesh, points)
    return np.where(inside, -d, d)


def build_sdf(
    mesh: trimesh.Trimesh,
    *,
    pitch: float,
    padding: float | None = None,
    cache_dir: str | os.PathLike | None = None,
    use_cache: bool = True,
    max_cells: int = DEFAULT_MAX_CELLS,
    name: str = "<mesh>",
) -> SDFGrid:
    """Signed distance grid of a watertight mesh, cached on disk.

    Args:
        mesh: watertight, outward-oriented mesh (metres).
        pitch: grid spacing (m), e.g. 0.002.
        padding: margin (m) added around the mesh bbox on every side; default ``3 * pitch``.
        cache_dir: cache root (default ``$PHOTOHOI_CACHE_DIR`` or ``~/.cache/photohoi-bench``).
        use_cache: read and write the cache.
        max_cells: refuse grids with more points than this (memory guard).
        name: used in error messages.

    Raises:
        MeshError: the mesh is not watertight, or the grid would exceed ``max_cells``.
    """
    if not (np.isfinite(pitch) and pitch > 0):
        raise ValueError(f"pitch must be a positive length in metres, got {pitch}")
    padding = 3.0 * pitch if padding is None else float(padding)
    if padding < 0:
        raise ValueError(f"padding must be >= 0, got {padding}")
    if not is_watertight(np.asarray(mesh.faces)):
        raise MeshError(f"{name}: an SDF needs a watertight mesh (repair it first)")
    lo, hi = np.asarray(mesh.bounds, dtype=np.float64)
    origin = lo - padding
    shape = np.ceil((hi - lo + 2 * padding) / pitch).astype(np.int64) + 1
    shape = np.maximum(shape, 2)
    n_cells = int(np.prod(shape))
    if n_cells > max_cells:
        raise MeshError(
            f"{name}: SDF grid of {tuple(shape.tolist())} = {n_cells} points at pitch {pitch} m "
            f"exceeds max_cells={max_cells}; use a coarser pitch"
        )
    key = cache_key(
        mesh_digest(mesh),
        {"kind": "sdf", "format": _FORMAT_VERSION, "pitch": float(pitch), "padding": padding},
    )
    path = resolve_cache_dir(cache_dir) / "sdf" / f"{key}.npz" if use_cache else None
    if path is not None and path.exists():
        try:
            grid = SDFGrid.load(path)
            logger.debug("sdf cache hit %s", path)
            return grid
        except MeshError as exc:
            logger.warning("ignoring unreadable cache entry %s: %s", path, exc)

    grid = SDFGrid(origin=origin, pitch=pitch, values=np.zeros(tuple(shape), dtype=np.float32))
    pts = grid.grid_points().reshape(-1, 3)
    values = compute_sdf(mesh, pts, spacing=0.5 * pitch, band=_EXACT_BAND_PITCHES * pitch)
    grid = SDFGrid(origin=origin, pitch=pitch, values=values.reshape(tuple(shape)).astype(np.float32))
    if path is not None:
        grid.save(path)
    return grid
