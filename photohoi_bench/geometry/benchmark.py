"""SDF grid benchmark: build time and error against brute force, per mesh.

``python -m photohoi_bench.geometry.benchmark [--objects mug,bin,...] [--ycb DIR] [--pitch 0.002]``
builds each grid without the cache (one process) and measures its values on ``--samples`` random
grid points against the exact distance to every triangle, with the sign from the winding number:
max and mean error within the exact band (3 pitches) and beyond it. Prints one line per mesh.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import trimesh

from photohoi_bench.geometry.sdf import build_sdf, point_triangle_distance, winding_number

#: the protocol's pitch (metrics.geometric.SDF_PITCH_M) and padding
DEFAULT_PITCH_M = 0.002
PADDING_M = 0.01
BAND_PITCHES = 3.0
DEFAULT_OBJECTS = "mug,bottle,banana,bin,cereal_box,tray,spoon"


def _brute_force(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    tri = np.asarray(mesh.vertices)[np.asarray(mesh.faces)]
    d = np.array([point_triangle_distance(np.repeat(p[None], len(tri), 0), tri[:, 0], tri[:, 1], tri[:, 2]).min() for p in points])
    inside = winding_number(np.asarray(mesh.vertices), np.asarray(mesh.faces), points) > 0.5
    return np.where(inside, -d, d)


def measure(mesh: trimesh.Trimesh, pitch: float, samples: int, seed: int = 0) -> dict:
    """Build time (s) and errors (mm) of one grid."""
    t0 = time.perf_counter()
    grid = build_sdf(mesh, pitch=pitch, padding=PADDING_M, use_cache=False)
    seconds = time.perf_counter() - t0
    pts = grid.grid_points().reshape(-1, 3)
    idx = np.random.default_rng(seed).choice(len(pts), min(samples, len(pts)), replace=False)
    exact = _brute_force(mesh, pts[idx])
    err = np.abs(grid.values.ravel()[idx].astype(np.float64) - exact) * 1e3
    band = np.abs(exact) <= BAND_PITCHES * pitch
    pick = lambda m, f: float(f(err[m])) if m.any() else float("nan")  # noqa: E731
    return {"faces": len(mesh.faces), "shape": grid.shape, "seconds": seconds,
            "band_max_mm": pick(band, np.max), "far_max_mm": pick(~band, np.max), "far_mean_mm": pick(~band, np.mean)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m photohoi_bench.geometry.benchmark", description=__doc__.splitlines()[0])
    parser.add_argument("--objects", default=DEFAULT_OBJECTS, help=f"library object ids (default {DEFAULT_OBJECTS}; '' for none)")
    parser.add_argument("--ycb", default=None, help="a folder of YCB .obj meshes (e.g. ../shared/data/ycb)")
    parser.add_argument("--pitch", type=float, default=DEFAULT_PITCH_M, help="grid pitch in metres (default 0.002)")
    parser.add_argument("--samples", type=int, default=400, help="grid points checked against brute force per mesh")
    args = parser.parse_args(argv)
    from photohoi_bench.geometry.mesh_io import load_mesh
    from photohoi_bench.objects import object_geometry

    meshes: list[tuple[str, trimesh.Trimesh]] = []
    for oid in [o for o in args.objects.split(",") if o]:
        m = object_geometry(oid).mesh
        meshes.append((oid, trimesh.Trimesh(np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces), process=False)))
    if args.ycb:
        meshes += [(p.stem, load_mesh(p)) for p in sorted(Path(args.ycb).glob("*.obj"))]
    for name, mesh in meshes:
        r = measure(mesh, args.pitch, args.samples)
        sys.stdout.write(f"{name:24s} faces {r['faces']:6d} grid {str(r['shape']):16s} {r['seconds']:7.2f} s  "
                         f"band max {r['band_max_mm']:.5f} mm  far max {r['far_max_mm']:.4f} mean {r['far_mean_mm']:.5f} mm\n")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
