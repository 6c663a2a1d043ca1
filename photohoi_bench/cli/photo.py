"""The photo front end's subcommands: ``recover`` and ``photo render``.

``recover`` reads a photo (and optionally depth, intrinsics, masks), recovers the scene and parses
the instruction (:func:`~photohoi_bench.recover.pipeline.recover_from_photo`), and writes
``OUT/<scene id>.yaml`` (photohoi-scene/v1, the parsed task as instruction ``i1``),
``OUT/task.json`` and ``OUT/recovery.json`` (per-object fit figures, timings).
``photo render`` writes the synthetic photo of a protocol scene (rgb.png, depth.npy in metres,
masks.npz and masks/LABEL.png, intrinsics.json with the camera pose).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from photohoi_bench.cli.vocabulary import JSON_HELP, add_deprecated_alias


def _emit_json(doc) -> None:
    sys.stdout.write(json.dumps(doc, indent=2, sort_keys=True, default=str) + "\n")


def _jsonable(x):
    import numpy as np

    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def cmd_recover(args) -> int:
    from photohoi_bench.parse.contract import get_parser
    from photohoi_bench.recover.contract import Photo, get_backend
    from photohoi_bench.recover.pipeline import recover_from_photo_with_report
    from photohoi_bench.recover.scene_files import load_scene_file
    from photohoi_bench.recover.scene_writer import write_scene_file

    t0 = time.perf_counter()
    photo = Photo.load(args.image, depth=args.depth, intrinsics=args.intrinsics, masks=args.masks, depth_png_scale=args.depth_png_scale)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    backend_options = {"scene_id": args.scene_id, "mesh_dir": str(out / "meshes")} if args.recovery_backend == "rgbd-v1" else {}
    if args.recovery_backend in ("models-v1", "sam3d"):
        backend_options = {"rgbd_options": {"scene_id": args.scene_id, "mesh_dir": str(out / "meshes")}}
    backend = get_backend(args.recovery_backend, **backend_options)
    parser_options = {}
    if args.parser == "vlm-v1":
        parser_options = {k: v for k, v in {"endpoint": args.vlm_endpoint, "model": args.vlm_model, "api_key_env": args.vlm_api_key_env,
                                           "fallback": args.vlm_fallback}.items() if v}
    parser = get_parser(args.parser, **parser_options)
    result, scene, task = recover_from_photo_with_report(
        photo, args.instruction, parser=parser, backend=backend, task_objects=args.task_objects.split(",") if args.task_objects else None
    )
    scene_path = write_scene_file(scene, out / f"{scene.scene_id}.yaml")
    load_scene_file(scene_path)  # the file must read back (validation layers 1 and 2)
    (out / "task.json").write_text(json.dumps(task.to_dict(), indent=2, default=str) + "\n")
    report = {
        "photo": args.image, "backend": args.recovery_backend, "parser": args.parser, "scene": str(scene_path), "task": str(out / "task.json"),
        "objects": [o.instance_id for o in scene.objects], "fits": _jsonable(result.fits), "timings_s": {**result.timings, "total": time.perf_counter() - t0},
        "support_gaps_after_mm": {k: 1e3 * v for k, v in result.support_report.gaps_after.items()} if result.support_report else {},
    }
    (out / "recovery.json").write_text(json.dumps(report, indent=2, default=str) + "\n")
    if args.json:
        _emit_json({**report, "task_spec": _jsonable(task.to_dict())})
    else:
        goal = f" {task.relation} {task.goal_object}" if task.goal_object else f" ({task.relation})"
        sys.stderr.write(f"recovered {len(scene.objects)} objects ({', '.join(report['objects'])}) -> {scene_path}\n")
        sys.stdout.write(f"task: {task.action} {task.interaction_object}{goal}\n")
    return 0


def cmd_photo_render(args) -> int:
    from photohoi_bench.recover.scene_files import load_scene
    from photohoi_bench.recover.synthetic_photos import add_depth_noise, render_scene_photo, save_photo

    scene = load_scene(args.scene)
    photo = add_depth_noise(render_scene_photo(scene), args.noise_mm * 1e-3, seed=args.seed)
    paths = save_photo(photo, args.out)
    doc = {"scene_id": scene.scene_id, "labels": list(photo.labels), "width": photo.width, "height": photo.height, "noise_mm": args.noise_mm, **paths}
    if args.json:
        _emit_json(doc)
    else:
        sys.stderr.write(f"wrote the synthetic photo of {scene.scene_id} ({len(photo.labels)} masks) to {args.out}\n")
    return 0


def add_photo_commands(sub) -> None:
    """Register ``recover`` and ``photo render`` on the top-level subparsers ``sub``."""
    from photohoi_bench.recover.contract import DEFAULT_BACKEND

    p = sub.add_parser("recover", help="photo (+ depth, intrinsics, masks) + instruction -> recovered scene file and parsed task")
    p.add_argument("--image", required=True, help="RGB photo (PNG, JPEG, ...)")
    p.add_argument("--depth", help="depth map: .npy/.npz in metres, or a 16-bit PNG (see --depth-png-scale)")
    p.add_argument("--depth-png-scale", type=float, default=1e-3, help="metres per unit of a depth PNG (default 0.001: millimetres)")
    p.add_argument("--intrinsics", help="JSON with K (3 x 3) or fx, fy, cx, cy; optional camera_to_world (4 x 4)")
    p.add_argument("--masks", help="instance masks: .npz (masks, labels) or a folder of LABEL.png")
    p.add_argument("--instruction", required=True, help="free-form instruction text")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--recovery-backend", default=DEFAULT_BACKEND, help="recovery backend: rgbd-v1 (default), models-v1, sam3d")
    add_deprecated_alias(p, "--backend", "--recovery-backend", "recovery_backend")
    p.add_argument("--parser", default="rules-v1", help="task parser: rules-v1 (default) or vlm-v1")
    p.add_argument("--task-objects", help="comma-separated labels to recover (default: every mask)")
    p.add_argument("--scene-id", default="photo", help="id of the recovered scene (its file is OUT/<id>.yaml)")
    p.add_argument("--vlm-endpoint", help="vlm-v1: OpenAI-compatible base URL, e.g. http://127.0.0.1:8000/v1")
    p.add_argument("--vlm-model", help="vlm-v1: model name")
    p.add_argument("--vlm-api-key-env", help="vlm-v1: environment variable holding the API key (default PHOTOHOI_VLM_API_KEY)")
    p.add_argument("--vlm-fallback", help="vlm-v1: parser to fall back to when the VLM fails (e.g. rules-v1)")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_recover)

    photo = sub.add_parser("photo", help="synthetic photographs of protocol scenes").add_subparsers(dest="photo_command", required=True)
    p = photo.add_parser("render", help="render RGB, depth (m), instance masks and intrinsics of a scene from its camera")
    p.add_argument("--scene", required=True, help="protocol scene id")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--noise-mm", type=float, default=0.0, help="Gaussian depth noise per pixel, mm (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the depth noise (default 0)")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_photo_render)
