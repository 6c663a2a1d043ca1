"""Mesh loading, saving and repair into watertight solids.

Real-world meshes (scans, CAD exports, user files) are rarely valid solids as stored: vertices are
split along texture seams, faces are duplicated or degenerate, windings are inconsistent, small
holes remain. :func:`load_mesh` reads OBJ / PLY / STL / GLB / GLTF **without** trimesh's implicit
processing (``process=False``) and then runs :func:`repair_mesh` explicitly, so the returned
:class:`RepairReport` tells exactly what was changed.

Repair steps, in order (all lengths in metres):

1. **Merge coincident vertices.** Vertices closer than ``merge_tolerance * bbox_diagonal``
   (default ``1e-7`` relative, i.e. 30 nm on a 0.3 m object) are merged, whatever their texture
   coordinates or normals. Seam-split vertices are bit-identical or within float32 rounding, so a
   tiny relative tolerance suffices and never fuses distinct scan vertices (the closest distinct
   vertices in the YCB scans are 68 um apart).
2. **Drop degenerate faces**: faces that reference a vertex twice (after merging) or whose area is
   below ``(merge tolerance)^2``.
3. **Drop duplicate faces**: faces with the same vertex set as an earlier face, in either
   orientation (the first is kept).
4. **Drop unreferenced vertices.**
5. **Components**: ``keep="all"`` (default) keeps every edge-connected component, so objects
   made of several closed parts survive; ``keep="largest"`` keeps the component with the largest
   surface area (removes scan debris).
6. **Consistent winding**: a breadth-first walk over manifold edges flips faces whose orientation
   disagrees with their neighbour.
7. **Fill holes**: every closed boundary loop with at most ``max_hole_edges`` edges (default 64)
   is triangulated by ear clipping in its best-fit plane (falling back to a fan around the loop's
   centroid when ear clipping fails), oriented to match the surrounding faces.
8. **Outward orientation**: every closed component with negative signed volume is flipped.

A mesh is *watertight* here when every undirected edge is shared by exactly two faces that use
it in opposite directions (closed, edge-manifold, consistently oriented).
"""

from __future__ import annotations

import dataclasses
import logging
import os
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from photohoi_bench.core.cache import array_digest
from photohoi_bench.core.errors import MeshError

logger = logging.getLogger(__name__)

__all__ = [
    "SUPPORTED_EXTENSIONS",
    "RepairReport",
    "load_mesh",
    "load_mesh_with_report",
    "repair_mesh",
    "save_mesh",
    "mesh_digest",
    "is_watertight",
    "signed_volume",
]

#: File extensions :func:`load_mesh` and :func:`save_mesh` accept (lower case, with dot).
SUPPORTED_EXTENSIONS: tuple[str, ...] = (".obj", ".ply", ".stl", ".glb", ".gltf")

DEFAULT_MERGE_TOLERANCE = 1e-7
DEFAULT_MAX_HOLE_EDGES = 64
# A closed mesh whose volume is below this fraction of bbox_diagonal**3 is considered flat.
_FLAT_VOLUME_FRACTION = 1e-9


@dataclass(frozen=True)
class RepairReport:
    """What :func:`repair_mesh` changed. Counts are of vertices/faces; volume in m^3."""

    name: str
    input_vertices: int
    input_faces: int
    watertight_before: bool
    merge_tolerance: float  # metres (absolute, after scaling by the bbox diagonal)
    merged_vertices: int
    removed_degenerate_faces: int
    removed_duplicate_faces: int
    removed_unreferenced_vertices: int
    removed_components: int
    components: int
    flipped_faces: int  # net count of input faces whose orientation was reversed
    inverted_components: int  # closed components flipped to make their volume positive
    holes_filled: int
    hole_faces_added: int
    unfilled_holes: int
    largest_unfilled_hole_edges: int
    non_manifold_edges: int
    output_vertices: int
    output_faces: int
    watertight: bool
    volume: float  # m^3; NaN when not watertight

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def summary(self) -> str:
        """One line for logs."""
        vol = f"{self.volume * 1e6:.1f} cm^3" if np.isfinite(self.volume) else "n/a"
        return (
            f"{self.name}: V {self.input_vertices}->{self.output_vertices}, "
            f"F {self.input_faces}->{self.output_faces}, merged {self.merged_vertices}, "
            f"degenerate -{self.removed_degenerate_faces}, duplicate -{self.removed_duplicate_faces}, "
            f"flipped {self.flipped_faces}, holes filled {self.holes_filled} "
            f"(+{self.hole_faces_added} faces, {self.unfilled_holes} unfilled), "
            f"watertight {self.watertight_before}->{self.watertight}, volume {vol}"
        )


# ----------------------------------------------------------------------------------------------
# small pure helpers
# ----------------------------------------------------------------------------------------------


def mesh_digest(mesh: trimesh.Trimesh) -> str:
    """SHA-256 of the mesh content: vertices as (V, 3) float64 and faces as (F, 3) int64."""
    return array_digest(
        np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)
    )


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume (m^3) enclosed by triangles (F, 3) over vertices (V, 3), divergence theorem.

    Positive for a closed, outward-oriented surface. Computed about the vertex centroid to limit
    cancellation error for meshes far from the origin.
    """
    if len(faces) == 0:
        return 0.0
    v = np.asarray(vertices, dtype=np.float64)
    v = v - v.mean(axis=0)
    a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _directed_edges(faces: np.ndarray) -> np.ndarray:
    """(3F, 2) directed edges in face order: face f owns rows 3f, 3f+1, 3f+2."""
    return faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)


def _edge_groups(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undirected edge id of each directed edge (3F,) and the count of each undirected edge."""
    e = np.sort(_directed_edges(faces), axis=1)
    _, inverse, counts = np.unique(e, axis=0, return_inverse=True, return_counts=True)
    return inverse.ravel(), counts


def is_watertight(faces: np.ndarray) -> bool:
    """Whether triangles (F, 3) form a closed, edge-manifold, consistently oriented surface."""
    faces = np.asarray(faces)
    if len(faces) == 0:
        return False
    _, counts = _edge_groups(faces)
    if not np.all(counts == 2):
        return False
    directed = _directed_edges(faces)
    return len(np.unique(directed, axis=0)) == len(directed)


def _face_components(faces: np.ndarray) -> tuple[int, np.ndarray]:
    """Edge-connected components of faces (F, 3): (count, label per face)."""
    n = len(faces)
    if n == 0:
        return 0, np.zeros(0, dtype=np.int64)
    edge_id, _ = _edge_groups(faces)
    face_of = np.repeat(np.arange(n), 3)
    # connect every face to the first face seen on each of its edges
    first = np.full(edge_id.max() + 1, -1, dtype=np.int64)
    order = np.argsort(edge_id, kind="stable")
    sorted_ids = edge_id[order]
    starts = np.r_[True, sorted_ids[1:] != sorted_ids[:-1]]
    first[sorted_ids[starts]] = face_of[order][starts]
    rows = face_of
    cols = first[edge_id]
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    return int(count), labels


# ----------------------------------------------------------------------------------------------
# repair steps
# ----------------------------------------------------------------------------------------------


def _merge_vertices(
    vertices: np.ndarray, faces: np.ndarray, tol: float
) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices within ``tol`` metres (transitively). Returns new (V', 3) and (F, 3)."""
    if tol > 0:
        pairs = cKDTree(vertices).query_pairs(tol, output_type="ndarray")
    else:
        pairs = np.zeros((0, 2), dtype=np.int64)
    n = len(vertices)
    # exact duplicates are caught by the KD-tree too when tol > 0; with tol == 0 use unique rows
    if tol <= 0:
        _, labels = np.unique(vertices, axis=0, return_inverse=True)
        labels = labels.ravel()
    else:
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        _, labels = connected_components(graph, directed=False)
    # representative = first vertex of each group, in order of first appearance
    _, first_index, inverse = np.unique(labels, return_index=True, return_inverse=True)
    order = np.argsort(first_index)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    new_index = rank[inverse.ravel()]
    new_vertices = vertices[first_index[order]]
    return new_vertices, new_index[faces]


def _remove_unreferenced(
    vertices: np.ndarray, faces: np.ndarray
) -> tuple[np.ndarray, np.ndarray, int]:
    used = np.zeros(len(vertices), dtype=bool)
    used[faces.ravel()] = True
    remap = np.cumsum(used) - 1
    return vertices[used], remap[faces], int((~used).sum())


def _fix_winding(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Make orientation consistent across manifold edges. Returns faces and a per-face flip mask.

    Breadth-first from the first face of each component; a neighbour that traverses the shared
    edge in the same direction as the current face is flipped. Non-manifold edges (> 2 faces) are
    not walked.
    """
    n = len(faces)
    faces = faces.copy()
    flipped = np.zeros(n, dtype=bool)
    edge_id, counts = _edge_groups(faces)
    manifold = counts[edge_id] == 2
    face_of = np.repeat(np.arange(n), 3)
    idx = np.flatnonzero(manifold)
    order = idx[np.argsort(edge_id[idx], kind="stable")]
    # pairs of directed-edge rows sharing one undirected manifold edge
    row_a, row_b = order[0::2], order[1::2]
    fa, fb = face_of[row_a], face_of[row_b]
    neighbours: list[list[tuple[int, int, int]]] = [[] for _ in range(n)]
    for ra, rb, a, b in zip(row_a.tolist(), row_b.tolist(), fa.tolist(), fb.tolist()):
        neighbours[a].append((b, ra, rb))
        neighbours[b].append((a, rb, ra))
    directed = _directed_edges(faces)
    start = directed[:, 0].tolist()
    visited = np.zeros(n, dtype=bool)
    for seed in range(n):
        if visited[seed]:
            continue
        visited[seed] = True
        queue = deque([seed])
        while queue:
            f = queue.popleft()
            for g, row_f, row_g in neighbours[f]:
                if visited[g]:
                    continue
                visited[g] = True
                # start vertex of the edge in f (respecting f's current flip) vs in g (original)
                sf = start[row_f] if not flipped[f] else _other_end(directed, row_f)
                sg = start[row_g]
                if sf == sg:  # same direction: g is inconsistent with f
                    flipped[g] = True
                queue.append(g)
    faces[flipped] = faces[flipped][:, ::-1]
    return faces, flipped


def _other_end(directed: np.ndarray, row: int) -> int:
    return int(directed[row, 1])


def _boundary_loops(faces: np.ndarray) -> tuple[list[list[int]], int]:
    """Closed boundary loops, each a vertex list in the order the fill must traverse.

    Returns (loops, number of open boundary chains that could not be closed).
    """
    edge_id, counts = _edge_groups(faces)
    directed = _directed_edges(faces)
    boundary = directed[counts[edge_id] == 1]
    if len(boundary) == 0:
        return [], 0
    # the fill runs each boundary edge u->v backwards: v->u
    outgoing: dict[int, list[int]] = {}
    for u, v in boundary.tolist():
        outgoing.setdefault(v, []).append(u)
    loops: list[list[int]] = []
    open_chains = 0
    while outgoing:
        start = next(iter(outgoing))
        loop = [start]
        current = start
        closed = False
        while True:
            nexts = outgoing.get(current)
            if not nexts:
                break
            nxt = nexts.pop()
            if not nexts:
                del outgoing[current]
            if nxt == start:
                closed = True
                break
            loop.append(nxt)
            current = nxt
        if closed and len(loop) >= 3:
            loops.append(_split_at_repeats(loop))
        else:
            open_chains += 1
    flat: list[list[int]] = []
    for item in loops:
        flat.extend(item)
    return flat, open_chains


def _split_at_repeats(loop: list[int]) -> list[list[int]]:
    """Split a loop that visits a vertex twice (pinched boundary) into simple loops."""
    out: list[list[int]] = []
    stack: list[int] = []
    pos: dict[int, int] = {}
    for v in loop:
        if v in pos:
            i = pos[v]
            sub = stack[i:]
            for w in sub[1:]:
                del pos[w]
            stack = stack[: i + 1]
            if len(sub) >= 3:
                out.append(sub)
        else:
            pos[v] = len(stack)
            stack.append(v)
    if len(stack) >= 3:
        out.append(stack)
    return out


def _ear_clip(points2d: np.ndarray) -> list[tuple[int, int, int]] | None:
    """Ear-clip a simple polygon (n, 2) assumed counter-clockwise. None when it fails."""
    idx = list(range(len(points2d)))
    tris: list[tuple[int, int, int]] = []

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    guard = 0
    while len(idx) > 3:
        guard += 1
        if guard > 4 * len(points2d) ** 2:
            return None
        found = False
        m = len(idx)
        for k in range(m):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % m]
            a, b, c = points2d[i0], points2d[i1], points2d[i2]
            if cross(a, b, c) <= 0:  # reflex or degenerate corner
                continue
            inside = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                p = points2d[j]
                if cross(a, b, p) >= 0 and cross(b, c, p) >= 0 and cross(c, a, p) >= 0:
                    inside = True
                    break
            if inside:
                continue
            tris.append((i0, i1, i2))
            idx.pop(k)
            found = True
            break
        if not found:
            return None
    tris.append((idx[0], idx[1], idx[2]))
    return tris


def _fill_loop(vertices: np.ndarray, loop: list[int]) -> tuple[np.ndarray, np.ndarray | None]:
    """Triangles (k, 3) closing ``loop`` (vertex ids in fill order), plus an optional new vertex.

    The new vertex (centroid, shape (1, 3)) is returned only when the fan fallback is used; the
    caller appends it and the triangles reference it as index ``len(vertices)``.
    """
    if len(loop) == 3:
        return np.array([loop], dtype=np.int64), None
    pts = vertices[loop]
    centroid = pts.mean(axis=0)
    # Newell normal: the polygon is counter-clockwise about it
    nxt = np.roll(pts, -1, axis=0)
    normal = np.array(
        [
            np.sum((pts[:, 1] - nxt[:, 1]) * (pts[:, 2] + nxt[:, 2])),
            np.sum((pts[:, 2] - nxt[:, 2]) * (pts[:, 0] + nxt[:, 0])),
            np.sum((pts[:, 0] - nxt[:, 0]) * (pts[:, 1] + nxt[:, 1])),
        ]
    )
    norm = np.linalg.norm(normal)
    if norm > 0:
        normal = normal / norm
        helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        ex = np.cross(normal, helper)
        ex /= np.linalg.norm(ex)
        ey = np.cross(normal, ex)
        p2 = np.stack([(pts - centroid) @ ex, (pts - centroid) @ ey], axis=1)
        tris = _ear_clip(p2)
        if tris is not None:
            lp = np.asarray(loop, dtype=np.int64)
            return lp[np.asarray(tris, dtype=np.int64)], None
    # fan around the centroid keeps the loop order, hence the orientation
    c = len(vertices)
    lp = np.asarray(loop, dtype=np.int64)
    fan = np.stack([lp, np.roll(lp, -1), np.full(len(lp), c)], axis=1)
    return fan, centroid[None, :]


def _fill_holes(
    vertices: np.ndarray, faces: np.ndarray, max_hole_edges: int
) -> tuple[np.ndarray, np.ndarray, int, int, int, int]:
    """Fill boundary loops up to ``max_hole_edges`` edges.

    Returns (vertices, faces, holes filled, faces added, holes left, largest left loop edges).
    """
    loops, open_chains = _boundary_loops(faces)
    new_faces: list[np.ndarray] = []
    new_vertices: list[np.ndarray] = []
    n_vertices = len(vertices)
    filled = 0
    left = open_chains
    largest_left = 0
    for loop in loops:
        if len(loop) > max_hole_edges:
            left += 1
            largest_left = max(largest_left, len(loop))
            continue
        tris, extra = _fill_loop(vertices, loop)
        if extra is not None:
            tris = np.where(tris == len(vertices), n_vertices, tris)
            new_vertices.append(extra)
            n_vertices += 1
        new_faces.append(tris)
        filled += 1
    added = int(sum(len(t) for t in new_faces))
    if new_vertices:
        vertices = np.vstack([vertices, *new_vertices])
    if new_faces:
        faces = np.vstack([faces, *new_faces])
    return vertices, faces, filled, added, left, largest_left


# ----------------------------------------------------------------------------------------------
# public API
# ----------------------------------------------------------------------------------------------


def _validate_arrays(vertices: np.ndarray, faces: np.ndarray, name: str) -> None:
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise MeshError(f"{name}: expected vertices of shape (V, 3), got {vertices.shape}")
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise MeshError(f"{name}: expected triangle faces of shape (F, 3), got {faces.shape}")
    if len(vertices) == 0 or len(faces) == 0:
        raise MeshError(
            f"{name}: empty mesh ({len(vertices)} vertices, {len(faces)} faces); "
            "expected at least one triangle"
        )
    bad = ~np.isfinite(vertices).all(axis=1)
    if bad.any():
        raise MeshError(
            f"{name}: {int(bad.sum())} vertices have NaN/inf coordinates "
            f"(first at index {int(np.flatnonzero(bad)[0])}); expected finite coordinates"
        )
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError(
            f"{name}: face indices out of range [0, {len(vertices)}); "
            f"got min {int(faces.min())}, max {int(faces.max())}"
        )


def repair_mesh(
    mesh: trimesh.Trimesh,
    *,
    name: str = "<mesh>",
    merge_tolerance: float = DEFAULT_MERGE_TOLERANCE,
    max_hole_edges: int = DEFAULT_MAX_HOLE_EDGES,
    keep: Literal["all", "largest"] = "all",
    require_watertight: bool = False,
) -> tuple[trimesh.Trimesh, RepairReport]:
    """Repair a triangle mesh into a watertight, outward-oriented solid where possible.

    Args:
        mesh: input mesh (not modified); only vertices (V, 3) and faces (F, 3) are used.
        name: file or object name used in error messages and the report.
        merge_tolerance: vertex merge distance relative to the bbox diagonal (see module doc).
        max_hole_edges: largest boundary loop (in edges) that is filled.
        keep: ``"all"`` components or only the ``"largest"`` by surface area.
        require_watertight: raise :class:`MeshError` when the result is not watertight or has
            (near) zero volume.

    Returns:
        The repaired mesh (a new ``trimesh.Trimesh``, ``process=False``) and its report.

    Raises:
        MeshError: empty mesh, NaN/inf vertices, bad indices; with ``require_watertight``, a
            mesh with holes larger than ``max_hole_edges`` or other defects, or a flat mesh.
    """
    if keep not in ("all", "largest"):
        raise ValueError(f"keep must be 'all' or 'largest', got {keep!r}")
    vertices = np.asarray(mesh.vertices, dtype=np.float64).copy()
    faces = np.asarray(mesh.faces, dtype=np.int64).copy()
    _validate_arrays(vertices, faces, name)
    n_v0, n_f0 = len(vertices), len(faces)
    watertight_before = is_watertight(faces)

    diag = float(np.linalg.norm(np.ptp(vertices[np.unique(faces)], axis=0)))
    tol = merge_tolerance * diag

    # 1. merge coincident (seam-split) vertices
    vertices, faces = _merge_vertices(vertices, faces, tol)
    merged = n_v0 - len(vertices)

    # 2. degenerate faces: repeated index, or numerically zero area
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 2] == faces[:, 0])
    a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    degenerate = repeated | (area <= tol * tol)
    faces = faces[~degenerate]
    n_degenerate = int(degenerate.sum())
    orig_index = np.flatnonzero(~degenerate)  # index of each surviving face in the input

    # 3. duplicate faces (same vertex set, any orientation): keep the first
    if len(faces):
        _, first = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)
        keep_mask = np.zeros(len(faces), dtype=bool)
        keep_mask[first] = True
    else:
        keep_mask = np.zeros(0, dtype=bool)
    n_duplicate = int((~keep_mask).sum())
    faces, orig_index = faces[keep_mask], orig_index[keep_mask]
    if len(faces) == 0:
        raise MeshError(f"{name}: no valid triangles remain after removing degenerate faces")

    # 5. components
    n_comp, labels = _face_components(faces)
    removed_components = 0
    if keep == "largest" and n_comp > 1:
        a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
        area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
        best = int(np.argmax(np.bincount(labels, weights=area, minlength=n_comp)))
        sel = labels == best
        faces, orig_index = faces[sel], orig_index[sel]
        removed_components = n_comp - 1

    # 4. unreferenced vertices (after component removal so debris vertices go too)
    vertices, faces, n_unref = _remove_unreferenced(vertices, faces)

    # 6. consistent winding
    faces, flipped = _fix_winding(faces)

    # 7. fill holes
    n_orig = len(faces)
    vertices, faces, holes_filled, hole_faces, unfilled, largest_unfilled = _fill_holes(
        vertices, faces, max_hole_edges
    )
    if holes_filled:
        # a filled hole can join patches whose windings were fixed independently
        faces, flipped_again = _fix_winding(faces)
        flipped = flipped ^ flipped_again[:n_orig]

    # 8. outward orientation per closed component
    n_comp, labels = _face_components(faces)
    inverted = 0
    for comp in range(n_comp):
        sel = labels == comp
        if not is_watertight(faces[sel]):
            continue
        if signed_volume(vertices, faces[sel]) < 0:
            faces[sel] = faces[sel][:, ::-1]
            flipped[sel[:n_orig]] ^= True
            inverted += 1

    edge_id, counts = _edge_groups(faces)
    non_manifold = int((counts > 2).sum())
    watertight = is_watertight(faces)
    volume = signed_volume(vertices, faces) if watertight else float("nan")

    report = RepairReport(
        name=name,
        input_vertices=n_v0,
        input_faces=n_f0,
        watertight_before=watertight_before,
        merge_tolerance=tol,
        merged_vertices=merged,
        removed_degenerate_faces=n_degenerate,
        removed_duplicate_faces=n_duplicate,
        removed_unreferenced_vertices=n_unref,
        removed_components=removed_components,
        components=n_comp,
        flipped_faces=int(flipped.sum()),
        inverted_components=inverted,
        holes_filled=holes_filled,
        hole_faces_added=hole_faces,
        unfilled_holes=unfilled,
        largest_unfilled_hole_edges=largest_unfilled,
        non_manifold_edges=non_manifold,
        output_vertices=len(vertices),
        output_faces=len(faces),
        watertight=watertight,
        volume=volume,
    )
    logger.debug("repair %s", report.summary())

    if require_watertight:
        _check_not_flat(vertices, volume, name)
        if not watertight:
            reasons = []
            if unfilled:
                reasons.append(
                    f"{unfilled} boundary loop(s) left open (largest {largest_unfilled} edges; "
                    f"max_hole_edges={max_hole_edges})"
                )
            if non_manifold:
                reasons.append(f"{non_manifold} non-manifold edges (shared by > 2 faces)")
            if not reasons:
                reasons.append("inconsistent orientation (non-orientable surface)")
            raise MeshError(
                f"{name}: cannot be made watertight: " + "; ".join(reasons)
                + ". Expected a closed surface; fill the holes or raise max_hole_edges."
            )

    out = trimesh.Trimesh(vertices=vertices, faces=faces, process=False, validate=False)
    return out, report


def _check_not_flat(vertices: np.ndarray, volume: float, name: str) -> None:
    """Raise MeshError for a planar vertex set, or a closed mesh of (near) zero volume."""
    centred = vertices - vertices.mean(axis=0)
    diag = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    thickness = float(np.linalg.svd(centred, compute_uv=False)[-1]) / np.sqrt(len(vertices))
    planar = thickness <= 1e-9 * diag
    if planar or (np.isfinite(volume) and not volume > _FLAT_VOLUME_FRACTION * diag**3):
        vol = f"{volume:.3e} m^3" if np.isfinite(volume) else "undefined (open)"
        raise MeshError(
            f"{name}: zero-volume (flat) mesh: volume {vol}, bbox diagonal {diag:.3e} m"
            f"{', all vertices coplanar' if planar else ''}; expected a solid with positive volume"
        )


def _check_extension(path: Path) -> str:
    ext = path.suffix.lower()
    if ext not in SUPPORTED_EXTENSIONS:
        raise MeshError(
            f"{path}: unsupported mesh extension {ext!r}; expected one of "
            + ", ".join(SUPPORTED_EXTENSIONS)
        )
    return ext


def _read_raw(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) float64 and faces (F, 3) int64 of a mesh file, scenes concatenated."""
    ext = _check_extension(path)
    if not path.exists():
        raise MeshError(f"{path}: mesh file not found")
    if not path.is_file():
        raise MeshError(f"{path}: expected a mesh file, found a directory or special file")
    try:
        loaded = trimesh.load(str(path), file_type=ext[1:], process=False, force=None)
    except Exception as exc:  # trimesh raises many types for malformed files
        raise MeshError(f"{path}: not a readable {ext[1:].upper()} mesh ({type(exc).__name__}: {exc})") from exc

    parts: list[tuple[np.ndarray, np.ndarray]] = []
    if isinstance(loaded, trimesh.Trimesh):
        parts.append((np.asarray(loaded.vertices), np.asarray(loaded.faces)))
    elif isinstance(loaded, trimesh.Scene):
        # bake each node's transform; non-triangle geometry (paths, point clouds) is skipped
        for node in loaded.graph.nodes_geometry:
            transform, geom_name = loaded.graph[node]
            geom = loaded.geometry.get(geom_name)
            if not isinstance(geom, trimesh.Trimesh):
                continue
            v = np.asarray(geom.vertices, dtype=np.float64)
            v = v @ transform[:3, :3].T + transform[:3, 3]
            parts.append((v, np.asarray(geom.faces)))
    if not parts or sum(len(f) for _, f in parts) == 0:
        raise MeshError(
            f"{path}: contains no triangles; expected a triangle mesh in {ext[1:].upper()} format"
        )
    vertices, faces, offset = [], [], 0
    for v, f in parts:
        vertices.append(np.asarray(v, dtype=np.float64).reshape(-1, 3))
        faces.append(np.asarray(f, dtype=np.int64).reshape(-1, 3) + offset)
        offset += len(v)
    return np.vstack(vertices), np.vstack(faces)


def load_mesh_with_report(
    path: str | os.PathLike,
    *,
    repair: bool = True,
    max_hole_edges: int = DEFAULT_MAX_HOLE_EDGES,
    merge_tolerance: float = DEFAULT_MERGE_TOLERANCE,
    keep: Literal["all", "largest"] = "all",
    require_watertight: bool = True,
) -> tuple[trimesh.Trimesh, RepairReport | None]:
    """Like :func:`load_mesh`, also returning the :class:`RepairReport` (None if ``repair=False``)."""
    path = Path(path)
    vertices, faces = _read_raw(path)
    name = str(path)
    raw = trimesh.Trimesh(vertices=vertices, faces=faces, process=False, validate=False)
    if not repair:
        _validate_arrays(vertices, faces, name)
        if require_watertight and not is_watertight(faces):
            raise MeshError(
                f"{name}: not watertight as stored and repair=False; expected a closed, "
                "consistently oriented surface (use repair=True)"
            )
        if require_watertight:
            _check_not_flat(vertices, signed_volume(vertices, faces), name)
        return raw, None
    mesh, report = repair_mesh(
        raw,
        name=name,
        merge_tolerance=merge_tolerance,
        max_hole_edges=max_hole_edges,
        keep=keep,
        require_watertight=require_watertight,
    )
    return mesh, report


def load_mesh(
    path: str | os.PathLike,
    *,
    repair: bool = True,
    max_hole_edges: int = DEFAULT_MAX_HOLE_EDGES,
    merge_tolerance: float = DEFAULT_MERGE_TOLERANCE,
    keep: Literal["all", "largest"] = "all",
    require_watertight: bool = True,
) -> trimesh.Trimesh:
    """Load an OBJ / PLY / STL / GLB / GLTF file as one triangle mesh (metres, as stored).

    Scene files (GLB/GLTF, multi-object OBJ) are concatenated into one mesh with node transforms
    applied; textures and materials are ignored. The file is always read with ``process=False``
    and repaired explicitly by :func:`repair_mesh` (see the module docstring for the steps).

    Args:
        path: mesh file.
        repair: run :func:`repair_mesh`; without it the mesh is returned as stored.
        max_hole_edges: largest boundary loop (edges) to fill.
        merge_tolerance: vertex merge distance relative to the bbox diagonal.
        keep: ``"all"`` components or the ``"largest"`` only.
        require_watertight: raise unless the result is a watertight solid of positive volume.

    Raises:
        MeshError: naming the file, for a missing file, an unknown extension, a file that is not
            a mesh, NaN/inf vertices, an empty mesh, and (``require_watertight``) a mesh with
            holes too large to fill or zero volume.
    """
    mesh, _ = load_mesh_with_report(
        path,
        repair=repair,
        max_hole_edges=max_hole_edges,
        merge_tolerance=merge_tolerance,
        keep=keep,
        require_watertight=require_watertight,
    )
    return mesh


def save_mesh(mesh: trimesh.Trimesh, path: str | os.PathLike) -> Path:
    """Write vertices and faces of ``mesh`` to ``path`` (format from the extension).

    Parent folders are created. Returns the path written.
    """
    path = Path(path)
    ext = _check_extension(path)
    if len(mesh.faces) == 0:
        raise MeshError(f"{path}: refusing to write an empty mesh")
    path.parent.mkdir(parents=True, exist_ok=True)
    plain = trimesh.Trimesh(
        vertices=np.asarray(mesh.vertices), faces=np.asarray(mesh.faces), process=False
    )
    try:
        plain.export(str(path), file_type=ext[1:])
    except Exception as exc:
        raise MeshError(f"{path}: could not write mesh ({type(exc).__name__}: {exc})") from exc
    return path
