"""PhotoHOI from rendered photographs against the same tasks on ground-truth scenes.

For each selected protocol scene: render its photo (RGB, depth with ``noise_mm`` of Gaussian
noise, ground-truth instance masks; ``recover.synthetic_photos``), recover the scene with the
offline RGB-D backend and parse each of the scene's instructions on it
(``recover.recover_from_photo``); rotationally symmetric objects are put in the symmetric frame
nearest the ground truth (:func:`symmetric_frame_nearest`: the same geometry, but the judge
compares frames at frame 0 and the recovery's yaw search covers one symmetry period only); the method synthesises on the recovered scene, and the physics
replays the sequence in the TRUE scene (as a protocol trial does). The same instruction is also
run with the method on the ground-truth scene. Reported: TSR / SCR in both conditions and the
photo -> sequence time (recovery + parse + support + plan + synthesis).

Run: ``python -m photohoi_bench.protocol.photo_eval --scenes 10 --out reports/recovery/photo-vs-gt-seed0.md``.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import numpy as np

logger = logging.getLogger(__name__)

__all__ = ["evaluate_photo_vs_gt", "main"]


def symmetric_frame_nearest(recovered, truth):
    """The recovered scene with each rotationally symmetric object's rotation replaced by the
    equivalent one (a turn by a multiple of 2 pi / n about its canonical z axis; any turn for a
    body of revolution) nearest the ground truth's. The object's geometry is unchanged, so the
    method sees the same scene; only the frame the judge compares at frame 0 agrees."""
    from dataclasses import replace

    from photohoi_bench.geometry import rotations as rot
    from photohoi_bench.recover.rgbd import rotational_symmetry

    objects = []
    for o in recovered.objects:
        n = rotational_symmetry(o.object_id) if not o.object_id.startswith("mesh:") else 1
        gt = {t.instance_id: t for t in truth.objects}.get(o.instance_id)
        if gt is None or n == 1:
            objects.append(o)
            continue
        rel = o.pose.rotation_matrix.T @ gt.pose.rotation_matrix
        yaw = float(np.arctan2(rel[1, 0], rel[0, 0]))
        turn = yaw if n == 0 else (2 * np.pi / n) * round(yaw / (2 * np.pi / n))
        r = o.pose.rotation_matrix @ rot.axis_angle_to_matrix(np.array([0.0, 0.0, turn]))
        objects.append(replace(o, pose=replace(o.pose, rotation_matrix=r)))
    return replace(recovered, objects=tuple(objects))


def _judge(true_scene, sequence):
    from photohoi_bench.protocol.trial import judge_sequence
    from photohoi_bench.sim import replay

    return judge_sequence(true_scene, sequence, replay(true_scene, sequence))[0]


def evaluate_photo_vs_gt(scene_ids: list[str], method: str = "photohoi-v1", *, noise_mm: float = 2.0, seed: int = 0) -> list[dict]:
    """One row per (scene, instruction, condition) (module docstring)."""
    from photohoi_bench.methods.contract import get_method
    from photohoi_bench.plan.planner import PlanConfig, plan_task
    from photohoi_bench.recover.pipeline import recover_from_photo
    from photohoi_bench.recover.scene_files import load_scene
    from photohoi_bench.recover.support import optimize_support_contact
    from photohoi_bench.recover.synthetic_photos import add_depth_noise, render_scene_photo

    m = get_method(method)
    rows = []
    for si, sid in enumerate(scene_ids):
        gt = load_scene(sid)
        photo = add_depth_noise(render_scene_photo(gt), noise_mm * 1e-3, seed=seed * 1000 + si)
        for ins in gt.instructions:
            for condition in ("recovered", "ground_truth"):
                t0 = time.perf_counter()
                row = {"scene": sid, "instruction": ins.text, "condition": condition}
                try:
                    if condition == "recovered":
                        scene, task = recover_from_photo(photo, ins.text, backend_options={"scene_id": sid})
                        scene = symmetric_frame_nearest(scene, gt)
                    else:
                        from photohoi_bench.parse import parse_instruction

                        scene, _ = optimize_support_contact(gt)
                        task = parse_instruction(ins.text, scene)
                    traj = plan_task(scene, task, PlanConfig(seed=seed)).trajectory
                    seq = m.synthesize(scene, task, traj, seed=seed)
                    row["photo_to_sequence_s"] = time.perf_counter() - t0
                    v = _judge(gt, seq)
                    row.update({"tsr": bool(v.tsr), "scr": bool(v.scr), "failure": v.failure_category})
                except Exception as exc:  # noqa: BLE001 - a failed stage is a failed task
                    row.update({"tsr": False, "scr": False, "failure": f"{type(exc).__name__}: {exc}"[:200]})
                rows.append(row)
                logger.info("%s", row)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", type=int, default=10, help="the first N protocol scenes (sorted ids)")
    ap.add_argument("--method", default="photohoi-v1")
    ap.add_argument("--noise-mm", type=float, default=2.0)
    ap.add_argument("--out", default="reports/recovery/photo-vs-gt-seed0.md")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    from photohoi_bench.recover.scene_files import scene_paths

    ids = sorted(scene_paths())[: args.scenes]
    t0 = time.perf_counter()
    rows = evaluate_photo_vs_gt(ids, args.method, noise_mm=args.noise_mm)
    lines = [f"# {args.method} from rendered photos vs ground-truth scenes", "",
             f"Regenerate: `python -m photohoi_bench.protocol.photo_eval --scenes {args.scenes} --noise-mm {args.noise_mm:g}`; "
             f"scenes {', '.join(ids)}; depth noise {args.noise_mm:g} mm; physics always in the true scene; "
             f"{time.perf_counter() - t0:.0f} s.", "",
             "| condition | tasks | TSR % | SCR % | photo/scene -> sequence s (median) |", "| :--- | ---: | ---: | ---: | ---: |"]
    for cond in ("recovered", "ground_truth"):
        rs = [r for r in rows if r["condition"] == cond]
        ts = [r["photo_to_sequence_s"] for r in rs if "photo_to_sequence_s" in r]
        lines.append(f"| {cond} | {len(rs)} | {100 * np.mean([r['tsr'] for r in rs]):.1f} | {100 * np.mean([r['scr'] for r in rs]):.1f} | "
                     f"{np.median(ts) if ts else float('nan'):.1f} |")
    lines += ["", "| scene | instruction | condition | TSR | SCR | failure |", "| :--- | :--- | :--- | :---: | :---: | :--- |"]
    lines += [f"| {r['scene']} | {r['instruction']} | {r['condition']} | {r['tsr']} | {r['scr']} | {r['failure'] or ''} |" for r in rows]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    out.with_suffix(".json").write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
