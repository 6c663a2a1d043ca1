"""Area-uniform samples on a triangle mesh (the point sets the priors and the data engine see)."""

from __future__ import annotations

import numpy as np
import trimesh

__all__ = ["sample_surface"]


def sample_surface(mesh: trimesh.Trimesh, n: int, rng: np.random.Generator
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n points drawn area-uniformly on ``mesh``: (points (n, 3), face normals (n, 3), face ids
    (n,)). The draws from ``rng`` are: the faces (one ``choice``), then two ``random(n)``."""
    tri = np.asarray(mesh.triangles, dtype=np.float64)
    area = np.asarray(mesh.area_faces, dtype=np.float64)
    faces = rng.choice(len(area), size=n, p=area / area.sum())
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1  # fold the unit square onto the triangle
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    t = tri[faces]
    points = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
    return points, np.asarray(mesh.face_normals, dtype=np.float64)[faces], faces
