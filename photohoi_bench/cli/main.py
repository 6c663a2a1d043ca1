"""The ``photohoi-bench`` command.

Subcommands: ``demo``, ``ls``, ``validate``, ``hand info``, ``hand fit``, ``plan``, ``show scene``,
``evaluate-grasp``, ``replay``, ``controls write``.
Every ``--json`` output is a single JSON document on stdout whose keys are documented in the
README ("JSON output"); scripts may rely on them. Human output, progress bars and logging go to
stderr except tables, which go to stdout.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from pathlib import Path

from photohoi_bench import __version__
from photohoi_bench.cli.vocabulary import DB_HELP, JSON_HELP, add_deprecated_alias
from photohoi_bench.core.errors import PhotoHOIError

logger = logging.getLogger("photohoi_bench.cli")

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".glb", ".gltf", ".off")
SCENE_SUFFIXES = (".yaml", ".yml")


def _emit_json(doc) -> None:
    sys.stdout.write(json.dumps(doc, indent=2, sort_keys=True) + "\n")


def _table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    line = lambda r: "  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip()  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths]), *map(line, rows)])


# --- ls ------------------------------------------------------------------------------------------
def _ls_objects() -> list[dict]:
    from photohoi_bench.objects import OBJECTS, get_object

    out = []
    for oid in OBJECTS.names():
        model = get_object(oid)
        out.append(
            {
                "id": oid,
                "name": model.display_name,
                "category": model.category,
                "parts": list(model.part_names),
                "receptacle": bool(model.is_receptacle),
                "keep_upright": bool(model.keep_upright),
                "density_kg_m3": float(model.density),
            }
        )
    return out


def _ls_scenes() -> list[dict]:
    from photohoi_bench.recover.scene_files import load_scene_file, scene_paths

    out = []
    for sid, path in scene_paths().items():
        scene = load_scene_file(path)
        out.append(
            {
                "id": sid,
                "path": str(path),
                "objects": [o.object_id for o in scene.objects],
                "instructions": len(scene.instructions),
                "relations": sorted({i.task.relation for i in scene.instructions}),
                "interaction_objects": sorted({scene.object(i.task.interaction_object).object_id for i in scene.instructions}),
            }
        )
    return out


def _ls_registry(registry) -> list[dict]:
    return [{"id": name, **registry.metadata(name)} for name in registry.names()]


def cmd_ls(args) -> int:
    if args.what == "objects":
        items = _ls_objects()
        rows = [[i["id"], i["category"], ",".join(i["parts"])] for i in items]
        header = ["id", "category", "parts"]
    elif args.what == "scenes":
        items = _ls_scenes()
        rows = [[i["id"], str(len(i["objects"])), str(i["instructions"]), ",".join(i["relations"])] for i in items]
        header = ["id", "objects", "instructions", "relations"]
    elif args.what == "runs":
        from photohoi_bench.protocol.commands import ls_runs_command

        items = ls_runs_command(args.db)["items"]
        rows = [[i["run_id"], i["protocol"], ",".join(i["methods"]) if isinstance(i["methods"], list) else str(i["methods"]), f"{i['stored']}/{i['expected']}", str(i["status"])] for i in items]
        header = ["run", "protocol", "methods", "trials", "status"]
    elif args.what == "importers":
        from photohoi_bench.cli.importing import importer_items

        items = importer_items()
        rows, header = [[i["id"], i.get("peer", ""), i.get("needs_mano", "")] for i in items], ["id", "peer", "MANO"]
    elif args.what == "methods":
        from photohoi_bench.methods.registry import METHODS

        items = _ls_registry(METHODS)
        rows, header = [[i["id"], str(i.get("kind", "")), str(i.get("superseded_by", ""))] for i in items], ["id", "kind", "superseded by"]
    else:
        from photohoi_bench.metrics.registry import METRICS

        items = _ls_registry(METRICS)
        rows = [[i["id"], str(i.get("unit", "")), "higher" if i.get("higher_is_better") else "lower"] for i in items]
        header = ["id", "unit", "better"]
    if args.json:
        _emit_json({"kind": args.what, "count": len(items), "items": items})
    elif not items:
        sys.stdout.write(f"no {args.what} yet\n")
    else:
        sys.stdout.write(_table(rows, header) + "\n")
    return 0


# --- validate ------------------------------------------------------------------------------------
#: ``validate --json`` mesh items: stable key -> field of geometry.mesh_io.RepairReport (docs/cli.md
#: lists these keys; tests/test_cli_bad_inputs.py holds the two together)
MESH_ITEM_KEYS = {
    "name": "name", "input_vertices": "input_vertices", "input_faces": "input_faces", "output_vertices": "output_vertices",
    "output_faces": "output_faces", "watertight_before": "watertight_before", "watertight": "watertight",
    "merge_tolerance_m": "merge_tolerance", "merged_vertices": "merged_vertices",
    "degenerate_faces_removed": "removed_degenerate_faces", "duplicate_faces_removed": "removed_duplicate_faces",
    "unreferenced_vertices_removed": "removed_unreferenced_vertices", "components_removed": "removed_components",
    "components": "components", "winding_fixed": "flipped_faces", "inverted_components": "inverted_components",
    "holes_filled": "holes_filled", "hole_faces_added": "hole_faces_added", "unfilled_holes": "unfilled_holes",
    "largest_unfilled_hole_edges": "largest_unfilled_hole_edges", "non_manifold_edges": "non_manifold_edges",
    "volume_m3": "volume",
}


def _validate_mesh(path: Path) -> dict:
    import math

    from photohoi_bench.cli.inputs import check_object_extent
    from photohoi_bench.geometry.mesh_io import load_mesh_with_report

    try:
        mesh, report = load_mesh_with_report(path)
    except PhotoHOIError as exc:
        return {"path": str(path), "kind": "mesh", "ok": False, "errors": [str(exc)]}
    rep = report.to_dict()
    item = {key: rep[field] for key, field in MESH_ITEM_KEYS.items()}
    if isinstance(item["volume_m3"], float) and not math.isfinite(item["volume_m3"]):
        item["volume_m3"] = None  # JSON has no NaN: null when not watertight
    item["extents_m"] = [float(x) for x in mesh.extents]
    errors = [] if report.watertight else [f"{path}: not watertight after repair"]
    try:
        check_object_extent(mesh.extents, str(path))
    except PhotoHOIError as exc:
        errors.append(str(exc))
    return {"path": str(path), "kind": "mesh", "ok": not errors, "errors": errors, **item}


def _validation_targets(path: Path) -> list[Path]:
    if path.is_dir():
        return sorted(p for p in path.rglob("*") if p.suffix.lower() in SCENE_SUFFIXES + MESH_SUFFIXES)
    return [path]


def cmd_validate(args) -> int:
    from photohoi_bench.recover.scene_files import validate_scene_file

    items = []
    for target in args.paths:
        target = Path(target)
        if not target.exists():
            items.append({"path": str(target), "kind": "unknown", "ok": False, "errors": [f"{target}: no such file or folder"]})
            continue
        for path in _validation_targets(target):
            if path.suffix.lower() in SCENE_SUFFIXES:
                items.append(validate_scene_file(path).to_dict())
            elif path.suffix.lower() in MESH_SUFFIXES:
                items.append(_validate_mesh(path))
            else:
                items.append({"path": str(path), "kind": "unknown", "ok": False, "errors": [f"{path}: unknown file type {path.suffix!r} (scenes: {SCENE_SUFFIXES}, meshes: {MESH_SUFFIXES})"]})
    ok = all(i["ok"] for i in items) and bool(items)
    if args.json:
        _emit_json({"ok": ok, "count": len(items), "failed": sum(not i["ok"] for i in items), "items": items})
    else:
        for i in items:
            sys.stdout.write(f"{'ok  ' if i['ok'] else 'FAIL'} {i['kind']:5s} {i['path']}\n")
            for e in i["errors"]:
                sys.stdout.write(f"       {e}\n")
        sys.stdout.write(f"{sum(i['ok'] for i in items)}/{len(items)} valid\n")
    return 0 if ok else 1


# --- hand ----------------------------------------------------------------------------------------
def cmd_hand_info(args) -> int:
    from photohoi_bench.hand import default_rig, rig_info

    info = rig_info(default_rig(side=args.side, scale=args.scale))
    if args.json:
        _emit_json(info)
    else:
        for key in ("side", "scale", "n_vertices", "n_faces", "watertight", "is_volume", "dof_finger", "dof_total", "hand_length_m", "hand_breadth_m", "thumb_pinky_span_m"):
            if key in info:
                sys.stdout.write(f"{key:15s} {info[key]}\n")
        sys.stdout.write(f"{'joints':15s} {', '.join(info.get('joint_names', []))}\n")
    return 0


def _read_keypoints(path: Path):
    """(21, 3) keypoints in metres, checked (file, fields, unit, a hand's size) before any fitting:
    :func:`photohoi_bench.cli.inputs.read_keypoints`."""
    from photohoi_bench.cli.inputs import read_keypoints

    return read_keypoints(path)


def _check_hand_fit_args(args) -> None:
    """``hand fit``'s inputs, before the rig, torch or the fit are imported: the keypoints file
    (fields, unit, a hand's size: :func:`photohoi_bench.cli.inputs.read_keypoints`) and --out."""
    from photohoi_bench.cli.inputs import read_keypoints

    read_keypoints(args.keypoints)
    if args.out and Path(args.out).suffix.lower() != ".json":
        raise PhotoHOIError(f"--out {args.out}: expected a .json file name (a HandState)")
    if args.out and Path(args.out).is_dir():
        raise PhotoHOIError(f"--out {args.out}: a folder; expected a .json file name")


def _checked(check, command):
    """``command`` run after ``check(args)`` (which raises on bad input)."""

    def run(args) -> int:
        check(args)
        return command(args)

    run.__name__ = getattr(command, "__name__", "command")
    return run


def cmd_hand_fit(args) -> int:
    import numpy as np

    from photohoi_bench.hand.fit import fit_keypoints

    kp = _read_keypoints(Path(args.keypoints))
    fit = fit_keypoints(kp, args.side, fit_shape=not args.no_shape, fit_scale=args.fit_scale, prior_mean=args.prior)
    state = fit.states[0]
    out = Path(args.out) if args.out else Path(args.keypoints).with_suffix(".hand.json")
    state.save_json(out)
    residual = np.asarray(fit.errors)[0]
    doc = {"out": str(out), "mean_error_mm": float(residual.mean() * 1e3), "max_error_mm": float(residual.max() * 1e3),
           "per_keypoint_error_mm": (residual * 1e3).round(3).tolist(), "scale": float(state.scale),
           "shape_fitted": not args.no_shape, "shape_prior": args.prior, "seconds": round(fit.seconds, 3)}
    if args.json:
        _emit_json(doc)
    else:
        sys.stdout.write(f"wrote {out}: mean keypoint error {doc['mean_error_mm']:.2f} mm, max {doc['max_error_mm']:.2f} mm\n")
    return 0


# --- show / demo ---------------------------------------------------------------------------------
def cmd_show_scene(args) -> int:
    from photohoi_bench.recover.scene_files import load_scene
    from photohoi_bench.viz.preview import render_scene_preview, write_scene_preview
    from photohoi_bench.viz.rerun_log import write_scene_recording

    scene = load_scene(args.scene_id)
    out = Path(args.out)
    written = {}
    image = render_scene_preview(scene) if args.image or args.rerun else None
    if args.image:
        written["image"] = str(write_scene_preview(scene, out / f"{scene.scene_id}.png"))
    if args.rerun:
        written["rerun"] = str(write_scene_recording(scene, out / f"{scene.scene_id}.rrd", image))
    if args.json:
        _emit_json({"scene_id": scene.scene_id, **written})
    else:
        for kind, path in written.items():
            sys.stdout.write(f"wrote {kind}: {path}\n")
    return 0


def _validate_and_preview_scenes(out: Path) -> dict:
    """Validate every scene file; write a preview PNG and a rerun recording of each valid one."""
    from tqdm import tqdm

    from photohoi_bench.recover.scene_files import load_scene_file, scene_paths, validate_scene_file
    from photohoi_bench.viz.preview import render_scene_preview, write_scene_preview
    from photohoi_bench.viz.rerun_log import write_scene_recording

    rows = []
    for sid, path in tqdm(scene_paths().items(), desc="scenes", unit="scene", file=sys.stderr):
        report = validate_scene_file(path)
        row = {"scene_id": sid, "ok": report.ok, "errors": list(report.errors)}
        if report.ok:
            scene = load_scene_file(path)
            image = render_scene_preview(scene)
            row["preview"] = str(write_scene_preview(scene, out / "scenes" / f"{sid}.png").relative_to(out))
            row["recording"] = str(write_scene_recording(scene, out / "scenes" / f"{sid}.rrd", image).relative_to(out))
            row["objects"] = len(scene.objects)
            row["instructions"] = len(scene.instructions)
        rows.append(row)
    return {"scenes": len(rows), "valid": sum(r["ok"] for r in rows), "items": rows}


def cmd_demo(args) -> int:
    """The main job: validate the scenes (with previews), then a short run of the protocol for every
    current method (recorded to rerun), then its report."""
    from photohoi_bench.methods.registry import METHODS, current_methods
    from photohoi_bench.protocol.commands import load_run
    from photohoi_bench.protocol.runner import run
    from photohoi_bench.report.commands import report_command

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    scenes = _validate_and_preview_scenes(out)
    (out / "scenes.json").write_text(json.dumps(scenes, indent=2) + "\n")
    if scenes["valid"] != scenes["scenes"]:
        bad = [r for r in scenes["items"] if not r["ok"]]
        sys.stderr.write(f"error: {len(bad)} scene file(s) invalid; see {out / 'scenes.json'}\n")
        return 1
    db = out / "results.sqlite"
    if args.methods == "all":
        methods = METHODS.names()
    else:
        methods = [m for m in args.methods.split(",") if m] if args.methods else current_methods()
    objects = None if args.objects in (None, "", "all") else [o for o in args.objects.split(",") if o]
    # the hulls and SDF grids of every trial, built once in parallel before the first trial
    # (protocol.warmup; cached on disk, so a second demo reads them)
    from photohoi_bench.protocol.warmup import geometry_tasks, warm_up

    warmup = warm_up(geometry_tasks(args.protocol, objects=objects, trials_per_object=args.trials_per_object, methods=methods),
                     workers=args.workers)
    run_id = run(
        args.protocol, methods, trials_per_object=args.trials_per_object, workers=args.workers,
        objects=objects,
        record="all", db=db, out_dir=out / "runs", recorder=_trial_recorder(), resume=None, run_id=None,
    )
    df, meta = load_run(run_id, db)
    paths = report_command(df, meta, out / "report")
    ok = df["tsr"].astype(bool) & df["scr"].astype(bool)
    successes = {m: int(n) for m, n in ok.groupby(df["method"]).sum().items() if n}
    recordings = sorted(str(p) for p in (out / "runs").glob("*/trials/**/*.rrd"))  # not the runs' shared assets/
    summary = {
        "version": __version__, "run_id": run_id, "db": str(db), "methods": methods, "trials": int(len(df)),
        "successes": int(ok.sum()), "successes_by_method": successes, "geometry_warmup": warmup.to_dict(),
        "report": str(paths["markdown"]), "html": str(paths["html"]), "scenes_valid": scenes["valid"],
        "recordings": recordings, "seconds": round(time.perf_counter() - start, 1),
    }
    (out / "demo.json").write_text(json.dumps(summary, indent=2) + "\n")
    won = ", ".join(f"{m} {n}" for m, n in sorted(successes.items())) or "none"
    first = df[ok].sort_values(["method", "trial_id"]).head(1)
    example = f" --trial {first['trial_id'].iloc[0]} --method {first['method'].iloc[0]}" if len(first) else ""
    sys.stdout.write(
        f"{scenes['valid']}/{scenes['scenes']} scenes valid (previews in {out / 'scenes'}); geometry: {warmup.tasks} hulls and "
        f"SDF grids ready in {warmup.seconds:.0f} s ({warmup.new_entries} built)\n"
        f"{len(df)} protocol trials of {len(methods)} methods in run {run_id}: {int(ok.sum())} succeeded (TSR and SCR): {won}\n"
        f"report:     {paths['markdown']} (HTML {paths['html']})\n"
        f"recordings: {len(recordings)} rerun recordings under {out / 'runs' / run_id / 'trials'}\n"
        f"inspect:    photohoi-bench inspect {run_id} --db {db}{example}\n"
        f"summary:    {out / 'demo.json'}\n"
    )
    return 0


# --- plan --------------------------------------------------------------------------------------
def cmd_plan(args) -> int:
    from photohoi_bench.plan.command import run_plan_command
    from photohoi_bench.viz.plan_log import write_plan_recording

    summary = run_plan_command(
        args.scene, args.instruction, json_output=args.json, out_dir=args.out, recorder=None if args.no_record else write_plan_recording
    )
    if args.json:
        _emit_json(summary)
    else:
        t = summary["task"]
        sys.stdout.write(f"task: {t['action']} {t['interaction_object']} {t['relation']} {t['goal_object'] or ''}\n")
        if summary["ok"]:
            sys.stdout.write(
                f"target: {summary['target']['translation']}  replanned: {summary['replanned']} ({summary['strategy']})\n"
                f"trajectory: {summary['trajectory_path']}\nrecording: {summary.get('recording_path', '-')}\n"
            )
        else:
            sys.stdout.write(f"planning failed [{summary['failure_reason']}]: {summary['failure_message']}\n")
    return 0 if summary["ok"] else 1


# --- evaluate-grasp ------------------------------------------------------------------------------
def _finite_or_none(x):
    """JSON has no infinity/NaN: non-finite figures (an object that flew off, a diverged run) are null."""
    import math

    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _finite_or_none(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite_or_none(v) for v in x]
    return x


def _load_object_arg(spec: str):
    """(object id, ObjectGeometry) of a library id or a mesh path."""
    from photohoi_bench.objects import USER_MESH_PREFIX, build_object

    path = Path(spec[len(USER_MESH_PREFIX):] if spec.startswith(USER_MESH_PREFIX) else spec)
    if spec.startswith(USER_MESH_PREFIX) or path.suffix.lower() in MESH_SUFFIXES or path.exists():
        if not path.is_file():
            raise PhotoHOIError(f"{path}: --object mesh file not found")
        if path.suffix.lower() not in MESH_SUFFIXES:
            raise PhotoHOIError(f"{path}: --object: unknown mesh type {path.suffix!r} (meshes: {MESH_SUFFIXES})")
        object_id = USER_MESH_PREFIX + str(path.resolve())
    else:
        object_id = spec
    try:
        geometry = build_object(object_id)
    except PhotoHOIError as exc:
        raise PhotoHOIError(f"--object {spec}: {exc}") from exc
    if object_id.startswith(USER_MESH_PREFIX):  # a user's mesh: in metres? (library objects are)
        from photohoi_bench.cli.inputs import check_object_extent

        check_object_extent(geometry.mesh.extents, f"--object {path}")
    return object_id, geometry


def evaluate_grasp(state, object_id: str, geometry, object_pose, *, backend: str = "mujoco", friction: float = 1.0) -> dict:
    """The ``evaluate-grasp`` document of one HandState (world frame) and object (see the README)."""
    import numpy as np

    from photohoi_bench.geometry.convex import convex_decomposition
    from photohoi_bench.hand import forward
    from photohoi_bench.metrics.geometric import measure_frames, prepare_object, self_penetration_depth
    from photohoi_bench.metrics.simulation_displacement import grasp_simulation_displacement
    from photohoi_bench.sim.contract import SimConfig
    from photohoi_bench.sim.grasp_tests import hold_test, lift_and_shake_test, state_params

    config = SimConfig()
    rig, params = state_params(state)
    pose = np.asarray(object_pose, dtype=float)
    t0 = time.perf_counter()
    obj = prepare_object(geometry.mesh, name=object_id)
    out = forward(rig, params)
    geo = measure_frames(out.vertices, rig.faces, obj, pose[None], sp_m=self_penetration_depth(rig, params))
    t_geo = time.perf_counter() - t0
    hulls = convex_decomposition(geometry.mesh, threshold=config.coacd_threshold, max_convex_hull=config.coacd_max_hulls,
                                 resolution=config.coacd_resolution, name=object_id)
    t1 = time.perf_counter()
    sd = grasp_simulation_displacement(rig, params, geometry.mesh, object_pose=pose, object_hulls=hulls)
    t_sd = time.perf_counter() - t1
    hold = hold_test(rig, params, geometry, pose, backend=backend, config=config, friction=friction)
    shake = lift_and_shake_test(rig, params, geometry, pose, backend=backend, config=config, friction=friction)
    rep = geo.reported()
    return _finite_or_none({
        "object": {"id": object_id, "mass_kg": float(geometry.mass_kg), "density_kg_m3": float(geometry.density_kg_m3),
                   "volume_m3": float(geometry.volume_m3)},
        "object_pose": pose.tolist(),
        "side": state.side,
        "scale": float(state.scale),
        "backend": backend,
        "friction": float(friction),
        "geometric": {**{k: float(v) for k, v in rep.items()}, "contact_threshold_m": geo.to_dict()["contact_threshold_m"],
                      "iv_method": geo.iv_method},
        "simulation_displacement_cm": float(sd.displacement_cm),
        "hold_test": hold.to_dict(),
        "lift_and_shake": shake.to_dict(),
        "timing": {"geometric_s": t_geo, "simulation_displacement_s": t_sd, "hold_test_s": hold.timing.get("wall_s"),
                   "lift_and_shake_s": shake.timing.get("wall_s")},
    })


def _world_bounds(local_bounds, pose):
    """(2, 3) axis-aligned bounds of a (2, 3) local box under a 4 x 4 pose."""
    import itertools

    import numpy as np

    corners = np.array([[local_bounds[i][0], local_bounds[j][1], local_bounds[k][2]] for i, j, k in itertools.product((0, 1), repeat=3)])
    world = corners @ np.asarray(pose)[:3, :3].T + np.asarray(pose)[:3, 3]
    return np.stack([world.min(0), world.max(0)])


def cmd_evaluate_grasp(args) -> int:
    import numpy as np

    from photohoi_bench.cli.inputs import check_hand_near_object, check_input_file, read_hand_state
    from photohoi_bench.core.types import RigidPose

    if not (args.friction > 0 and np.isfinite(args.friction)):
        raise PhotoHOIError(f"--friction: expected a positive coefficient, got {args.friction}")
    hand_path = Path(args.hand)
    state = read_hand_state(hand_path)  # every field present; SchemaError names the file and the field
    if args.object_pose:
        pose = RigidPose.load_json(check_input_file(args.object_pose, "--object-pose", (".json",), "RigidPose file")).matrix
        frame = "world"
    else:
        pose = np.eye(4)
        frame = "object"
    object_id, geometry = _load_object_arg(args.object)
    check_hand_near_object(state.transl, _world_bounds(geometry.mesh.bounds, pose), str(hand_path), scale=state.scale,
                           object_pose_given=bool(args.object_pose))
    doc = {"hand": str(hand_path), "hand_frame": frame,
           **evaluate_grasp(state, object_id, geometry, pose, backend=args.backend, friction=args.friction)}
    if args.json:
        _emit_json(doc)
        return 0
    g, h, s = doc["geometric"], doc["hold_test"], doc["lift_and_shake"]
    fmt = lambda v, f="{:.2f}": "-" if v is None else f.format(v)  # noqa: E731
    w = sys.stdout.write
    w(f"grasp of {object_id} ({doc['object']['mass_kg']:.3f} kg), hand in the {frame} frame, backend {args.backend}\n")
    w(f"  IV {fmt(g['iv_cm3'])} cm^3   ID {fmt(g['id_mm'])} mm   CR {fmt(g['cr_percent'], '{:.1f}')} %   "
      f"CR-coupled {fmt(g['cr_coupled_percent'], '{:.1f}')} %   SP {fmt(g['sp_mm'])} mm\n")
    w(f"  simulation displacement {fmt(doc['simulation_displacement_cm'])} cm\n")
    w(f"  hold test: {'PASS' if h['passed'] else 'FAIL'} (tolerance {h['tolerance_m'] * 100:.0f} cm, {h['duration_s']} s per direction)\n")
    for name, d, c in zip(h["directions"], h["per_direction_displacement_m"], h["per_direction_contact"]):
        w(f"    gravity {name}: moved {fmt(None if d is None else d * 100)} cm, {'in contact' if c else 'no contact'}\n")
    w(f"  lift-and-shake: {'PASS' if s['passed'] else 'FAIL'} (max {fmt(None if s['max_displacement_m'] is None else s['max_displacement_m'] * 100)} cm "
      f"in the wrist frame, {'in contact' if s['contact_at_end'] else 'no contact'} at the end)\n")
    if h["diverged"] or s["diverged"]:
        w(f"  simulation diverged: {h['message'] or s['message']}\n")
    return 0


# --- replay / controls -------------------------------------------------------------------------
CONTROL_SCENE_PREFIX = "control:"
#: ``controls write``: the pick-up control lifts the object straight up this far (m); TSR's
#: ``lifted`` needs 10 cm at the end of manipulation
CONTROL_PICKUP_LIFT_M = 0.12


def _scene_arg(scene_id: str):
    """A protocol scene by id, or ``control:<object id>``: the small control table of
    :func:`photohoi_bench.sim.controls.control_scene` (the object ``obj`` and a block ``obstacle``)."""
    if scene_id.startswith(CONTROL_SCENE_PREFIX):
        from photohoi_bench.objects import get_object
        from photohoi_bench.sim.controls import control_scene

        object_id = scene_id[len(CONTROL_SCENE_PREFIX):]
        get_object(object_id)  # did-you-mean error for an unknown id
        return control_scene(object_id, scene_id=scene_id)
    from photohoi_bench.recover.scene_files import load_scene

    return load_scene(scene_id)


def _load_sequence(path: Path):
    from photohoi_bench.core.types import HOISequence

    if path.suffix.lower() == ".npz":
        return HOISequence.load_npz(path)
    if path.suffix.lower() == ".json":
        return HOISequence.load_json(path)
    raise PhotoHOIError(f"{path}: expected an HOISequence .npz or .json file")


def _event_dict(e) -> dict:
    return {"kind": e.kind, "time": float(e.time), "detail": e.detail, "other": e.other}


def cmd_replay(args) -> int:
    from photohoi_bench.cli.inputs import check_input_file

    seq_path = check_input_file(args.sequence, "SEQUENCE", (".npz", ".json"), "HOISequence file")
    if args.record and Path(args.record).suffix != ".rrd":
        raise PhotoHOIError(f"--record {args.record}: expected an .rrd file name")
    sequence = _load_sequence(seq_path)
    scene = _scene_arg(args.scene)
    from photohoi_bench.metrics.geometric import measure_sequence  # the physics and measures: after the inputs
    from photohoi_bench.metrics.task import evaluate_task
    from photohoi_bench.sim import replay
    t0 = time.perf_counter()
    try:
        result = replay(scene, sequence, backend=args.backend)
    except PhotoHOIError as exc:
        raise PhotoHOIError(f"{seq_path}: {exc}") from exc
    t1 = time.perf_counter()
    verdict = evaluate_task(scene, sequence, result)
    t2 = time.perf_counter()
    geo = measure_sequence(sequence, scene)
    t3 = time.perf_counter()
    recording = None
    if args.record:
        from photohoi_bench.viz.replay_log import write_replay_recording

        recording = str(write_replay_recording(scene, sequence, result, args.record))
    v = verdict.to_dict()
    doc = _finite_or_none({
        "sequence": str(seq_path),
        "scene_id": scene.scene_id,
        "backend": result.backend,
        "task": {"action": sequence.task.action, "interaction_object": sequence.task.interaction_object,
                 "relation": sequence.task.relation, "goal_object": sequence.task.goal_object},
        "diverged": bool(result.diverged),
        "message": result.message,
        "events": [_event_dict(e) for e in result.events],
        "tsr": v["tsr"],
        "scr": v["scr"],
        "failure_category": v["failure_category"],
        "failure_message": v["failure_message"],
        "conditions": v["conditions"],
        "reasons": list(verdict.reasons),
        "geometric": geo.to_dict(),
        "recording": recording,
        "timing": {"replay_s": t1 - t0, "judge_s": t2 - t1, "geometric_s": t3 - t2, "simulated_s": float(result.times[-1]) if len(result.times) else 0.0},
    })
    if args.json:
        _emit_json(doc)
        return 0
    w = sys.stdout.write
    t = doc["task"]
    head = f"replay of {seq_path} in {scene.scene_id} ({result.backend}): {t['action']} {t['interaction_object']} {t['relation']} {t['goal_object'] or ''}"
    w(head.rstrip() + "\n")
    w("events:\n")
    for e in doc["events"]:
        w(f"  {e['time']:7.3f} s  {e['kind']:13s} {e['other']} {e['detail']}".rstrip() + "\n")
    w(f"TSR {'yes' if doc['tsr'] else 'no'}   SCR {'yes' if doc['scr'] else 'no'}   failure: {doc['failure_category'] or '-'}\n")
    for c in doc["conditions"]:
        mark = "ok  " if c["passed"] else "FAIL"
        w(f"  {mark} {c['name']:28s} [{'/'.join(c['measures'])}]{'  ' + c['reason'] if not c['passed'] else ''}\n")
    g = doc["geometric"]
    fmt = lambda x: "-" if x is None else f"{x:.2f}"  # noqa: E731
    w(f"geometric (K = {len(g['frames'])} frames): IV {fmt(g['iv_cm3'])} cm^3  ID {fmt(g['id_mm'])} mm  CR {fmt(g['cr_percent'])} %  "
      f"CR-coupled {fmt(g['cr_coupled_percent'])} %  SP {fmt(g['sp_mm'])} mm\n")
    if recording:
        w(f"recording: {recording}\n")
    return 0


def cmd_controls_write(args) -> int:
    import numpy as np

    from photohoi_bench.core.types import TaskSpec
    from photohoi_bench.sim.controls import VARIANTS, scripted_grasp_and_carry

    if args.variant not in VARIANTS:
        raise PhotoHOIError(f"--variant: {args.variant!r} is not one of {VARIANTS}")
    scene = _scene_arg(args.scene)
    ids = [o.instance_id for o in scene.objects]
    if args.instance not in ids:
        raise PhotoHOIError(f"--instance: {args.instance!r} is not in scene {scene.scene_id} (objects: {', '.join(ids)})")
    if args.obstacle is not None and args.obstacle not in ids:
        raise PhotoHOIError(f"--obstacle: {args.obstacle!r} is not in scene {scene.scene_id} (objects: {', '.join(ids)})")
    if args.variant == "through_obstacle" and args.obstacle is None:
        raise PhotoHOIError("--obstacle: the through_obstacle variant needs the instance to pass through")
    start = scene.object(args.instance).pose.translation
    target = start + np.array([0.0, 0.0, CONTROL_PICKUP_LIFT_M])
    sequence = scripted_grasp_and_carry(scene, args.instance, target, variant=args.variant, side=args.side,
                                        lift_height=0.0, task=TaskSpec("pick_up", args.instance, "lifted"),
                                        obstacle_id=args.obstacle)
    out = Path(args.out)
    if out.suffix.lower() == ".json":
        sequence.save_json(out)
    elif out.suffix.lower() == ".npz":
        sequence.save_npz(out)
    else:
        raise PhotoHOIError(f"--out {out}: expected a .npz or .json file name")
    doc = {"out": str(out), "scene_id": scene.scene_id, "instance": args.instance, "variant": args.variant,
           "num_frames": int(sequence.num_frames), "task": {"action": "pick_up", "interaction_object": args.instance,
                                                            "relation": "lifted"}}
    if args.json:
        _emit_json(doc)
    else:
        sys.stdout.write(f"wrote {out}: scripted {args.variant} pick-up of {args.instance} in {scene.scene_id} "
                         f"({sequence.num_frames} frames)\n")
    return 0


# --- data engine -------------------------------------------------------------------------------
def cmd_data_generate(args) -> int:
    from dataclasses import replace

    from photohoi_bench.datagen import GeneratorConfig, generate_dataset
    from photohoi_bench.datagen.dataset import V3, grasps_v3_config

    config = grasps_v3_config() if args.version == V3 else GeneratorConfig()
    if args.grasps_per_shape is None:
        args.grasps_per_shape = config.grasps_per_shape
    if args.wraps_per_shape is not None:
        config = replace(config, wraps_per_shape=args.wraps_per_shape)
    if args.pairs_per_shape is not None:
        config = replace(config, pairs_per_shape=args.pairs_per_shape)
    manifest = generate_dataset(
        Path(args.out), shapes=args.shapes, grasps_per_shape=args.grasps_per_shape, seed=args.seed,
        resume=not args.no_resume, progress=not args.no_progress, workers=args.workers, config=config,
    )
    doc = manifest.to_dict()
    if args.json:
        _emit_json(doc)
    else:
        counts = doc.get("counts", {})
        sys.stdout.write(f"dataset {args.out}: {json.dumps(counts, sort_keys=True)}\n")
    return 0


def cmd_data_stats(args) -> int:
    from photohoi_bench.datagen import dataset_stats

    stats = dataset_stats(Path(args.dir))
    if args.json:
        _emit_json(stats)
    else:
        sys.stdout.write(json.dumps(stats, indent=2, sort_keys=True, default=str) + "\n")
    return 0


# --- protocol, results, reports, inspection -----------------------------------------------------
def _trial_recorder():
    from photohoi_bench.viz.trial_log import write_trial_recording

    return write_trial_recording


def _csv_arg(text: str | None) -> list[str] | None:
    return None if text is None else [t.strip() for t in text.split(",") if t.strip()]


def _check_run_args(args) -> int:
    """Every ``run`` argument checked before the store is created or any trial code imported;
    returns the number of trials the run will do (for the disk estimate)."""
    from photohoi_bench.cli.inputs import check_methods, check_protocol_selection
    from photohoi_bench.protocol.store import ResultsStore, check_store_file

    for flag, value, least in (("--workers", args.workers, 0), ("--max-trials-per-worker", args.max_trials_per_worker, 0)):
        if value < least:
            raise PhotoHOIError(f"{flag}: expected >= {least}, got {value}")
    if args.timeout is not None and not args.timeout > 0:
        raise PhotoHOIError(f"--timeout: expected a positive number of seconds, got {args.timeout}")
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise PhotoHOIError(f"--out {args.out}: not a folder")
    if args.resume is not None:  # the run must exist: nothing is created for an unknown one
        from photohoi_bench.protocol.runner import resume_methods

        with ResultsStore(args.db, readonly=True) as store:
            meta = store.run(args.resume)
            done = store.completed(args.resume)
        if args.methods is not None:
            check_methods(_csv_arg(args.methods))
        todo = resume_methods(args.resume, meta["methods"], None if args.methods is None else _csv_arg(args.methods))
        per_method = len(meta["objects"]) * int(meta["trials_per_object"])
        return max(0, len(todo) * per_method - sum(1 for m, _ in done if m in todo))
    if Path(args.db).exists():
        check_store_file(args.db)
    methods = _csv_arg(args.methods)
    check_methods(methods)
    objects = _csv_arg(args.objects)
    check_protocol_selection(args.protocol, objects, args.trials_per_object)
    from photohoi_bench.protocol.runner import DEFAULT_PROTOCOL
    from photohoi_bench.protocol.spec import get_protocol

    proto = get_protocol(args.protocol or DEFAULT_PROTOCOL)
    n_per = proto.trials_per_object if args.trials_per_object is None else args.trials_per_object
    return len(methods) * len(objects or proto.objects) * n_per


def _disk_estimate_line(trials: int, record: str, out: str) -> str:
    """The expected disk use of a run's recorded trials (from :data:`RECORDED_TRIAL_MB`)."""
    from photohoi_bench.viz.trial_log import RECORDED_TRIAL_MB

    if record == "none" or trials == 0:
        return f"run: {trials} trials to do; --record none: no recordings (only the results store)\n"
    mb = trials * RECORDED_TRIAL_MB
    size = f"{mb / 1024:.1f} GB" if mb >= 1024 else f"{mb:.0f} MB"
    bound = "up to " if record == "failures" else ""
    return (f"run: {trials} trials to do; --record {record} writes {bound}{size} under {out} "
            f"(~{RECORDED_TRIAL_MB:g} MB per recorded trial; `photohoi-bench runs prune` frees old runs)\n")


def cmd_run(args) -> int:
    if args.methods is None and args.resume is None:
        from photohoi_bench.methods.registry import METHODS

        args.methods = ",".join(METHODS.names())
    trials = _check_run_args(args)
    if not args.no_progress:
        sys.stderr.write(_disk_estimate_line(trials, args.record, args.out))
    from photohoi_bench.protocol.commands import run_command

    doc = run_command(args, recorder=None if args.record == "none" else _trial_recorder())
    if args.json:
        _emit_json(doc)
    else:
        sys.stdout.write(f"run {doc['run_id']}: {doc['stored']}/{doc['expected']} trials stored ({_run_state(doc)})\n")
        for method, m in doc["summary"].items():
            sys.stdout.write(f"  {method}: TSR {m['tsr_percent']:.1f}%  SCR {m['scr_percent']:.1f}%  ({m['trials']} trials)\n")
        sys.stdout.write(f"report: photohoi-bench report {doc['run_id']} --db {doc['db']}\n")
    return 0 if doc["methods_run_stored"] == doc["methods_run_expected"] else 1


def _run_state(doc: dict) -> str:
    """The run's status, and after a resume of some of its methods whether theirs are complete."""
    rest = doc["expected"] - doc["stored"]
    if doc["status"] == "finished" or not rest or doc["methods_run_stored"] < doc["methods_run_expected"]:
        return doc["status"]
    return (f"{', '.join(doc['methods_run'])} complete; the run's other methods lack {rest} trials: "
            f"photohoi-bench run --resume {doc['run_id']} --db {doc['db']}")


def cmd_trial(args) -> int:
    _check_runs(args.db, args.run)
    from photohoi_bench.protocol.commands import trial_command

    doc = trial_command(args.run, args.trial_id, method=args.method, db=args.db, out_dir=args.out, recorder=_trial_recorder() if args.out else None)
    if args.json:
        _emit_json(doc)
    else:
        r = doc["result"]
        sys.stdout.write(f"{doc['method']} {doc['trial_id']}: TSR {r['tsr']} SCR {r['scr']} {r.get('failure_category') or ''} {r.get('failure_message') or ''}\n")
        if doc["identical"] is not None:
            sys.stdout.write("identical to the stored result\n" if doc["identical"] else f"differs from the stored result in {doc['differences']}\n")
    return 0


def cmd_export_scene(args) -> int:
    _check_runs(args.db, args.run)
    from photohoi_bench.protocol.policy_trial import export_scene_command

    doc = export_scene_command(args.run, args.trial_id, args.out, db=args.db)
    if args.json:
        _emit_json(doc)
    else:
        sys.stdout.write(f"{doc['trial_id']}: {doc['scene_xml']} ({len(doc['files'])} files); "
                         f"view: python -m mujoco.viewer --mjcf {doc['scene_xml']}\n")
    return 0


def _check_runs(db, run_ids) -> None:
    """The store exists, is SQLite and holds every run, checked read-only before pandas and the
    report code are imported (RunNotFoundError / StoreNotFoundError name the run or the file)."""
    from photohoi_bench.protocol.commands import split_run_selector
    from photohoi_bench.protocol.store import ResultsStore

    with ResultsStore(db, readonly=True) as store:
        for rid in [run_ids] if isinstance(run_ids, str) else run_ids:
            store.run(split_run_selector(rid)[0])


def cmd_results(args) -> int:
    _check_runs(args.db, args.run)
    from photohoi_bench.protocol.commands import common_trials, load_runs
    from photohoi_bench.report.commands import results_json, results_markdown

    df, meta = load_runs(args.run, args.db, shared_objects=args.common_trials)
    if args.common_trials:
        df, meta = common_trials(df, meta)
    if args.json:
        _emit_json(results_json(df, meta))
    else:
        sys.stdout.write(results_markdown(df, meta) + "\n")
    return 0


def cmd_report(args) -> int:
    _check_runs(args.db, args.run)
    if args.out and Path(args.out).exists() and not Path(args.out).is_dir():
        raise PhotoHOIError(f"--out {args.out}: not a folder")
    from photohoi_bench.protocol.commands import common_trials, load_runs
    from photohoi_bench.report.commands import report_command

    df, meta = load_runs(args.run, args.db, shared_objects=args.common_trials)
    if args.common_trials:
        df, meta = common_trials(df, meta)
    if args.out:
        out = Path(args.out)
    elif len(meta.get("runs", ())) > 1:  # joined runs: beside the first run's folder
        joined = "+".join(m["run_id"] for m in meta["runs"])
        out = Path(meta["runs"][0]["config"].get("run_dir") or "out/runs").parent / joined / "report"
    else:
        out = Path(meta["config"].get("run_dir") or "out/runs") / "report"
    paths = report_command(df, meta, out)
    doc = {k: [str(p) for p in v] if isinstance(v, list) else str(v) for k, v in paths.items()}
    if args.json:
        _emit_json(doc)
    else:
        sys.stdout.write(f"report: {doc['markdown']} (HTML {doc['html']})\n")
    return 0


def cmd_inspect(args) -> int:
    _check_runs(args.db, args.run)
    from photohoi_bench.protocol.commands import load_run
    from photohoi_bench.viz.inspect import inspect_trials

    df, meta = load_run(args.run, args.db)
    session = inspect_trials(df, meta["config"].get("run_dir"), method=args.method, object_id=args.object_id,
                             failures=args.failures, trial_id=args.trial_id, web=args.web)
    if session.url:
        sys.stdout.write(f"rerun web viewer: {session.url}  (Ctrl-C to stop)\n")
        sys.stdout.flush()
    session.wait_or_stop()  # the viewer ends with us: Ctrl-C, SIGTERM, SIGHUP (and our death: PR_SET_PDEATHSIG)
    return 0


# --- parser --------------------------------------------------------------------------------------
#: the demo's objects: three whose trial 0 several methods pass (heuristic-grasp-v1 the block and
#: the can, graspd-ref the block and the tray; 13 of 39 trials in all when chosen), so that the
#: short run shows real successes next to failures; 3 objects x every current method (10 today)
DEMO_OBJECTS = "tray,block,can"


def build_parser() -> argparse.ArgumentParser:
    from photohoi_bench.protocol.store import DEFAULT_DB_PATH

    parser = argparse.ArgumentParser(prog="photohoi-bench", description=__doc__.split("\n")[0])
    parser.add_argument("--version", action="version", version=f"photohoi-bench {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging on stderr (-v info, -vv debug)")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("demo", help="the main job: validate the scenes, a short protocol run of every current method, its report and recordings")
    p.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    p.add_argument("--protocol", default="real-photo-v1", help="protocol id (default real-photo-v1)")
    p.add_argument("--trials-per-object", type=int, default=1, help="trials per object (default 1)")
    p.add_argument("--objects", default=DEMO_OBJECTS,
                   help=f"comma-separated subset of the protocol's objects (default {DEMO_OBJECTS}; 'all' for the 20)")
    p.add_argument("--methods", default=None,
                   help="comma-separated method ids, or 'all' (default: every current method, i.e. none that a later "
                        "version supersedes; photohoi-bench ls methods)")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2; 0: in-process)")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("ls", help="list registered objects, scenes, methods or metrics")
    p.add_argument("what", choices=["objects", "scenes", "methods", "metrics", "runs", "importers"], help="what to list")
    p.add_argument("--db", default=DEFAULT_DB_PATH, help="ls runs: " + DB_HELP)
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_ls)

    p = sub.add_parser("validate", help="validate scene files and meshes (files or folders)")
    p.add_argument("paths", nargs="+", metavar="PATH", help="scene files (.yaml), meshes (metres) or folders of them")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_validate)

    hand = sub.add_parser("hand", help="the MANO-like hand rig").add_subparsers(dest="hand_command", required=True)
    p = hand.add_parser("info", help="rig figures: vertices, faces, watertight, DoF, joints, limits")
    p.add_argument("--side", choices=["right", "left"], default="right", help="which hand (default right)")
    p.add_argument("--scale", type=float, default=1.0, help="hand size factor, 1 = mean adult hand (0.3 to 3)")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_hand_info)
    p = hand.add_parser("fit", help="fit the rig to 21 keypoints (inverse kinematics)")
    p.add_argument("--keypoints", required=True, help=".json {'keypoints': 21x3, 'unit': 'm'} or .npy (21x3, metres)")
    p.add_argument("--side", choices=["right", "left"], default="right", help="which hand (default right)")
    p.add_argument("--fit-scale", action="store_true", help="also fit the hand size (default: mean adult hand)")
    p.add_argument("--no-shape", action="store_true",
                   help="keep the default hand's proportions (default: fit the 33 shape parameters, docs/hand.md)")
    p.add_argument("--prior", choices=["mano", "rig"], default="mano",
                   help="centre of the shape prior: mano (keypoints computed from MANO, most datasets; default) or rig "
                        "(the rig's own anatomy)")
    p.add_argument("--out", help="output HandState JSON (default: next to the keypoints file)")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=_checked(_check_hand_fit_args, cmd_hand_fit))

    p = sub.add_parser("plan", help="parse an instruction and plan the object trajectory in a protocol scene")
    p.add_argument("--scene", required=True, help="protocol scene id (photohoi-bench ls scenes)")
    p.add_argument("--instruction", required=True, help="free-form instruction text")
    p.add_argument("--out", default="out/plans", help="output folder for the trajectory .npz and the .rrd")
    p.add_argument("--no-record", dest="no_record", action="store_true", help="do not write the rerun recording")
    add_deprecated_alias(p, "--no-recording", "--no-record", "no_record", flag=True)
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_plan)

    data = sub.add_parser("data", help="the grasp data engine").add_subparsers(dest="data_command", required=True)
    p = data.add_parser("generate", help="generate a physics-validated grasp dataset (resumable, deterministic for a seed)")
    p.add_argument("--out", required=True, help="dataset folder (NPZ shards + manifest.json)")
    p.add_argument("--shapes", type=int, default=500, help="shapes of the corpus to use")
    p.add_argument("--version", choices=("grasps-v2", "grasps-v3"), default="grasps-v2",
                   help="generator version: grasps-v2 (default; every source, hold test in the air) or grasps-v3 "
                        "(grasp type per shape, tabletop pick-up at the protocol's lowest friction and heaviest mass)")
    p.add_argument("--grasps-per-shape", type=int, default=None,
                   help="candidates optimised per shape (default: the version's, 32 for v2, 16 for v3)")
    p.add_argument("--wraps-per-shape", type=int, default=None,
                   help="scripted wrap candidates per shape (default: the generator's, 32)")
    p.add_argument("--pairs-per-shape", type=int, default=None,
                   help="candidates placed across antipodal pairs per shape (default: the generator's, 64)")
    p.add_argument("--seed", type=int, default=0, help="seed of the whole dataset (default 0)")
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--no-resume", action="store_true", help="refuse to continue an existing dataset folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_data_generate)
    p = data.add_parser("stats", help="yield and measure distributions of a dataset")
    p.add_argument("dir", help="dataset folder (from data generate)")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_data_stats)

    from photohoi_bench.protocol import commands as protocol_commands

    p = sub.add_parser("run", help="run a protocol (or resume a run) and store every trial")
    protocol_commands.add_run_arguments(p)
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("trial", help="re-run one trial of a run alone")
    protocol_commands.add_trial_arguments(p)
    p.set_defaults(func=cmd_trial)
    p = sub.add_parser("export-scene", help="write a trial's true scene as a self-contained MJCF folder (DIR/scene.xml)")
    p.add_argument("run", metavar="RUN", help="the run the trial belongs to")
    p.add_argument("trial_id", metavar="TRIAL_ID", help="e.g. real-photo-v1/mug/007")
    p.add_argument("--out", required=True, metavar="DIR", help="the folder to write (scene.xml and its meshes)")
    p.add_argument("--db", default=DEFAULT_DB_PATH, help=DB_HELP)
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_export_scene)
    p = sub.add_parser("results", help="a run's aggregate figures (with 95%% bootstrap CIs)")
    protocol_commands.add_results_arguments(p)
    p.set_defaults(func=cmd_results)
    p = sub.add_parser("report", help="write a run's report (Markdown, HTML, LaTeX, plots, Parquet)")
    p.add_argument("run", metavar="RUN", nargs="+", help="a run, or several runs of the same trials (e.g. one per method) "
                   "to compare; RUN:A,B takes only the methods A and B of RUN")
    p.add_argument("--db", default=DEFAULT_DB_PATH, help=DB_HELP)
    p.add_argument("--out", default=None, help="report folder (default: <run dir>/report)")
    p.add_argument("--common-trials", action="store_true", help="only the trials every method has (unfinished runs, "
                   "or runs of different objects: their shared objects)")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_report)
    p = sub.add_parser("inspect", help="open the rerun viewer on recorded trials (web viewer on 127.0.0.1 without a display)")
    p.add_argument("run", metavar="RUN", help="the run's id (photohoi-bench ls runs)")
    p.add_argument("--db", default=DEFAULT_DB_PATH, help=DB_HELP)
    p.add_argument("--method", action="append", help="only this method's trials (repeatable)")
    p.add_argument("--object", dest="object_id", action="append", help="only this object's trials (repeatable)")
    p.add_argument("--failures", action="store_true", help="only failed trials")
    p.add_argument("--trial", dest="trial_id", action="append", help="only this trial id, e.g. real-photo-v1/mug/007 (repeatable)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--web", dest="web", action="store_true", default=None, help="the web viewer on 127.0.0.1 (default without a display)")
    g.add_argument("--native", dest="web", action="store_false", help="the native viewer (default with a display)")
    p.set_defaults(func=cmd_inspect)

    show = sub.add_parser("show", help="render or record something").add_subparsers(dest="show_command", required=True)
    p = show.add_parser("scene", help="write a preview image and/or a rerun recording of a scene")
    p.add_argument("scene_id", help="protocol scene id (photohoi-bench ls scenes)")
    p.add_argument("--out", default="out/show", help="output folder (default out/show)")
    p.add_argument("--image", action=argparse.BooleanOptionalAction, default=True, help="write the preview PNG")
    p.add_argument("--rerun", action=argparse.BooleanOptionalAction, default=True, help="write the rerun recording")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_show_scene)

    p = sub.add_parser("evaluate-grasp", help="static grasp evaluation: IV/ID/CR/SP, simulation displacement, hold and lift-and-shake tests")
    p.add_argument("--hand", required=True, help="HandState JSON (object frame, or world frame with --object-pose)")
    p.add_argument("--object", required=True, help="library object id (photohoi-bench ls objects) or a mesh file")
    p.add_argument("--object-pose", help="RigidPose JSON: object-to-world (default: identity, the hand in the object frame)")
    p.add_argument("--backend", default="mujoco", choices=["mujoco"], help="physics backend of the hold tests")
    p.add_argument("--friction", type=float, default=1.0, help="sliding friction of the hold tests (default 1.0)")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_evaluate_grasp)

    p = sub.add_parser("replay", help="replay an HOISequence in physics and judge it (events, TSR/SCR, geometric measures)")
    p.add_argument("sequence", help="HOISequence .npz or .json")
    p.add_argument("--scene", required=True, help="protocol scene id, or control:<object id> (the control table)")
    p.add_argument("--backend", default="mujoco", choices=["mujoco", "pybullet"], help="physics backend (default mujoco)")
    p.add_argument("--record", metavar="OUT.rrd", help="write a rerun recording of the replay")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_replay)

    from photohoi_bench.cli.importing import add_import_parser

    add_import_parser(sub)

    from photohoi_bench.cli.photo import add_photo_commands  # recover, photo render (issue #9)

    add_photo_commands(sub)

    from photohoi_bench.cli.parsing import add_parse_command  # parse (issue 20, part 7)

    add_parse_command(sub)

    from photohoi_bench.cli.synthesis import add_synthesis_commands  # train, synthesize (issue #6)

    add_synthesis_commands(sub)

    from photohoi_bench.cli.runs import add_runs_commands  # runs prune (issue #20)

    add_runs_commands(sub)

    controls = sub.add_parser("controls", help="scripted control sequences (known-good and known-bad)").add_subparsers(dest="controls_command", required=True)
    p = controls.add_parser("write", help="write a scripted pick-up control sequence of one scene object")
    p.add_argument("--scene", required=True, help="protocol scene id, or control:<object id> (the control table)")
    p.add_argument("--instance", required=True, help="the scene object to pick up (instance id)")
    p.add_argument("--variant", default="good", help="good, offset, sunk, through_obstacle, drop_from_height, loose")
    p.add_argument("--obstacle", help="instance the through_obstacle variant passes through")
    p.add_argument("--side", choices=["right", "left"], default="right", help="which hand (default right)")
    p.add_argument("--out", required=True, help="output HOISequence (.npz or .json)")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_controls_write)
    return parser


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("RERUN_ANALYTICS", "false")
    args = build_parser().parse_args(argv)
    level = {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    try:
        return int(args.func(args) or 0)
    except (PhotoHOIError, FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as exc:
        return _input_error(exc)
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130


#: exit status of bad input (argparse's too); 1 is "validation found problems" (validate, demo)
EXIT_BAD_INPUT = 2


def _input_error(exc: BaseException) -> int:
    """Bad input: one line on stderr naming the file and field (never a traceback), exit 2. An
    OSError on an input file names the file (its ``filename``)."""
    from photohoi_bench.cli.inputs import one_line

    if isinstance(exc, OSError) and not isinstance(exc, PhotoHOIError) and exc.filename is not None:
        message = f"{exc.filename}: {exc.strerror or exc}"
    else:
        message = str(exc)
    logger.debug("input error", exc_info=exc)
    sys.stderr.write(f"error: {one_line(message)}\n")
    return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
