"""Approximate convex decomposition with CoACD, cached on disk.

Physics engines collide a free body through a set of convex hulls. :func:`convex_decomposition`
runs CoACD (Wei et al., SIGGRAPH 2022) on a watertight mesh and caches the hulls as NPZ under
``<cache dir>/coacd/``; the key is the mesh content digest, every CoACD parameter and the CoACD
version, so a changed mesh or setting never reuses a stale entry.

Every returned hull is rebuilt as the exact convex hull (qhull) of the vertices CoACD produced,
so it is convex with outward-facing triangles by construction (checked). CoACD is deterministic
for a given ``seed`` (checked by the tests on a YCB scan).

The library objects' default instances ship with their hulls (:data:`SHIPPED_HULLS_DIR`, ~2 MB):
a fresh machine then runs no CoACD for the protocol. A shipped file is found by the same key and
used only if its recorded mesh digest and parameters equal the request's (docs/caches.md).

Parameters (CoACD's own names):

- ``threshold`` (0.01-1): concavity tolerance; the main quality knob. Lower gives more, tighter
  hulls. 0.05 is CoACD's default.
- ``max_convex_hull``: upper bound on the number of hulls (``-1`` = no bound); CoACD merges
  hulls to meet it. 32 keeps physics stepping fast.
- ``resolution``: sampling resolution of the concavity metric (CoACD default 2000); lower is
  faster and coarser (tests use 300-500).
- ``preprocess_mode``: ``"auto"`` (manifold remeshing only when the input is not manifold),
  ``"on"`` or ``"off"``; ``preprocess_resolution`` is the voxel resolution of that remesh.
- ``mcts_nodes`` / ``mcts_iterations`` / ``mcts_max_depth``: the cutting-plane tree search.
- ``max_ch_vertex`` with ``decimate=True``: at most this many vertices per hull (CoACD's hulls of
  smooth scans otherwise carry thousands of vertices, which slows contact queries).
- ``merge``: merge adjacent hulls when the result stays within ``threshold``.
- ``seed``: random seed of the tree search.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import io
import json
import logging
import os
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterator, Literal

import numpy as np
import trimesh

from photohoi_bench.core.cache import cache_key, resolve_cache_dir
from photohoi_bench.core.errors import MeshError
from photohoi_bench.geometry.mesh_io import is_watertight, mesh_digest

logger = logging.getLogger(__name__)

__all__ = [
    "merged_halfspaces",
    "CoACDParams",
    "DecompositionStats",
    "convex_decomposition",
    "decomposition_stats",
    "hull_halfspaces",
    "points_in_hulls",
    "save_hulls_npz",
    "load_hulls_npz",
    "load_hulls_meta",
    "SHIPPED_HULLS_DIR",
]

_FORMAT_VERSION = 1
#: hulls shipped with the package (the library objects' default instances, physics and planner
#: settings; made by ``python -m photohoi_bench.protocol.warmup --ship``), looked up after the cache
SHIPPED_HULLS_DIR = Path(__file__).resolve().parent / "shipped"


@dataclass(frozen=True)
class CoACDParams:
    """The CoACD settings that define a decomposition (see the module docstring)."""

    threshold: float = 0.05
    max_convex_hull: int = 32
    resolution: int = 2000
    preprocess_mode: Literal["auto", "on", "off"] = "auto"
    preprocess_resolution: int = 50
    mcts_nodes: int = 20
    mcts_iterations: int = 150
    mcts_max_depth: int = 3
    merge: bool = True
    decimate: bool = True
    max_ch_vertex: int = 128
    seed: int = 0

    def validate(self) -> None:
        if not 0.0 < self.threshold <= 1.0:
            raise ValueError(f"threshold must be in (0, 1], got {self.threshold}")
        if self.max_convex_hull == 0 or self.max_convex_hull < -1:
            raise ValueError(f"max_convex_hull must be -1 or >= 1, got {self.max_convex_hull}")
        if self.preprocess_mode not in ("auto", "on", "off"):
            raise ValueError(f"preprocess_mode must be auto/on/off, got {self.preprocess_mode!r}")
        if self.resolution < 10 or self.preprocess_resolution < 10:
            raise ValueError("resolution and preprocess_resolution must be >= 10")
        if self.max_ch_vertex < 4:
            raise ValueError(f"max_ch_vertex must be >= 4, got {self.max_ch_vertex}")


@dataclass(frozen=True)
class DecompositionStats:
    """How well a set of hulls approximates a mesh (volumes in m^3, fractions in [0, 1])."""

    n_hulls: int
    mesh_volume: float
    hull_volume_sum: float
    volume_ratio: float  # sum of hull volumes / mesh volume (> 1 from overlap and bulging)
    coverage: float  # fraction of points inside the mesh that lie inside some hull
    excess: float  # fraction of points inside the hull union that lie outside the mesh
    n_samples: int

    def to_dict(self) -> dict:
        return asdict(self)


def _coacd_version() -> str:
    try:
        return importlib.metadata.version("coacd")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - vendored builds
        return "unknown"


@contextlib.contextmanager
def _silence_fd1() -> Iterator[None]:
    """Point file descriptor 1 at /dev/null: CoACD's C++ logger writes there directly."""
    try:
        sys.stdout.flush()
    except (AttributeError, ValueError, io.UnsupportedOperation):
        pass
    try:
        saved = os.dup(1)
    except OSError:  # no fd 1 (embedded interpreter): nothing to protect
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def _run_coacd(vertices: np.ndarray, faces: np.ndarray, p: CoACDParams) -> list[np.ndarray]:
    """Raw CoACD output: a list of hull vertex arrays (n_i, 3)."""
    try:
        import coacd
    except ImportError as exc:  # pragma: no cover - coacd is a core dependency
        from photohoi_bench.core.errors import OptionalDependencyError

        raise OptionalDependencyError("convex decomposition needs the 'coacd' package") from exc
    with _silence_fd1():
        coacd.set_log_level("off")
        parts = coacd.run_coacd(
            coacd.Mesh(np.ascontiguousarray(vertices, np.float64), np.ascontiguousarray(faces, np.int32)),
            threshold=p.threshold,
            max_convex_hull=p.max_convex_hull,
            preprocess_mode=p.preprocess_mode,
            preprocess_resolution=p.preprocess_resolution,
            resolution=p.resolution,
            mcts_nodes=p.mcts_nodes,
            mcts_iterations=p.mcts_iterations,
            mcts_max_depth=p.mcts_max_depth,
            merge=p.merge,
            decimate=p.decimate,
            max_ch_vertex=p.max_ch_vertex,
            seed=p.seed,
        )
    return [np.asarray(v, dtype=np.float64) for v, _ in parts]


def _exact_hull(points: np.ndarray) -> trimesh.Trimesh | None:
    """Convex hull (qhull) of points (n, 3); None when they span no volume."""
    if len(points) < 4:
        return None
    try:
        hull = trimesh.convex.convex_hull(points, qhull_options="QbB Pp Qt")
    except Exception:  # qhull refuses flat / degenerate inputs
        return None
    if not hull.is_watertight or hull.volume <= 0:
        return None
    return trimesh.Trimesh(vertices=hull.vertices, faces=hull.faces, process=False)


def hull_halfspaces(hull: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (K, 3) and offsets (K,) with ``n . x <= d`` for x in the hull."""
    normals = np.asarray(hull.face_normals, dtype=np.float64)
    offsets = np.einsum("ij,ij->i", normals, hull.vertices[hull.faces[:, 0]])
    return normals, offsets


def merged_halfspaces(vertices: np.ndarray, faces: np.ndarray, quantum: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """A few halfspaces (K, 3), (K,) of a convex hull (vertices (n, 3), faces (m, 3)): facet
    normals clustered on a ``quantum`` grid of their components, each cluster's mean normal at
    the hull's exact support along it. The polytope contains the hull; outside, its distance
    errs low by about r * angle^2 / 2 (~0.5 mm on a 5 cm hull at quantum 0.2), which is what a
    penetration energy needs at a fraction of the planes of a curved CoACD piece."""
    v = np.asarray(vertices, dtype=np.float64)
    n, _ = hull_halfspaces(trimesh.Trimesh(v, np.asarray(faces), process=False))
    _, inv = np.unique(np.round(n / quantum), axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    rep = np.zeros((inv.max() + 1, 3))
    np.add.at(rep, inv, n)
    rep /= np.linalg.norm(rep, axis=1, keepdims=True)
    return rep, (v @ rep.T).max(axis=0)


def _is_convex(hull: trimesh.Trimesh, rel_tol: float = 1e-9) -> bool:
    """Every vertex lies on the inner side of every face plane (up to rel_tol * extent)."""
    n, d = hull_halfspaces(hull)
    scale = float(np.linalg.norm(hull.extents)) or 1.0
    return bool(np.all(hull.vertices @ n.T - d <= rel_tol * scale))


def points_in_hulls(points: np.ndarray, hulls: list[trimesh.Trimesh]) -> np.ndarray:
    """Whether each point (N, 3) lies inside at least one convex hull: (N,) bool."""
    points = np.asarray(points, dtype=np.float64)
    inside = np.zeros(len(points), dtype=bool)
    for hull in hulls:
        n, d = hull_halfspaces(hull)
        todo = np.flatnonzero(~inside)
        if len(todo) == 0:
            break
        inside[todo] = np.all(points[todo] @ n.T <= d + 1e-12, axis=1)
    return inside


def save_hulls_npz(path: Path, hulls: list[trimesh.Trimesh], meta: dict) -> None:
    """Write hulls to ``path`` atomically: vertices (sumV, 3), faces (sumF, 3), counts, meta."""
    v = np.vstack([h.vertices for h in hulls]) if hulls else np.zeros((0, 3))
    f = np.vstack([h.faces for h in hulls]) if hulls else np.zeros((0, 3), dtype=np.int64)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(
                fh,
                vertices=v.astype(np.float64),
                faces=f.astype(np.int64),
                vertex_counts=np.array([len(h.vertices) for h in hulls], dtype=np.int64),
                face_counts=np.array([len(h.faces) for h in hulls], dtype=np.int64),
                meta=np.array(json.dumps(meta, sort_keys=True)),
            )
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def load_hulls_npz(path: Path) -> list[trimesh.Trimesh]:
    """Read hulls written by :func:`save_hulls_npz` (face indices local to each hull)."""
    with np.load(path, allow_pickle=False) as data:
        v, f = data["vertices"], data["faces"]
        vc, fc = data["vertex_counts"], data["face_counts"]
    hulls = []
    vo = np.r_[0, np.cumsum(vc)]
    fo = np.r_[0, np.cumsum(fc)]
    for i in range(len(vc)):
        hulls.append(
            trimesh.Trimesh(
                vertices=v[vo[i] : vo[i + 1]], faces=f[fo[i] : fo[i + 1]], process=False
            )
        )
    return hulls


def load_hulls_meta(path: Path) -> dict:
    """The ``meta`` record :func:`save_hulls_npz` wrote (``key_params``, ``mesh_digest``)."""
    with np.load(path, allow_pickle=False) as data:
        return json.loads(str(data["meta"]))


def _shipped_hulls(key: str, digest: str, key_params: dict) -> list[trimesh.Trimesh] | None:
    """The hulls shipped with the package for this key (:data:`SHIPPED_HULLS_DIR`), or None.

    A shipped file is used only when its own record names this mesh digest and exactly these
    parameters (CoACD version included); any other file, or an unreadable one, is ignored (the
    caller rebuilds), so a shipped entry can never stand in for other geometry.
    """
    path = SHIPPED_HULLS_DIR / f"{key}.npz"
    if not path.is_file():
        return None
    try:
        meta = load_hulls_meta(path)
        if meta.get("mesh_digest") != digest or json.dumps(meta.get("key_params"), sort_keys=True) != json.dumps(
            json.loads(json.dumps(key_params, default=str)), sort_keys=True
        ):
            logger.warning("ignoring shipped hulls %s: made for another mesh or other parameters", path.name)
            return None
        hulls = load_hulls_npz(path)
    except Exception as exc:  # noqa: BLE001 - a bad shipped file is rebuilt, not fatal
        logger.warning("ignoring unreadable shipped hulls %s: %s", path.name, exc)
        return None
    if not hulls or not all(_is_convex(h) for h in hulls):
        logger.warning("ignoring shipped hulls %s: not a set of convex hulls", path.name)
        return None
    logger.debug("coacd shipped hit %s (%d hulls)", path.name, len(hulls))
    return hulls


def convex_decomposition(
    mesh: trimesh.Trimesh,
    *,
    threshold: float = 0.05,
    max_convex_hull: int = 32,
    resolution: int = 2000,
    preprocess_mode: Literal["auto", "on", "off"] = "auto",
    preprocess_resolution: int = 50,
    mcts_nodes: int = 20,
    mcts_iterations: int = 150,
    mcts_max_depth: int = 3,
    merge: bool = True,
    decimate: bool = True,
    max_ch_vertex: int = 128,
    seed: int = 0,
    cache_dir: str | os.PathLike | None = None,
    use_cache: bool = True,
    name: str = "<mesh>",
) -> list[trimesh.Trimesh]:
    """Convex hulls approximating a watertight mesh (same frame and units as the mesh).

    Args:
        mesh: watertight mesh, vertices (V, 3) in metres.
        threshold ... seed: CoACD settings, see the module docstring.
        cache_dir: cache root (default ``$PHOTOHOI_CACHE_DIR`` or ``~/.cache/photohoi-bench``).
        use_cache: read and write the on-disk cache.
        name: used in error and log messages.

    Returns:
        Hulls, each a convex, outward-oriented, watertight ``trimesh.Trimesh``.

    Raises:
        MeshError: the mesh is not watertight, or CoACD returned no usable hull.
    """
    params = CoACDParams(
        threshold=threshold,
        max_convex_hull=max_convex_hull,
        resolution=resolution,
        preprocess_mode=preprocess_mode,
        preprocess_resolution=preprocess_resolution,
        mcts_nodes=mcts_nodes,
        mcts_iterations=mcts_iterations,
        mcts_max_depth=mcts_max_depth,
        merge=merge,
        decimate=decimate,
        max_ch_vertex=max_ch_vertex,
        seed=seed,
    )
    params.validate()
    faces = np.asarray(mesh.faces)
    if not is_watertight(faces):
        raise MeshError(f"{name}: convex decomposition needs a watertight mesh (repair it first)")

    key_params = {"kind": "coacd", "format": _FORMAT_VERSION, "coacd": _coacd_version(), **asdict(params)}
    digest = mesh_digest(mesh)
    key = cache_key(digest, key_params)
    path = resolve_cache_dir(cache_dir) / "coacd" / f"{key}.npz" if use_cache else None
    if path is not None and path.exists():
        try:
            hulls = load_hulls_npz(path)
            if hulls:
                logger.debug("coacd cache hit %s (%d hulls)", path, len(hulls))
                return hulls
        except Exception as exc:  # a corrupt entry is recomputed, not fatal
            logger.warning("ignoring unreadable cache entry %s: %s", path, exc)
    if use_cache:
        shipped = _shipped_hulls(key, digest, key_params)
        if shipped is not None:
            return shipped

    t0 = time.perf_counter()
    raw = _run_coacd(np.asarray(mesh.vertices), faces, params)
    hulls = []
    for pts in raw:
        hull = _exact_hull(pts)
        if hull is None:
            logger.debug("%s: dropped a degenerate (flat) CoACD part of %d points", name, len(pts))
            continue
        if not _is_convex(hull):  # qhull output is convex; this guards against bad options
            raise MeshError(f"{name}: a decomposed hull is not convex")
        hulls.append(hull)
    if not hulls:
        raise MeshError(f"{name}: CoACD returned no hull with positive volume")
    logger.info(
        "%s: CoACD made %d hulls in %.2f s (threshold %.3g)",
        name, len(hulls), time.perf_counter() - t0, threshold,
    )
    if path is not None:
        save_hulls_npz(path, hulls, {"key_params": key_params, "mesh_digest": digest})
    return hulls


def decomposition_stats(
    mesh: trimesh.Trimesh,
    hulls: list[trimesh.Trimesh],
    *,
    n_samples: int = 20000,
    seed: int = 0,
) -> DecompositionStats:
    """Monte-Carlo coverage of ``mesh`` by the union of ``hulls`` and the volume ratio.

    ``coverage`` samples uniform points in the mesh bbox, keeps those inside the mesh (ray
    parity) and counts the fraction inside some hull; ``excess`` does the converse on points
    inside the hull union. Standard error is about ``sqrt(p (1 - p) / n)``.
    """
    rng = np.random.default_rng(seed)
    lo = np.minimum(mesh.bounds[0], np.min([h.bounds[0] for h in hulls], axis=0))
    hi = np.maximum(mesh.bounds[1], np.max([h.bounds[1] for h in hulls], axis=0))
    pts = rng.uniform(lo, hi, size=(n_samples, 3))
    in_mesh = mesh.contains(pts)
    in_hulls = points_in_hulls(pts, hulls)
    coverage = float(in_hulls[in_mesh].mean()) if in_mesh.any() else float("nan")
    excess = float((~in_mesh[in_hulls]).mean()) if in_hulls.any() else float("nan")
    mesh_volume = float(mesh.volume)
    hull_sum = float(sum(h.volume for h in hulls))
    return DecompositionStats(
        n_hulls=len(hulls),
        mesh_volume=mesh_volume,
        hull_volume_sum=hull_sum,
        volume_ratio=hull_sum / mesh_volume if mesh_volume > 0 else float("nan"),
        coverage=coverage,
        excess=excess,
        n_samples=n_samples,
    )
