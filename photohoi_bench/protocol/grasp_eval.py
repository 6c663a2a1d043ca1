"""Static grasp evaluation of PhotoHOI and its ablations on geometry the priors never saw.

Objects: the protocol's object instances (the exact variants the data engine's corpus holds
out) and, where ``../shared/data/ycb`` (or ``--ycb``) is present, the ten scanned YCB meshes.
For each object, method and seed, the method's grasp of the object standing on a table
(``PhotoHOIMethod.grasp_in_object_frame``, action ``pick_up``) is

- **validated in physics** like the data engine's grasps (``sim.grasp_tests``: the six-direction
  hold test, then lift-and-shake; success = both pass);
- **measured**: IV (cm^3, 5 mm voxels), ID (mm), CR (%) of the static grasp and SP (mm), the
  benchmark's definitions (``metrics.geometric``);
- **timed** (grasp synthesis only, warm caches: the first grasp of an object also builds its hulls).

Run: ``python -m photohoi_bench.protocol.grasp_eval --seeds 2 --out reports/grasps/grasp-eval-seed0.md``.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import numpy as np

logger = logging.getLogger(__name__)

__all__ = ["evaluate_grasps", "main"]

METHODS = ("photohoi-v1", "photohoi-no-contact-prior", "photohoi-no-hand-prior", "photohoi-no-latent-opt")
DEFAULT_YCB = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "ycb"


def _objects(ycb_dir: Path | None) -> list[tuple[str, str, dict, float]]:
    """(set, object id, params, scale): the protocol instances, then the YCB meshes."""
    from photohoi_bench.datagen.corpus import protocol_instances

    out, seen = [], set()
    for object_id, params, scale in protocol_instances():
        key = (object_id, tuple(sorted(params.items())), scale)
        if key in seen:
            continue
        seen.add(key)
        out.append(("held-out variant", object_id, dict(params), float(scale)))
    if ycb_dir is not None and ycb_dir.is_dir():
        for f in sorted(ycb_dir.glob("*.obj")):
            out.append(("ycb", f"mesh:{f.resolve()}", {}, 1.0))
    return out


def evaluate_grasps(methods=METHODS, seeds: int = 2, ycb_dir: Path | None = DEFAULT_YCB, objects: list | None = None) -> list[dict]:
    """One row per (object, method, seed) (module docstring)."""
    from photohoi_bench.geometry import rotations as rot
    from photohoi_bench.hand import default_rig, euler_to_hand_pose, forward, make_params
    from photohoi_bench.methods.contract import get_method
    from photohoi_bench.metrics.geometric import (
        contact_ratio, interpenetration_depth, interpenetration_volume, prepare_object, self_penetration_depth,
    )
    from photohoi_bench.objects import object_geometry
    from photohoi_bench.sim.grasp_tests import hold_test, lift_and_shake_test

    rig = default_rig()
    rows = []
    for kind, object_id, params, scale in objects or _objects(ycb_dir):
        geom = object_geometry(object_id, params)
        if scale != 1.0:
            from dataclasses import replace

            mesh = geom.mesh.copy()
            mesh.apply_scale(scale)
            geom = replace(geom, mesh=mesh)
        measure = prepare_object(geom.mesh, name=object_id)
        z_min = float(geom.mesh.bounds[0][2])
        support = (np.array([0.0, 0.0, 1.0]), z_min)
        name = Path(object_id[5:]).stem if object_id.startswith("mesh:") else object_id
        for method_name in methods:
            method = get_method(method_name)
            for seed in range(seeds):
                t0 = time.perf_counter()
                try:
                    euler, wr, wt, fig = method.grasp_in_object_frame(object_id, params, scale, "pick_up", support, seed)
                except Exception as exc:  # noqa: BLE001 - a failed synthesis is a failed grasp
                    rows.append({"set": kind, "object": name, "method": method_name, "seed": seed, "success": False,
                                 "error": f"{type(exc).__name__}: {exc}"})
                    continue
                dt = time.perf_counter() - t0
                # the table at the object's lowest point: move object and hand so it is at z = 0
                lift = np.array([0.0, 0.0, -z_min])
                p = make_params(euler_to_hand_pose(rig, euler[None]), rot.matrix_to_axis_angle(wr[None]), (wt + lift)[None])
                pose = np.eye(4)
                pose[:3, 3] = lift
                hold = hold_test(rig, p, geom, pose)
                shake = lift_and_shake_test(rig, p, geom, pose) if hold.passed else None
                p_obj = make_params(euler_to_hand_pose(rig, euler[None]), rot.matrix_to_axis_angle(wr[None]), wt[None])
                v = forward(rig, p_obj).vertices
                rows.append({
                    "set": kind, "object": name, "method": method_name, "seed": seed,
                    "success": bool(hold.passed and shake is not None and shake.passed), "held": bool(hold.passed),
                    "iv_cm3": float(np.mean(interpenetration_volume(v, np.asarray(rig.faces), measure)) * 1e6),
                    "id_mm": float(np.mean(interpenetration_depth(v, measure)) * 1e3),
                    "cr_percent": float(np.mean(contact_ratio(v, measure)) * 100.0),
                    "sp_mm": float(np.max(self_penetration_depth(rig, p_obj)) * 1e3),
                    "synthesis_s": dt,
                })
                logger.info("%s %s seed %d: %s", name, method_name, seed, rows[-1])
    return rows


def _methods(rows: list[dict]) -> list[str]:
    """The methods of ``rows`` in the order they first appear (the command's order)."""
    return list(dict.fromkeys(r["method"] for r in rows))


def _table(rows: list[dict], group: str | None) -> list[str]:
    keys = ("success", "iv_cm3", "id_mm", "cr_percent", "sp_mm", "synthesis_s")
    out = ["| set | method | grasps | success % | IV cm^3 ↓ | ID mm ↓ | CR % ↑ | SP mm ↓ | synthesis s |",
           "| :--- | :--- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    sets = sorted({r["set"] for r in rows}) if group else ["all"]
    for s in sets:
        for m in _methods(rows):
            rs = [r for r in rows if r["method"] == m and (group is None or r["set"] == s)]
            if not rs:
                continue
            ok = [r for r in rs if "iv_cm3" in r]
            mean = lambda k: float(np.mean([r[k] for r in ok])) if ok else float("nan")
            out.append(f"| {s} | {m} | {len(rs)} | {100.0 * np.mean([r['success'] for r in rs]):.1f} | "
                       + " | ".join(f"{mean(k):.2f}" for k in keys[1:]) + " |")
    return out


def write_report(rows: list[dict], path: Path, command: str) -> None:
    lines = ["# Static grasp evaluation: PhotoHOI and its ablations on unseen geometry", "",
             f"Regenerate: `{command}`", "",
             "Success = the six-direction hold test and lift-and-shake both pass (the data engine's validation). "
             "Measures of the static grasp in the object frame; SP = deepest capsule-pair overlap.", "",
             *_table(rows, "set"), "", "## Per object (success % over methods' seeds)", "",
             "| object | set | " + " | ".join(_methods(rows)) + " |", "| :--- | :--- |" + " ---: |" * len(_methods(rows))]
    for obj in sorted({(r["object"], r["set"]) for r in rows}):
        cells = []
        for m in _methods(rows):
            rs = [r for r in rows if (r["object"], r["set"]) == obj and r["method"] == m]
            cells.append(f"{100.0 * np.mean([r['success'] for r in rs]):.0f}" if rs else "-")
        lines.append(f"| {obj[0]} | {obj[1]} | " + " | ".join(cells) + " |")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    path.with_suffix(".json").write_text(json.dumps(rows, indent=1, default=str) + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--ycb", default=str(DEFAULT_YCB))
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--out", default="reports/grasps/grasp-eval-seed0.md")
    ap.add_argument("--objects", default="", help="comma-separated object names to keep (held-out ids, YCB stems); default all")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    t0 = time.perf_counter()
    objects = None
    if args.objects:
        keep = set(args.objects.split(","))
        objects = [o for o in _objects(Path(args.ycb)) if (Path(o[1][5:]).stem if o[1].startswith("mesh:") else o[1]) in keep]
    rows = evaluate_grasps(tuple(args.methods.split(",")), args.seeds, Path(args.ycb), objects=objects)
    cmd = (f"python -m photohoi_bench.protocol.grasp_eval --seeds {args.seeds} --methods {args.methods}"
           + (f" --objects {args.objects}" if args.objects else "") + f" --out {args.out}")
    write_report(rows, Path(args.out), cmd)
    logger.info("%d grasps in %.0f s -> %s", len(rows), time.perf_counter() - t0, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
