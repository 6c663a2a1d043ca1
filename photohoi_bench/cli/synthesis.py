"""``photohoi-bench train`` and ``photohoi-bench synthesize``.

``synthesize`` runs one instruction end to end (:mod:`photohoi_bench.protocol.synthesize`) on a
protocol scene (``--scene``), a single user mesh on a table (``--object``) or a photograph
(``--image`` with optional ``--depth``/``--intrinsics``/``--masks``: the photo front end recovers
the scene first), and writes into ``--out``: ``sequence.npz``, ``scene.yaml``, ``result.json``
(task, TSR/SCR, failure, measures, timings) and ``recording.rrd`` (rerun).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from photohoi_bench.cli.vocabulary import JSON_HELP

__all__ = ["add_synthesis_commands"]

DEFAULT_DATASET = "out/grasps-v1"


def _emit(doc) -> None:
    sys.stdout.write(json.dumps(doc, indent=2, sort_keys=True, default=str) + "\n")


def cmd_train(args) -> int:
    from dataclasses import replace

    from photohoi_bench.methods.photohoi.method import DEFAULT_WEIGHTS
    from photohoi_bench.training.photohoi import recipe_config, train_and_save

    config = recipe_config(args.recipe, seed=args.seed, quick=args.quick)
    out = Path(args.out or DEFAULT_WEIGHTS)
    command = (f"photohoi-bench train --data {args.data} --seed {args.seed} --recipe {args.recipe}"
               + (f" --max-shapes {args.max_shapes}" if args.max_shapes else "") + (f" --out {args.out}" if args.out else "")
               + (" --no-baselines" if args.no_baselines else "") + (" --quick" if args.quick else ""))
    t0 = time.perf_counter()
    report = train_and_save(args.data, out, config, command=command, max_shapes=args.max_shapes)
    doc = {"photohoi": {"weights": str(out), "seconds": report["train_seconds"], "data": {k: report["data"][k] for k in
           ("shapes", "grasps", "train_grasps", "val_grasps")}, "validation": report["validation"]}}
    if not args.no_baselines:
        from photohoi_bench.training.baselines import WEIGHTS_DIR, TrainConfig as BaselineTrainConfig, train_baselines

        bcfg = BaselineTrainConfig()
        if args.quick:
            bcfg = replace(bcfg, **{k: 20 for k in ("diffusion_steps", "contact_steps", "regressor_steps")
                                    if k in BaselineTrainConfig.__dataclass_fields__})
        # no time budget: the step counts alone decide the weights, so they are the same on any machine
        doc["baselines"] = train_baselines(args.data, args.baselines_out or WEIGHTS_DIR, seed=args.seed,
                                           budget_s=float("inf"), config=bcfg)
    doc["total_seconds"] = time.perf_counter() - t0
    if args.json:
        _emit(doc)
    else:
        v = report["validation"]
        sys.stdout.write(f"weights {out} ({report['data']['grasps']} grasps, {report['train_seconds']:.0f} s); validation: "
                         f"contact AP {v.get('contact_ap', float('nan')):.2f} (chance {v.get('contact_positive_rate', float('nan')):.2f}), keypoints {v.get('keypoint_error_mm', float('nan')):.1f} mm, "
                         f"wrist {v.get('wrist_translation_error_mm', float('nan')):.1f} mm\n")
    return 0


def _scene_and_instruction(args):
    from photohoi_bench.core.errors import SchemaError

    given = [x for x in (args.scene, args.object, args.image) if x]
    if len(given) != 1:
        raise SchemaError("synthesize: give exactly one of --scene ID, --object MESH, --image PHOTO")
    if args.scene:
        from photohoi_bench.recover.scene_files import load_scene

        return load_scene(args.scene), args.instruction, {}
    if args.object:
        from photohoi_bench.protocol.synthesize import single_object_scene

        return single_object_scene(args.object), args.instruction, {}
    from photohoi_bench.recover.contract import Photo
    from photohoi_bench.recover.pipeline import recover_from_photo_with_report

    t0 = time.perf_counter()
    photo = Photo.load(args.image, depth=args.depth, intrinsics=args.intrinsics, masks=args.masks)
    backend = args.recovery_backend
    opts = {"scene_id": "photo", "mesh_dir": str(Path(args.out) / "meshes")}
    backend_options = opts if backend == "rgbd-v1" else {"rgbd_options": opts}
    _, scene, task = recover_from_photo_with_report(photo, args.instruction, backend=backend, backend_options=backend_options)
    return scene, task, {"recovery_s": time.perf_counter() - t0}


#: the physics backends a synthesized sequence can be replayed in
PHYSICS_BACKENDS = ("mujoco", "pybullet")


def _check_synthesize_args(args) -> None:
    """Every argument and input file of ``synthesize``, before --out is created or a model imported."""
    from photohoi_bench.cli.inputs import check_input_file, check_methods
    from photohoi_bench.core.errors import SchemaError

    given = [x for x in (args.scene, args.object, args.image) if x]
    if len(given) != 1:
        raise SchemaError("synthesize: give exactly one of --scene ID, --object MESH, --image PHOTO")
    if not args.instruction.strip():
        raise SchemaError("--instruction: empty")
    check_methods([args.method], "--method")
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise SchemaError(f"--out {args.out}: not a folder")
    if args.scene:
        from photohoi_bench.recover.scene_files import scene_paths

        known = scene_paths()
        if args.scene not in known:
            raise SchemaError(f"--scene: unknown scene {args.scene!r} (photohoi-bench ls scenes; e.g. {', '.join(list(known)[:3])})")
    if args.object:
        from photohoi_bench.cli.inputs import check_object_extent
        from photohoi_bench.cli.main import MESH_SUFFIXES
        from photohoi_bench.geometry.mesh_io import load_mesh_with_report

        mesh, _ = load_mesh_with_report(check_input_file(args.object, "--object", MESH_SUFFIXES, "mesh file"))
        check_object_extent(mesh.extents, f"--object {args.object}")
    if args.image:
        from photohoi_bench.recover.contract import RECOVERY_BACKENDS

        check_input_file(args.image, "--image", None, "photo")
        for flag, value in (("--depth", args.depth), ("--intrinsics", args.intrinsics)):
            if value:
                check_input_file(value, flag)
        if args.masks and not Path(args.masks).exists():
            raise SchemaError(f"--masks {args.masks}: not found")
        RECOVERY_BACKENDS.metadata(args.recovery_backend)  # did-you-mean error for an unknown one


def cmd_synthesize(args) -> int:
    from photohoi_bench.core.errors import PhotoHOIError

    _check_synthesize_args(args)
    out = Path(args.out)
    created = not out.exists()
    try:
        return _synthesize(args, out)
    except (PhotoHOIError, KeyboardInterrupt):
        if created and out.is_dir():  # a rejected input leaves no folder behind (nor half its files)
            import shutil

            shutil.rmtree(out, ignore_errors=True)
        raise


def _synthesize(args, out: Path) -> int:
    from photohoi_bench.protocol.synthesize import synthesize_task
    from photohoi_bench.recover.scene_writer import write_scene_file
    from photohoi_bench.viz.replay_log import write_replay_recording

    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    scene, instruction, extra = _scene_and_instruction(args)
    outcome = synthesize_task(scene, instruction, args.method, seed=args.seed, backend=args.backend)
    outcome.sequence.save_npz(out / "sequence.npz")
    write_scene_file(outcome.scene, out / "scene.yaml")
    recording = None if args.no_record else str(write_replay_recording(outcome.scene, outcome.sequence, outcome.replay,
                                                                     out / "recording.rrd"))
    doc = outcome.summary()
    doc["timings"] = {**extra, **doc["timings"], "total_s": time.perf_counter() - t0}
    doc.update({"sequence": str(out / "sequence.npz"), "scene": str(out / "scene.yaml"), "recording": recording,
                "seed": args.seed, "backend": args.backend})
    (out / "result.json").write_text(json.dumps(doc, indent=2, sort_keys=True, default=str) + "\n")
    if args.json:
        _emit(doc)
    else:
        verdict = "success" if doc["tsr"] and doc["scr"] else f"failed ({doc['failure_category']}: {doc['failure_message']})"
        sys.stdout.write(f"{doc['method']} on {doc['scene_id']}: TSR {doc['tsr']}, SCR {doc['scr']}: {verdict}\n"
                         f"wrote {out}/ (sequence.npz, scene.yaml, result.json{', recording.rrd' if recording else ''})\n")
    return 0


def add_synthesis_commands(sub) -> None:
    p = sub.add_parser("train", help="train PhotoHOI's priors (and the reference baselines) from a grasp dataset")
    p.add_argument("--data", default=DEFAULT_DATASET, help=f"dataset folder from `data generate` (default {DEFAULT_DATASET})")
    p.add_argument("--out", default=None, help="weights file (default: the package's shipped photohoi-v1.npz)")
    p.add_argument("--baselines-out", default=None, help="folder of the baselines' weights (default: the package's)")
    p.add_argument("--no-baselines", action="store_true", help="train PhotoHOI only")
    p.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    p.add_argument("--recipe", default="v1", choices=("v1", "next"),
                   help="training recipe (training.photohoi.RECIPES): v1 (photohoi-v1-v3's) or next (a head of 4 "
                        "wrists, half the grasp prior's items see decoded contact maps; not yet trained at scale)")
    p.add_argument("--max-shapes", type=int, default=None,
                   help="train on the dataset's first N shapes only (generation order: a dataset extended later "
                        "still gives the weights made before)")
    p.add_argument("--quick", action="store_true", help="a few steps only (a smoke test, not the shipped weights)")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("synthesize", help="one instruction end to end: parse, support, plan, synthesis, replay, measures")
    p.add_argument("--scene", help="protocol scene id")
    p.add_argument("--object", help="a user mesh (metres, z up) placed alone on a table")
    p.add_argument("--image", help="a photograph (RGB); with --depth/--intrinsics/--masks for the RGB-D backend")
    p.add_argument("--depth", help="depth map (.npy metres or 16-bit PNG millimetres)")
    p.add_argument("--intrinsics", help="camera intrinsics JSON")
    p.add_argument("--masks", help="instance masks (.npz or a folder of LABEL.png)")
    p.add_argument("--recovery-backend", default="rgbd-v1", help="photo recovery backend (rgbd-v1, models-v1, sam3d)")
    p.add_argument("--instruction", required=True, help="free-form instruction text")
    p.add_argument("--method", default="photohoi-v1", help="registered method id (default photohoi-v1)")
    p.add_argument("--seed", type=int, default=0, help="the method's sampler seed (default 0)")
    p.add_argument("--backend", default="mujoco", choices=PHYSICS_BACKENDS, help="physics backend of the replay (default mujoco)")
    p.add_argument("--out", required=True, help="output folder (removed again if it was new and the input is rejected)")
    p.add_argument("--no-record", action="store_true", help="do not write the rerun recording")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_synthesize)
