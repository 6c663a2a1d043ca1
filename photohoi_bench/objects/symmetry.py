"""Rotational symmetry of an object about its canonical vertical axis, measured on its mesh.

Every canonical frame has z up and the xy bounding box centred on the origin (see
:mod:`photohoi_bench.objects.model`), so a turn about z through the origin is the only turn that
keeps the object standing where it stood. The order ``n`` of the symmetry (the object maps onto
itself under turns by ``2 pi / n``; 0 = under every turn, a body of revolution; 1 = none) is
measured, not declared (orders 0, 6, 4, 3, 2, 1 are told apart): rotated surface samples must lie within ``SYMMETRY_TOLERANCE_M`` (mean)
of the unrotated surface. A box with a square footprint has n = 4, any other box 2, a can 0, a
mug 1 (its handle).

Flips (a box turned upside down) are not included: they move the canonical origin (at the base)
to the top, so they are not the same start pose of the object.
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["SYMMETRY_TOLERANCE_M", "equivalent_yaw_error", "object_yaw_symmetry",
           "yaw_symmetry_order"]

#: mean distance (m) of rotated surface samples to the surface below which a turn is a symmetry
SYMMETRY_TOLERANCE_M = 1e-3
#: a body of revolution passes two turns that no low discrete order explains together
CONTINUOUS_PROBE_DEG = (27.0, 45.0)
SYMMETRY_SAMPLES = 800


def _rz(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_symmetry_order(mesh, tolerance: float = SYMMETRY_TOLERANCE_M, samples: int = SYMMETRY_SAMPLES) -> int:
    """Order of ``mesh``'s rotational symmetry about its frame's z axis: 0 continuous, n >= 2
    discrete, 1 none (see the module docstring). Deterministic (fixed sample seed)."""
    import trimesh

    pts = np.asarray(mesh.sample(samples, seed=0), dtype=np.float64)

    def moves(angle: float) -> float:
        # distance to the surface, not to the samples: no sampling floor
        return float(trimesh.proximity.closest_point(mesh, pts @ _rz(angle).T)[1].mean())

    if moves(np.radians(CONTINUOUS_PROBE_DEG[0])) < tolerance and moves(np.radians(CONTINUOUS_PROBE_DEG[1])) < tolerance:
        return 0
    if moves(np.pi) < tolerance:  # orders 4 and 6 contain the half turn
        if moves(np.pi / 2) < tolerance:
            return 4
        return 6 if moves(np.pi / 3) < tolerance else 2
    return 3 if moves(2 * np.pi / 3) < tolerance else 1


@functools.lru_cache(maxsize=128)
def _cached_order(object_id: str, params_key: tuple, scale: float) -> int:
    from photohoi_bench.objects import object_geometry

    mesh = object_geometry(object_id, dict(params_key)).mesh
    if scale != 1.0:
        mesh = mesh.copy()
        mesh.apply_scale(scale)
    return yaw_symmetry_order(mesh)


def object_yaw_symmetry(object_id: str, params=None, scale: float = 1.0) -> int:
    """:func:`yaw_symmetry_order` of a library object (or ``"mesh:<path>"``), cached per id,
    parameters and scale (the tolerance is absolute, so the scale matters)."""
    return _cached_order(object_id, tuple(sorted((params or {}).items())), float(scale))


def equivalent_yaw_error(rel: np.ndarray, order: int) -> float:
    """Smallest rotation angle (rad) between ``rel`` (3, 3), a rotation in the object's frame,
    and the object's symmetry turns about z of ``order`` (see :func:`yaw_symmetry_order`).

    For order 0 that is the tilt of the z axis (any turn about it is free); for order n the
    geodesic distance to the nearest turn by a multiple of 2 pi / n."""
    rel = np.asarray(rel, dtype=np.float64)
    if order == 0:
        return float(np.arccos(np.clip(rel[2, 2], -1.0, 1.0)))
    best = np.inf
    for k in range(max(int(order), 1)):
        r = _rz(-2 * np.pi * k / max(int(order), 1)) @ rel
        best = min(best, float(np.arccos(np.clip((np.trace(r) - 1) / 2, -1.0, 1.0))))
    return best
