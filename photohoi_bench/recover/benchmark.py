"""Recovery error of ``rgbd-v1`` on rendered photos of the protocol scenes (issue #9).

``python -m photohoi_bench.recover.benchmark [--scenes ID,..] [--noise-mm 0,2,5] [--out FILE]``

For every protocol scene: render the synthetic photo from the scene camera
(:mod:`photohoi_bench.recover.synthetic_photos`), add zero-mean Gaussian depth noise of
sigma = 0, 2, 5 mm per pixel (seeded by scene and level), recover the scene with the
ground-truth masks, depth and camera pose, and compare every recovered object with its
ground truth:

- translation error (mm): |t_rec - t_gt|, the canonical origins (centre of the footprint's
  bounding box, on the table);
- rotation error (deg): the geodesic angle of R_rec^T R_gt, minimised over the object's
  rotational symmetries about its vertical axis (:func:`~photohoi_bench.recover.rgbd.rotational_symmetry`:
  continuous symmetry -> tilt of the vertical axis only; n-fold -> min over the n rotations);
- scale error (%): |s_rec / s_gt - 1| x 100 (same library variant, so scales compare);
- Chamfer distance (mm): (mean_a d(a, S_gt) + mean_b d(b, S_rec)) / 2, with 2,000 surface samples
  a of the recovered world mesh S_rec and b of the ground truth S_gt, and d the distance to the
  other mesh's surface (symmetric, not squared; no sampling floor).

Per object category (library id) the mean and median of each are written as a Markdown table
(``reports/recovery/recovery-seed0.md`` by default) with the run's timing.
"""

from __future__ import annotations

import argparse
import logging
import os
import time
from pathlib import Path

import numpy as np

from photohoi_bench.core.types import SceneObject

logger = logging.getLogger(__name__)

__all__ = ["object_errors", "rotation_error_deg", "chamfer_mm", "run_benchmark", "format_table", "main"]

NOISE_LEVELS_MM = (0.0, 2.0, 5.0)
DEFAULT_OUT = Path(__file__).resolve().parents[2] / "reports" / "recovery" / "recovery-seed0.md"


def rotation_error_deg(r_rec: np.ndarray, r_gt: np.ndarray, symmetry: int = 1) -> float:
    """Geodesic angle (deg) between rotations, symmetry-aware about the canonical z axis (0 = continuous)."""
    if symmetry == 0:
        z_rec, z_gt = r_rec[:, 2], r_gt[:, 2]
        return float(np.degrees(np.arccos(np.clip(z_rec @ z_gt, -1.0, 1.0))))
    best = np.inf
    for k in range(max(symmetry, 1)):
        a = 2 * np.pi * k / max(symmetry, 1)
        rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
        rel = r_rec.T @ r_gt @ rz
        best = min(best, float(np.degrees(np.arccos(np.clip((np.trace(rel) - 1) / 2, -1.0, 1.0)))))
    return best


def chamfer_mm(mesh_a, mesh_b, n: int = 2000, seed: int = 0) -> float:
    """Symmetric mean surface distance (mm): samples of each mesh to the other's surface (module docstring)."""
    import trimesh

    a = np.asarray(mesh_a.sample(n, seed=seed))
    b = np.asarray(mesh_b.sample(n, seed=seed + 1))
    d_ab = trimesh.proximity.closest_point(mesh_b, a)[1]
    d_ba = trimesh.proximity.closest_point(mesh_a, b)[1]
    return 1e3 * 0.5 * (float(d_ab.mean()) + float(d_ba.mean()))


def object_errors(rec: SceneObject, gt: SceneObject) -> dict[str, float]:
    """The four errors of one recovered object against its ground truth."""
    from photohoi_bench.recover.rgbd import rotational_symmetry
    from photohoi_bench.recover.scene_files import scene_object_mesh

    sym = rotational_symmetry(gt.object_id) if not gt.object_id.startswith("mesh:") else 1
    return {
        "translation_mm": 1e3 * float(np.linalg.norm(rec.pose.translation - gt.pose.translation)),
        "rotation_deg": rotation_error_deg(rec.pose.rotation_matrix, gt.pose.rotation_matrix, sym),
        "scale_pct": 100.0 * abs(rec.pose.scale / gt.pose.scale - 1.0),
        "chamfer_mm": chamfer_mm(scene_object_mesh(rec), scene_object_mesh(gt)),
    }


def run_benchmark(scene_ids: list[str] | None = None, noise_levels_mm=NOISE_LEVELS_MM, *, seed: int = 0, backend_options: dict | None = None) -> list[dict]:
    """One row per (noise level, scene, object): the errors and the object's category."""
    from photohoi_bench.objects import get_object
    from photohoi_bench.recover.rgbd import RGBDRecovery
    from photohoi_bench.recover.scene_files import load_scene, scene_paths
    from photohoi_bench.recover.synthetic_photos import add_depth_noise, render_scene_photo

    ids = scene_ids or list(scene_paths())
    backend = RGBDRecovery(seed=seed, **(backend_options or {}))
    rows = []
    for si, sid in enumerate(ids):
        scene = load_scene(sid)
        t0 = time.perf_counter()
        photo = render_scene_photo(scene)
        t_render = time.perf_counter() - t0
        for level in noise_levels_mm:
            noisy = add_depth_noise(photo, level * 1e-3, seed=seed * 1000 + si * 10 + int(level))
            t0 = time.perf_counter()
            result = backend.recover_with_report(noisy)
            t_rec = time.perf_counter() - t0
            for o in result.scene.objects:
                gt = scene.object(o.instance_id)
                err = object_errors(o, gt)
                rows.append({"scene": sid, "noise_mm": level, "instance": o.instance_id, "object": gt.object_id,
                             "category": get_object(gt.object_id).category, "recover_s": t_rec, "render_s": t_render, **err})
            hidden = sorted({o.instance_id for o in scene.objects} - {o.instance_id for o in result.scene.objects})
            if hidden:
                logger.info("%s: hidden from the camera, not recovered: %s", sid, hidden)
            logger.info("%s noise %.0f mm: %d objects in %.1f s", sid, level, len(result.scene.objects), t_rec)
    return rows


_METRICS = (("translation_mm", "trans. (mm)"), ("rotation_deg", "rot. (deg)"), ("scale_pct", "scale (%)"), ("chamfer_mm", "Chamfer (mm)"))


def format_table(rows: list[dict], *, title: str = "", elapsed_s: float | None = None) -> str:
    """Markdown: per noise level, per library object (and overall), mean / median of each error."""
    lines = [f"# {title}" if title else "# Recovery error", ""]
    lines += [
        "Backend `rgbd-v1` on synthetic photos (MuJoCo, 640 x 480, the scene cameras) of the protocol scenes,",
        "ground-truth masks, depth and camera pose; Gaussian depth noise per pixel. Cells: mean / median.",
        "Rotation error is symmetry-aware (continuous symmetry about the vertical: tilt only). Regenerate with",
        "`python -m photohoi_bench.recover.benchmark`.",
        "",
    ]
    scenes = sorted({r["scene"] for r in rows})
    lines.append(f"Scenes: {len(scenes)}; objects recovered per noise level: {len([r for r in rows if r['noise_mm'] == rows[0]['noise_mm']]) if rows else 0}.")
    if elapsed_s is not None:
        lines.append(f"Run time: {elapsed_s:.0f} s in all (render + recover + scoring, 1 process).")
    lines.append("")
    header = "| object | n | " + " | ".join(h for _, h in _METRICS) + " |"
    sep = "|---|---:|" + "---:|" * len(_METRICS)
    for level in sorted({r["noise_mm"] for r in rows}):
        sub = [r for r in rows if r["noise_mm"] == level]
        rec_s = np.mean([r["recover_s"] for r in {(r["scene"]): r for r in sub}.values()])
        lines += [f"## Depth noise {level:g} mm", "", f"Mean recovery time per scene: {rec_s:.2f} s.", "", header, sep]
        groups = sorted({r["object"] for r in sub})
        for g in [*groups, "all"]:
            rs = sub if g == "all" else [r for r in sub if r["object"] == g]
            cells = [f"{np.mean([r[k] for r in rs]):.1f} / {np.median([r[k] for r in rs]):.1f}" for k, _ in _METRICS]
            name = "**all**" if g == "all" else f"{g} ({rs[0]['category']})"
            lines.append(f"| {name} | {len(rs)} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    p = argparse.ArgumentParser(prog="python -m photohoi_bench.recover.benchmark", description=__doc__.split("\n")[0])
    p.add_argument("--scenes", default=None, help="comma-separated scene ids (default: all)")
    p.add_argument("--noise-mm", default="0,2,5", help="depth noise levels, mm (default 0,2,5)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=str(DEFAULT_OUT), help=f"Markdown table (default {DEFAULT_OUT})")
    p.add_argument("-v", "--verbose", action="store_true")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    t0 = time.perf_counter()
    rows = run_benchmark(args.scenes.split(",") if args.scenes else None, tuple(float(x) for x in args.noise_mm.split(",")), seed=args.seed)
    table = format_table(rows, title=f"Recovery error, rgbd-v1, seed {args.seed}", elapsed_s=time.perf_counter() - t0)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(table)
    logger.warning("wrote %s", out)
    import sys

    sys.stdout.write(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
