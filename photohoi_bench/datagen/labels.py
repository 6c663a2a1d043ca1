"""Labels for the priors: surface samples, per-point contact maps and coarse affordance labels.

- :func:`sample_surface`: M points on the object surface, area-uniform (faces drawn with
  probability proportional to area, uniform barycentric coordinates), each with its face's
  outward normal and part label; deterministic for the generator state.
- :func:`hand_surface_points`: a dense sampling of the posed hand surface (vertices, edge
  midpoints and face centroids, spacing ~2.5 mm on the rig) for distance queries.
- :func:`contact_map`: per object point, the distance d_j to the hand surface (nearest of those
  hand points, so it overestimates the true point-to-surface distance by at most ~1.3 mm) and the
  contact probability ``c_j = exp(-0.5 (d_j / CONTACT_SIGMA_M)^2)`` with ``CONTACT_SIGMA_M`` = 4 mm
  (c = 1 on the hand surface, 0.46 at 5 mm, the CR threshold; 0.04 at 1 cm). Points inside the
  hand count d = 0.
- Affordance labels per action come from :func:`photohoi_bench.objects.affordance.affordance_classes`
  (AVOID 0 / NEUTRAL 1 / TARGET 2 per point).
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree
from photohoi_bench.geometry.sampling import sample_surface as area_uniform_samples

__all__ = ["CONTACT_SIGMA_M", "contact_map", "hand_surface_points", "sample_surface"]

CONTACT_SIGMA_M = 0.004


def sample_surface(mesh: trimesh.Trimesh, face_labels: np.ndarray, m: int,
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points (M, 3), normals (M, 3), part labels (M,) int32) area-uniform on ``mesh``."""
    points, normals, faces = area_uniform_samples(mesh, m, rng)
    return points, normals, np.asarray(face_labels, dtype=np.int32)[faces]


def hand_surface_points(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V + E + F, 3) points on one posed hand surface: vertices (V, 3), faces (F, 3)."""
    tri = vertices[faces]
    edges = np.concatenate([(tri[:, 0] + tri[:, 1]) / 2, (tri[:, 1] + tri[:, 2]) / 2, (tri[:, 2] + tri[:, 0]) / 2])
    return np.concatenate([vertices, edges, tri.mean(axis=1)])


def contact_map(object_points: np.ndarray, hand_vertices: np.ndarray, hand_faces: np.ndarray,
                object_sdf_at_hand: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(distance (M,) m, contact probability (M,)) of object points to one posed hand surface.

    object_points (M, 3); hand_vertices (V, 3); hand_faces (F, 3). ``object_sdf_at_hand`` is not
    needed (kept for API symmetry); see the module docstring for the definition.
    """
    pts = hand_surface_points(np.asarray(hand_vertices, np.float64), np.asarray(hand_faces))
    d, _ = cKDTree(pts).query(object_points)
    d = np.asarray(d, dtype=np.float64)
    return d, np.exp(-0.5 * (d / CONTACT_SIGMA_M) ** 2)
