"""Signed distance grids of watertight meshes, cached on disk.

:class:`SDFGrid` samples the signed distance (metres, negative inside) of a watertight mesh on a
regular grid: ``values[i, j, k]`` is the SDF at ``origin + pitch * (i, j, k)``. Queries
interpolate trilinearly (numpy, or torch and differentiable w.r.t. the points).

How the grid is computed (:func:`build_sdf`, :func:`compute_sdf`; algorithm version
:data:`SDF_ALGORITHM_VERSION`, part of the cache key):

- **Distance within the band** (``3 * pitch``): exact point-to-triangle distances. Each triangle
  visits only the grid points of its own bounding box grown by the band (cost ~ surface area x
  band / pitch^3, whatever the triangles' shapes: a sliver costs what its area does), and only
  candidates whose plane and bounding sphere are nearer than the point's current upper bound are
  measured. Version 1 laid surface samples per triangle by its longest edge instead, which gave a
  low-poly bin's 904 triangles (many slivers) 5.6 million samples and took ~10 min at 2 mm.
- **Distance beyond the band**: the exact distance to a triangle found by propagation, never below
  the true distance: the triangle nearest to the nearest in-band grid point (Euclidean distance
  transform), improved by those of the 6 grid neighbours, then by a descent over triangles that
  share a vertex while one is nearer. Measured against brute force (every triangle) on 1,500
  far grid points of the mug at 2 mm: max error 0 (`python -m photohoi_bench.geometry.benchmark`).
- **Sign**: ray parity along the grid lines themselves (one ray per line along x, y and z, offset
  off the grid by a sub-micrometre generic amount so that no line runs inside an axis-aligned
  face); points where the three parities disagree are decided by the exact generalised winding
  number (solid angles), except points on the surface itself, where either sign is right.
- Outside the grid box, queries return the value at the nearest grid point plus the distance to
  it (an upper bound of the true SDF, continuous, with gradient pointing away from the box).

Cache: ``<cache dir>/sdf/<key>.npz`` with key = mesh digest + pitch + padding + file format +
algorithm version (docs/caches.md).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import logging
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import trimesh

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
#: the algorithm, part of the cache key: 1 = per-triangle lattice samples (superseded, slow on
#: low-poly shapes), 2 = per-triangle index boxes + area-uniform far samples (see the docstring)
SDF_ALGORITHM_VERSION = 2
_EXACT_BAND_PITCHES = 3.0
#: candidate (point, triangle) pairs per vectorised chunk (memory ~ 200 B per pair)
_PAIR_CHUNK = 2_000_000
#: slack on the index-box bounds (in pitches) against rounding
_INDEX_EPS = 1e-9
#: generic sub-micrometre offset of the parity lines off the grid, in pitches (per axis)
_LINE_OFFSET = np.array([3.1415926e-3, 2.7182818e-3, 1.4142135e-3])
#: most steps of the far points' descent over edge-adjacent triangles
_DESCENT_STEPS = 16
#: a grid point this close to the surface (in pitches) takes the majority sign without a winding number
_ON_SURFACE_PITCHES = 1e-6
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


@functools.lru_cache(maxsize=32)
def _corner_offsets(ny: int, nz: int, device) -> "torch.Tensor":
    """(8,) flat-index offsets of a cell's corners (a, b, d) in {0, 1}^3, in the order 4a + 2b + d."""
    import torch

    return torch.tensor([(a * ny + b) * nz + d for a in (0, 1) for b in (0, 1) for d in (0, 1)], device=device)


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
    # the eight corners in one gather (indices exact in int64; one index_select, not eight indexings)
    corners = flat.index_select(0, (((ix * ny + iy) * nz + iz)[:, None] + _corner_offsets(ny, nz, p.device)).reshape(-1)
                                ).reshape(-1, 8)  # (N, 8)

    def at(a: int, b: int, d: int) -> "torch.Tensor":
        return corners[:, 4 * a + 2 * b + d]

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

    The nearer of the projection onto the plane (when it falls inside the triangle) and the
    three edges; degenerate triangles (a point, a segment) reduce to their edges.
    """
    tri = np.stack([np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64),
                    np.asarray(c, dtype=np.float64)], axis=1)
    return _distance_to(_Triangles.of(tri), np.asarray(p, dtype=np.float64), np.arange(len(tri)))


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


def _grid_axes(origin: np.ndarray, pitch: float, shape: tuple[int, int, int]) -> list[np.ndarray]:
    return [origin[d] + pitch * np.arange(n) for d, n in enumerate(shape)]


def _split_long_triangles(vertices: np.ndarray, faces: np.ndarray, band: float) -> tuple[np.ndarray, np.ndarray]:
    """Long triangles (flat box sides) would give large index boxes: split them; the distance to
    the surface is unchanged since the split triangles cover the same set."""
    edges = np.linalg.norm(vertices[faces[:, [1, 2, 0]]] - vertices[faces], axis=2)
    max_edge = max(4.0 * band, 2.0 * float(np.median(edges)))
    if edges.max() > max_edge:
        vertices, faces = trimesh.remesh.subdivide_to_size(vertices, faces, max_edge=max_edge)
    return vertices, faces


@dataclass(frozen=True)
class _Triangles:
    """Per-triangle constants of :func:`_distance_to` (T triangles).

    Attributes:
        a, ab, ac: (T, 3) first vertex and the edges from it.
        d00, d01, d11: (T,) ab.ab, ab.ac, ac.ac.
        den: (T,) d00 d11 - d01^2 (zero for a degenerate triangle).
    """

    a: np.ndarray
    ab: np.ndarray
    ac: np.ndarray
    d00: np.ndarray
    d01: np.ndarray
    d11: np.ndarray
    den: np.ndarray

    @classmethod
    def of(cls, tri: np.ndarray) -> "_Triangles":
        a, ab, ac = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        d00, d01, d11 = (np.einsum("ij,ij->i", x, y) for x, y in ((ab, ab), (ab, ac), (ac, ac)))
        return cls(a, ab, ac, d00, d01, d11, d00 * d11 - d01 * d01)


def _distance_to(t: _Triangles, p: np.ndarray, tid: np.ndarray) -> np.ndarray:
    """Exact distance (M,) from points p (M, 3) to triangles ``tid`` (M,) of ``t``.

    One (M, 3) difference and three dot products per pair, the rest scalar: the nearer of the
    projection onto the plane (when it falls inside) and the three edges (each clamped to its
    segment). Squared distances are expanded in dot products, which costs ~1e-9 m of precision
    at 0.1 m from the triangle (far below a float32 grid value's).
    """
    ap = p - t.a[tid]
    d1 = np.einsum("ij,ij->i", ap, t.ab[tid])
    d2 = np.einsum("ij,ij->i", ap, t.ac[tid])
    pp = np.einsum("ij,ij->i", ap, ap)
    d00, d01, d11, den = t.d00[tid], t.d01[tid], t.d11[tid], t.den[tid]

    def edge(dot: np.ndarray, length2: np.ndarray, start2: np.ndarray) -> np.ndarray:
        s = np.clip(np.divide(dot, length2, out=np.zeros_like(dot), where=length2 > 0), 0.0, 1.0)
        return start2 - 2.0 * s * dot + s * s * length2

    best = np.minimum(edge(d1, d00, pp), edge(d2, d11, pp))
    # edge bc seen from b: bp = ap - ab, bc = ac - ab
    bc2 = d11 - 2.0 * d01 + d00
    best = np.minimum(best, edge(d2 - d1 - d01 + d00, bc2, pp - 2.0 * d1 + d00))
    ok = den > 0
    v = np.divide(d11 * d1 - d01 * d2, den, out=np.full_like(d1, -1.0), where=ok)
    w = np.divide(d00 * d2 - d01 * d1, den, out=np.full_like(d1, -1.0), where=ok)
    inside = (v >= 0) & (w >= 0) & (v + w <= 1)
    plane = pp - 2.0 * (v * d1 + w * d2) + v * v * d00 + 2.0 * v * w * d01 + w * w * d11
    best = np.where(inside, plane, best)
    return np.sqrt(np.maximum(best, 0.0))


def _vertex_neighbours(faces: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """The triangles that share a vertex with each triangle, as CSR (indptr (T + 1,), indices)."""
    from scipy.sparse import csr_matrix

    t = len(faces)
    incidence = csr_matrix((np.ones(3 * t), (np.repeat(np.arange(t), 3), faces.ravel())), shape=(t, n_vertices))
    ring = (incidence @ incidence.T).tocsr()
    return ring.indptr.astype(np.int64), ring.indices.astype(np.int64)


def _box_distance(tri: np.ndarray, table: _Triangles, origin: np.ndarray, pitch: float, shape: tuple[int, int, int], reach: float,
                  upper: np.ndarray, nearest: np.ndarray | None = None) -> None:
    """Lower ``upper`` (flat grid, C order; an upper bound of the distance, updated in place) to
    the exact distance to the triangles (T, 3, 3) wherever the true distance is <= ``reach``;
    ``nearest`` (same size, int64), when given, receives the triangle that gives each new value.

    Each triangle visits only the grid points of its own box grown by ``reach`` (cost ~ surface
    area x reach / pitch^3, whatever the triangles' shapes); a candidate pair is measured exactly
    only when the triangle's plane and bounding sphere are within min(reach, upper) of the point,
    so a tight ``upper`` leaves a few triangles per point. The nearest triangle always passes
    (its distance is the true one, <= both), hence exactness within ``reach``.
    """
    dims = np.array(shape, dtype=np.int64)
    lo = np.ceil((tri.min(axis=1) - reach - origin) / pitch - _INDEX_EPS).astype(np.int64)
    hi = np.floor((tri.max(axis=1) + reach - origin) / pitch + _INDEX_EPS).astype(np.int64)
    lo = np.maximum(lo, 0)
    ext = np.minimum(hi, dims - 1) - lo + 1
    keep = np.flatnonzero(np.all(ext > 0, axis=1))
    if len(keep) == 0:
        return
    tri, lo, ext = tri[keep], lo[keep], ext[keep]
    table = _Triangles(*(getattr(table, f.name)[keep] for f in dataclasses.fields(table)))
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nn = np.linalg.norm(normal, axis=1, keepdims=True)
    normal = np.divide(normal, nn, out=np.zeros_like(normal), where=nn > 0)  # degenerate: no plane test
    centroid = tri.mean(axis=1)
    radius = np.max(np.linalg.norm(tri - centroid[:, None], axis=2), axis=1)
    # triangles with the same box size share one table of index offsets
    sizes, group = np.unique(ext, axis=0, return_inverse=True)
    group = group.reshape(-1)
    order = np.argsort(group, kind="stable")
    starts = np.searchsorted(group[order], np.arange(len(sizes) + 1))
    for g, size in enumerate(sizes):
        offsets = np.indices(tuple(size)).reshape(3, -1).T  # (K, 3)
        members = order[starts[g]:starts[g + 1]]
        step = max(1, _PAIR_CHUNK // len(offsets))
        for c in range(0, len(members), step):
            t = members[c:c + step]
            idx = (lo[t][:, None, :] + offsets[None]).reshape(-1, 3)
            tid = np.repeat(t, len(offsets))
            flat = (idx[:, 0] * dims[1] + idx[:, 1]) * dims[2] + idx[:, 2]
            p = origin + pitch * idx
            lim = np.minimum(upper[flat], reach) + _INDEX_EPS * pitch
            ok = np.abs(np.einsum("ij,ij->i", p - tri[tid, 0], normal[tid])) <= lim
            ok &= np.linalg.norm(p - centroid[tid], axis=1) - radius[tid] <= lim
            if not ok.any():
                continue
            tid, flat, p = tid[ok], flat[ok], p[ok]
            d = _distance_to(table, p, tid)
            np.minimum.at(upper, flat, d)
            if nearest is not None:
                won = d == upper[flat]
                nearest[flat[won]] = keep[tid[won]]


def _grid_parity(mesh: trimesh.Trimesh, origin: np.ndarray, pitch: float,
                 shape: tuple[int, int, int]) -> np.ndarray:
    """(3, Nx, Ny, Nz) bool: odd crossing counts of grid lines along x, y and z.

    One ray per grid line (not per point): a point's parity along an axis is the number of hits
    before it on its line. The lines are offset off the grid by a tiny generic amount
    (:data:`_LINE_OFFSET` pitches) so that they never run inside an axis-aligned face; that moves
    the tested point by less than a micrometre, which flips a sign only where |SDF| is smaller.
    """
    axes = _grid_axes(origin, pitch, shape)
    lo, hi = np.asarray(mesh.bounds, dtype=np.float64)
    votes = np.zeros((3, *shape), dtype=bool)
    offset = _LINE_OFFSET * pitch
    for axis in range(3):
        a, b = [d for d in range(3) if d != axis]
        ua = np.flatnonzero((axes[a] + offset[a] >= lo[a]) & (axes[a] + offset[a] <= hi[a]))
        ub = np.flatnonzero((axes[b] + offset[b] >= lo[b]) & (axes[b] + offset[b] <= hi[b]))
        if len(ua) == 0 or len(ub) == 0:
            continue
        ga, gb = np.meshgrid(ua, ub, indexing="ij")
        ga, gb = ga.ravel(), gb.ravel()
        start = np.empty((len(ga), 3))
        start[:, axis] = lo[axis] - pitch
        start[:, a] = axes[a][ga] + offset[a]
        start[:, b] = axes[b][gb] + offset[b]
        direction = np.zeros((len(ga), 3))
        direction[:, axis] = 1.0
        loc, ray, _ = mesh.ray.intersects_location(start, direction, multiple_hits=True)
        # a hit at coordinate x lies before every grid point with index > (x - origin) / pitch
        first_after = np.floor((loc[:, axis] - origin[axis]) / pitch).astype(np.int64) + 1
        first_after = np.clip(first_after, 0, shape[axis])
        hist = np.zeros((len(ga), shape[axis] + 1), dtype=np.int64)
        np.add.at(hist, (ray, first_after), 1)
        odd = (np.cumsum(hist[:, :-1], axis=1) % 2 == 1)  # (lines, N_axis)
        line_votes = np.moveaxis(votes[axis], axis, -1)  # view (.., .., N_axis)
        line_votes[ga, gb] = odd
    return votes


def compute_sdf(mesh: trimesh.Trimesh, origin: np.ndarray, pitch: float, shape: tuple[int, int, int], *,
                band: float) -> np.ndarray:
    """Signed distance (Nx, Ny, Nz) float64 of a watertight mesh at ``origin + pitch * (i, j, k)``.

    See the module docstring: exact distances within ``band``; beyond it, the exact distance to
    the triangle nearest to the nearest grid point within a pitch of the surface; signs from
    grid-line parity along x, y and z with the winding number where the three disagree.
    """
    from scipy.ndimage import distance_transform_edt

    origin = np.asarray(origin, dtype=np.float64)
    shape = tuple(int(n) for n in shape)
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    sv, sf = _split_long_triangles(vertices, faces, band)
    tri = sv[sf]
    table = _Triangles.of(tri)
    n_points = int(np.prod(shape))
    axes = _grid_axes(origin, pitch, shape)
    # 1. exact distances and nearest triangles of the grid points within a pitch of the surface
    #    (every surface point has one within sqrt(3)/2 pitches)
    dist = np.full(n_points, np.inf)
    nearest = np.full(n_points, -1, dtype=np.int64)
    _box_distance(tri, table, origin, pitch, shape, pitch, dist, nearest)
    seeds = np.isfinite(dist) & (dist <= pitch)
    if not seeds.any():
        raise MeshError("SDF: no grid point lies within a pitch of the surface (degenerate mesh?)")
    # 2. every other point: the exact distance to the nearest seed's triangle (an upper bound,
    #    seldom above the true distance: that triangle lies where the surface is nearest)
    _, (si, sj, sk) = distance_transform_edt(~seeds.reshape(shape), return_indices=True)
    rest = np.flatnonzero(~seeds)
    src = nearest[np.ravel_multi_index((si.ravel()[rest], sj.ravel()[rest], sk.ravel()[rest]), shape)]
    ii, jj, kk = np.unravel_index(rest, shape)
    pts = np.stack([axes[0][ii], axes[1][jj], axes[2][kk]], axis=1)
    d_src = _distance_to(table, pts, src)
    better = d_src < dist[rest]
    dist[rest[better]], nearest[rest[better]] = d_src[better], src[better]
    # 3. exact within the band (pruned by those bounds)
    _box_distance(tri, table, origin, pitch, shape, band, dist, nearest)
    # 4. beyond it, also the nearest band point's triangle: seen from farther off the surface,
    #    it is the triangle nearest to the point far more often than a seed's
    in_band = dist <= band
    far = np.flatnonzero(~in_band)
    if len(far):
        _, (si, sj, sk) = distance_transform_edt(~in_band.reshape(shape), return_indices=True)
        src = nearest[np.ravel_multi_index((si.ravel()[far], sj.ravel()[far], sk.ravel()[far]), shape)]
        ii, jj, kk = np.unravel_index(far, shape)
        pts = np.stack([axes[0][ii], axes[1][jj], axes[2][kk]], axis=1)
        d_src = _distance_to(table, pts, src)
        better = d_src < dist[far]
        dist[far[better]] = d_src[better]
        nearest[far[better]] = src[better]
        # one pass over the 6 grid neighbours' triangles mends most misses near the medial
        # axis (where two parts of the surface are about equally near) ...
        labels = nearest.reshape(shape)
        best, best_tri = dist[far].copy(), nearest[far].copy()
        for axis in range(3):
            for step in (-1, 1):
                nb = [ii, jj, kk]
                nb[axis] = np.clip(nb[axis] + step, 0, shape[axis] - 1)
                cand = labels[nb[0], nb[1], nb[2]]
                d = _distance_to(table, pts, cand)
                won = d < best
                best[won], best_tri[won] = d[won], cand[won]
        dist[far], nearest[far] = best, best_tri
        # ... then descend over the mesh: move to a triangle sharing a vertex while one is nearer
        # (mends the lateral mismatch of the band point's triangle on curved parts)
        indptr, ring = _vertex_neighbours(sf, len(sv))
        active = np.arange(len(far))
        best, cur = dist[far].copy(), nearest[far].copy()
        for _ in range(_DESCENT_STEPS):
            start, count = indptr[cur[active]], np.diff(indptr)[cur[active]]
            owner = np.repeat(np.arange(len(active)), count)
            cand = ring[np.repeat(start, count) + np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)]
            d = _distance_to(table, pts[active[owner]], cand)
            seg = np.cumsum(count) - count
            dmin = np.minimum.reduceat(d, seg)
            won = dmin < best[active]
            if not won.any():
                break
            # the candidate that gives each winner's minimum
            hit = d == dmin[owner]
            pick = np.full(len(active), -1, dtype=np.int64)
            pick[owner[hit]] = cand[hit]
            active = active[won]
            best[active], cur[active] = dmin[won], pick[won]
        dist[far] = best
    # 5. signs: the majority of the three parities; the winding number decides where they
    #    disagree, except on the surface itself (a grid line through a face), where no sign is wrong
    votes = _grid_parity(mesh, origin, pitch, shape).reshape(3, -1)
    inside = votes.sum(axis=0) >= 2
    split = ~(votes.all(axis=0) | (~votes).all(axis=0))
    undecided = np.flatnonzero(split & (dist > _ON_SURFACE_PITCHES * pitch))
    if len(undecided):
        ii, jj, kk = np.unravel_index(undecided, shape)
        pts = np.stack([axes[0][ii], axes[1][jj], axes[2][kk]], axis=1)
        inside[undecided] = winding_number(vertices, faces, pts) > 0.5
    logger.debug("sdf: %d triangles (%d after splitting), %d seeds, %d undecided signs",
                 len(faces), len(sf), int(seeds.sum()), len(undecided))
    return np.where(inside, -dist, dist).reshape(shape)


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
        {"kind": "sdf", "format": _FORMAT_VERSION, "algorithm": SDF_ALGORITHM_VERSION, "pitch": float(pitch),
         "padding": padding},
    )
    path = resolve_cache_dir(cache_dir) / "sdf" / f"{key}.npz" if use_cache else None
    if path is not None and path.exists():
        try:
            grid = SDFGrid.load(path)
            logger.debug("sdf cache hit %s", path)
            return grid
        except MeshError as exc:
            logger.warning("ignoring unreadable cache entry %s: %s", path, exc)

    t0 = time.perf_counter()
    values = compute_sdf(mesh, origin, pitch, tuple(shape.tolist()), band=_EXACT_BAND_PITCHES * pitch)
    grid = SDFGrid(origin=origin, pitch=pitch, values=values.astype(np.float32))
    logger.info("%s: SDF grid %s at %.1f mm in %.2f s", name, tuple(shape.tolist()), pitch * 1e3,
                time.perf_counter() - t0)
    if path is not None:
        grid.save(path)
    return grid
