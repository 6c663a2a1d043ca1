"""Labelled closed solids: the small geometry kernel the object builders are written in.

A :class:`Solid` is a closed, consistently wound triangle mesh with one integer part label per
face. Every constructor here returns a watertight solid, and every boolean keeps the labels
exactly: the labels travel through manifold3d as its per-triangle ``face_id``, which manifold
carries from each input triangle to every output triangle cut from it (face provenance, not a
nearest-surface guess). Internal to ``photohoi_bench.objects``; units are metres.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from photohoi_bench.core.errors import MeshError


@dataclass(frozen=True, eq=False)
class Solid:
    """A closed triangle mesh with part labels.

    vertices: (V, 3) float64 metres; faces: (F, 3) int64, outward winding; labels: (F,) int32.
    """

    vertices: np.ndarray
    faces: np.ndarray
    labels: np.ndarray

    def transformed(self, matrix: np.ndarray) -> Solid:
        """Apply a (4, 4) affine transform (a reflection flips the winding back)."""
        matrix = np.asarray(matrix, dtype=np.float64)
        vertices = self.vertices @ matrix[:3, :3].T + matrix[:3, 3]
        faces = self.faces[:, ::-1] if np.linalg.det(matrix[:3, :3]) < 0 else self.faces
        return Solid(vertices, np.ascontiguousarray(faces), self.labels)

    def translated(self, offset: Sequence[float]) -> Solid:
        return Solid(self.vertices + np.asarray(offset, dtype=np.float64), self.faces, self.labels)

    def with_label(self, label: int) -> Solid:
        return Solid(self.vertices, self.faces, np.full(len(self.faces), label, dtype=np.int32))

    def relabelled(self, rule: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> Solid:
        """Relabel by a geometric rule ``rule(face_normals, face_centroids) -> (F,) labels``."""
        labels = np.asarray(rule(self.face_normals(), self.face_centroids()), dtype=np.int32)
        return Solid(self.vertices, self.faces, labels)

    def face_centroids(self) -> np.ndarray:
        return self.vertices[self.faces].mean(axis=1)

    def face_normals(self) -> np.ndarray:
        tri = self.vertices[self.faces]
        normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        return normals / np.where(length > 0, length, 1.0)

    def signed_volume(self) -> float:
        tri = self.vertices[self.faces]
        return float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0)


def _oriented(vertices: np.ndarray, faces: np.ndarray, labels: np.ndarray) -> Solid:
    """Wrap arrays as a solid, flipping the winding if the enclosed volume came out negative."""
    solid = Solid(np.asarray(vertices, np.float64), np.asarray(faces, np.int64),
                  np.asarray(labels, np.int32))
    if solid.signed_volume() < 0:
        solid = Solid(solid.vertices, np.ascontiguousarray(solid.faces[:, ::-1]), solid.labels)
    return solid


# ----------------------------------------------------------------------------------------------
# Profiles and surfaces of revolution
# ----------------------------------------------------------------------------------------------
class Profile:
    """A 2D polyline in the (r, z) half-plane with one part label per segment.

    Written as a path: ``start`` then ``line_to`` / ``arc`` / ``points_to``. Consecutive
    duplicate points are dropped so that no degenerate ring appears.
    """

    def __init__(self, r: float, z: float) -> None:
        self.points: list[tuple[float, float]] = [(float(r), float(z))]
        self.labels: list[int] = []

    def _add(self, r: float, z: float, label: int) -> None:
        last = self.points[-1]
        if abs(last[0] - r) < 1e-9 and abs(last[1] - z) < 1e-9:
            return
        self.points.append((float(r), float(z)))
        self.labels.append(int(label))

    def line_to(self, r: float, z: float, label: int, pieces: int = 1) -> Profile:
        r0, z0 = self.points[-1]
        for s in np.linspace(0.0, 1.0, pieces + 1)[1:]:
            self._add(r0 + (r - r0) * s, z0 + (z - z0) * s, label)
        return self

    def arc(self, center: tuple[float, float], radius: float, start_deg: float, end_deg: float,
            label: int, pieces: int) -> Profile:
        """Arc around ``center``; the path must already sit at the arc's start point."""
        for a in np.radians(np.linspace(start_deg, end_deg, pieces + 1)[1:]):
            self._add(center[0] + radius * np.cos(a), center[1] + radius * np.sin(a), label)
        return self

    def points_to(self, points: np.ndarray, label: int) -> Profile:
        for r, z in np.asarray(points, dtype=np.float64):
            self._add(r, z, label)
        return self

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.points, dtype=np.float64), np.asarray(self.labels, dtype=np.int32)


def revolve(profile: Profile, sections: int, closed_loop: bool = False,
            loop_label: int | None = None) -> Solid:
    """Revolve an (r, z) profile about the z axis into a closed solid.

    An open profile must start and end on the axis (r = 0; those become single pole vertices)
    and keep r > 0 in between. A ``closed_loop`` profile (a ring cross-section, r > 0 everywhere)
    is closed from its last point back to its first with ``loop_label``. The profile must not
    cross itself. Face labels come from the profile segment each face was swept from.
    """
    points, labels = profile.arrays()
    if closed_loop:
        labels = np.append(labels, labels[-1] if loop_label is None else loop_label)
        points = np.vstack([points, points[:1]])
        if np.any(points[:, 0] <= 0):
            raise MeshError("revolve: a closed-loop profile must stay off the axis (r > 0)")
    else:
        if abs(points[0, 0]) > 1e-12 or abs(points[-1, 0]) > 1e-12:
            raise MeshError("revolve: an open profile must start and end on the axis (r = 0)")
        if np.any(points[1:-1, 0] <= 0):
            raise MeshError("revolve: interior profile points must have r > 0")
    _check_simple(points)
    theta = 2.0 * np.pi * np.arange(sections) / sections
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    rows = points[:-1] if closed_loop else points  # the closing point repeats row 0
    n_rows = len(rows)
    pole = np.zeros(n_rows, dtype=bool)
    if not closed_loop:
        pole[[0, -1]] = True
    # vertex index of (row, k); pole rows collapse to one vertex
    index = np.zeros((n_rows, sections), dtype=np.int64)
    vertices: list[np.ndarray] = []
    count = 0
    for i, (r, z) in enumerate(rows):
        if pole[i]:
            vertices.append(np.array([[0.0, 0.0, z]]))
            index[i] = count
            count += 1
        else:
            vertices.append(np.column_stack([r * cos_t, r * sin_t, np.full(sections, z)]))
            index[i] = count + np.arange(sections)
            count += sections
    faces, face_labels = [], []
    k = np.arange(sections)
    k1 = (k + 1) % sections
    for seg, label in enumerate(labels):
        i, j = seg, (seg + 1) % n_rows
        a, b, c, d = index[i, k], index[j, k], index[j, k1], index[i, k1]
        if not pole[i]:
            # with row j a pole only this triangle survives (a, b, d)
            tri = np.column_stack([a, b, d]) if pole[j] else None
            if tri is None:
                faces += [np.column_stack([a, b, c]), np.column_stack([a, c, d])]
                face_labels += [np.full(2 * sections, label)]
            else:
                faces.append(tri)
                face_labels.append(np.full(sections, label))
        elif not pole[j]:
            faces.append(np.column_stack([a, b, c]))
            face_labels.append(np.full(sections, label))
    return _oriented(np.vstack(vertices), np.vstack(faces), np.concatenate(face_labels))


def _check_simple(points: np.ndarray) -> None:
    """Raise if two non-adjacent segments of the (r, z) polyline cross (the solid would
    overlap itself while still looking watertight)."""
    a, b = points[:-1], points[1:]
    n = len(a)

    def orient(p, q, r):
        return ((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))

    i, j = np.triu_indices(n, k=2)
    closed = np.allclose(points[0], points[-1])
    keep = ~((i == 0) & (j == n - 1)) if closed else np.ones(len(i), bool)
    i, j = i[keep], j[keep]
    o1, o2 = orient(a[i], b[i], a[j]), orient(a[i], b[i], b[j])
    o3, o4 = orient(a[j], b[j], a[i]), orient(a[j], b[j], b[i])
    crossing = (o1 * o2 < 0) & (o3 * o4 < 0)
    if np.any(crossing):
        k = int(np.flatnonzero(crossing)[0])
        raise MeshError(f"revolve: profile segments {i[k]} and {j[k]} cross")


def offset_polyline(points: np.ndarray, distance: float) -> np.ndarray:
    """Offset a 2D polyline by ``distance`` along its left-hand normals (vertex-averaged)."""
    points = np.asarray(points, dtype=np.float64)
    tangents = np.gradient(points, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    normals = np.column_stack([-tangents[:, 1], tangents[:, 0]])
    return points + distance * normals


# ----------------------------------------------------------------------------------------------
# Convex pieces
# ----------------------------------------------------------------------------------------------
def convex_hull(points: np.ndarray, label: int = 0) -> Solid:
    """The convex hull of a point cloud as a labelled solid."""
    import trimesh

    hull = trimesh.convex.convex_hull(np.asarray(points, dtype=np.float64))
    return _oriented(hull.vertices, hull.faces, np.full(len(hull.faces), label))


def box(lo: Sequence[float], hi: Sequence[float], label: int = 0) -> Solid:
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    return convex_hull(corners, label)


def rounded_rect_ring(half_x: float, half_y: float, corner_radius: float, z: float,
                      corner_segments: int) -> np.ndarray:
    """(4 * (corner_segments + 1), 3) points of a rounded rectangle at height z, centred on 0."""
    corner_radius = min(corner_radius, half_x, half_y)
    points = []
    for cx, cy, a0 in ((1, 1, 0.0), (-1, 1, 90.0), (-1, -1, 180.0), (1, -1, 270.0)):
        centre = (cx * (half_x - corner_radius), cy * (half_y - corner_radius))
        for a in np.radians(np.linspace(a0, a0 + 90.0, corner_segments + 1)):
            points.append((centre[0] + corner_radius * np.cos(a),
                           centre[1] + corner_radius * np.sin(a), z))
    return np.asarray(points)


def rounded_frustum(bottom_half: tuple[float, float], top_half: tuple[float, float],
                    z0: float, z1: float, corner_radius_bottom: float, corner_radius_top: float,
                    corner_segments: int = 8, label: int = 0) -> Solid:
    """A convex rounded-rectangle prism/frustum between heights z0 and z1 (vertical edges round)."""
    ring0 = rounded_rect_ring(*bottom_half, corner_radius_bottom, z0, corner_segments)
    ring1 = rounded_rect_ring(*top_half, corner_radius_top, z1, corner_segments)
    return convex_hull(np.vstack([ring0, ring1]), label)


def rounded_box(extents: Sequence[float], radius: float, segments: int = 6,
                label: int = 0) -> Solid:
    """A box centred on 0 with every edge and corner rounded by ``radius`` (hull of 8 spheres)."""
    half = np.asarray(extents, dtype=np.float64) / 2.0
    radius = float(min(radius, half.min() * 0.999))
    # one octant of a sphere per corner, sampled on a (segments+1)^2 latitude-longitude grid
    u = np.linspace(0.0, np.pi / 2, segments + 1)
    lat, lon = np.meshgrid(u, u)
    octant = np.column_stack([(np.cos(lat) * np.cos(lon)).ravel(),
                              (np.cos(lat) * np.sin(lon)).ravel(), np.sin(lat).ravel()])
    points = []
    for signs in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).T.reshape(-1, 3):
        points.append(signs * (half - radius) + radius * octant * signs)
    return convex_hull(np.unique(np.round(np.vstack(points), 12), axis=0), label)


def ellipsoid(center: Sequence[float], radii: Sequence[float], subdivisions: int = 3,
              label: int = 0) -> Solid:
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    vertices = sphere.vertices * np.asarray(radii, np.float64) + np.asarray(center, np.float64)
    return _oriented(vertices, sphere.faces, np.full(len(sphere.faces), label))


def hull_of_sections(stations: Sequence[tuple[Sequence[float], float, float]],
                     segments: int = 16, label: int = 0) -> Solid:
    """Convex hull of ellipses ``(centre, half_width_y, half_height_z)`` in planes x = const."""
    phi = 2.0 * np.pi * np.arange(segments) / segments
    points = []
    for centre, half_y, half_z in stations:
        c = np.asarray(centre, np.float64)
        points.append(np.column_stack([np.full(segments, c[0]), c[1] + half_y * np.cos(phi),
                                       c[2] + half_z * np.sin(phi)]))
    return convex_hull(np.vstack(points), label)


# ----------------------------------------------------------------------------------------------
# Swept tubes
# ----------------------------------------------------------------------------------------------
def tube(centres: np.ndarray, normals: np.ndarray, binormals: np.ndarray,
         ring_radii: np.ndarray, station_labels: np.ndarray, start_pole: np.ndarray,
         end_cap_label: int) -> Solid:
    """A closed tube through rings ``centres[i] + ring_radii[i, j] * (cos n + sin b)``.

    ``ring_radii`` is (N, M): station i, angle j (angles 2 pi j / M). The start is closed by a
    pole vertex at ``start_pole`` (a rounded tip), the end by a flat fan cap around the last
    centre. ``station_labels`` (N,) labels the band between station i-1 and i (index 0 labels
    the pole fan); ``end_cap_label`` labels the flat end.
    """
    n, m = ring_radii.shape
    phi = 2.0 * np.pi * np.arange(m) / m
    rings = (centres[:, None, :]
             + ring_radii[:, :, None] * (np.cos(phi)[None, :, None] * normals[:, None, :]
                                         + np.sin(phi)[None, :, None] * binormals[:, None, :]))
    vertices = np.vstack([rings.reshape(-1, 3), np.asarray(start_pole)[None], centres[-1][None]])
    start_v, end_v = n * m, n * m + 1
    j = np.arange(m)
    j1 = (j + 1) % m
    faces = [np.column_stack([np.full(m, start_v), j1, j])]
    labels = [np.full(m, station_labels[0])]
    for i in range(1, n):
        a, b = (i - 1) * m + j, (i - 1) * m + j1
        c, d = i * m + j1, i * m + j
        faces += [np.column_stack([a, b, c]), np.column_stack([a, c, d])]
        labels.append(np.full(2 * m, station_labels[i]))
    last = (n - 1) * m
    faces.append(np.column_stack([np.full(m, end_v), last + j, last + j1]))
    labels.append(np.full(m, end_cap_label))
    return _oriented(vertices, np.vstack(faces), np.concatenate(labels))


# ----------------------------------------------------------------------------------------------
# Booleans (manifold3d), labels carried as face ids
# ----------------------------------------------------------------------------------------------
def _to_manifold(solid: Solid):
    import manifold3d

    mesh = manifold3d.Mesh64(
        vert_properties=np.array(solid.vertices, dtype=np.float64, order="C"),
        tri_verts=np.array(solid.faces, dtype=np.uint64, order="C"),
        face_id=np.array(solid.labels, dtype=np.uint64, order="C"),
    )
    manifold = manifold3d.Manifold(mesh)
    if manifold.status() != manifold3d.Error.NoError:
        raise MeshError(f"boolean input is not a closed manifold ({manifold.status()})")
    return manifold


def _from_manifold(manifold) -> Solid:
    import manifold3d

    if manifold.status() != manifold3d.Error.NoError:
        raise MeshError(f"boolean failed ({manifold.status()})")
    mesh = manifold.to_mesh64()
    # copies: manifold hands out read-only views of its own buffers
    vertices = np.array(np.asarray(mesh.vert_properties)[:, :3], dtype=np.float64)
    faces = np.array(mesh.tri_verts, dtype=np.int64)
    labels = np.array(mesh.face_id, dtype=np.int32)
    if len(labels) != len(faces):
        raise MeshError("boolean lost the per-face labels")
    return Solid(vertices, faces, labels)


def union(*solids: Solid) -> Solid:
    import manifold3d

    return _from_manifold(manifold3d.Manifold.batch_boolean(
        [_to_manifold(s) for s in solids], manifold3d.OpType.Add))


def difference(solid: Solid, *cutters: Solid) -> Solid:
    result = _to_manifold(solid)
    for cutter in cutters:
        result = result - _to_manifold(cutter)
    return _from_manifold(result)


def intersection(a: Solid, b: Solid) -> Solid:
    return _from_manifold(_to_manifold(a) ^ _to_manifold(b))


def rotation_about(axis: str, angle_rad: float) -> np.ndarray:
    """A (4, 4) rotation about a coordinate axis."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    matrix = np.eye(4)
    matrix[i, i], matrix[i, j], matrix[j, i], matrix[j, j] = c, -s, s, c
    return matrix
