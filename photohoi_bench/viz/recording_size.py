"""Benchmark: the disk size of a run's recorded trials, and the same trials recorded again by
today's :func:`~photohoi_bench.viz.trial_log.write_trial_recording`.

``python -m photohoi_bench.viz.recording_size RUN_DIR [--out DIR]`` reads every trial manifest
under ``RUN_DIR/trials`` (its spec, result and the saved sequence, replay and evaluation),
rebuilds the trial's true scene from its spec, writes the recording again into ``DIR`` (default: a
temporary folder) in the protocol's layout (so its meshes go to ``DIR/assets``, once per run and
scene) and prints, per trial and in total, the bytes of the stored ``.rrd``, of the rewritten one,
of the shared asset files (spread over the trials) and of the other artefacts (``.npz``,
``.json``). The content is the same trial: only the recording's encoding differs. Nothing under
``RUN_DIR`` is changed.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

MB = 1e6


def _true_scene(spec):
    from photohoi_bench.protocol.trial import true_scene
    from photohoi_bench.recover.scene_files import load_scene

    recovered = load_scene(spec.scene_id)
    task = recovered.instruction(spec.instruction_id).task
    return true_scene(recovered, task.interaction_object, spec.conditions)


def rewrite_trial(manifest: Path, out: Path) -> dict:
    """Record one stored trial again; returns its sizes (bytes)."""
    from photohoi_bench.core.types import HOISequence, ReplayResult, TrialResult, TrialSpec
    from photohoi_bench.viz.trial_log import write_trial_recording

    doc = json.loads(manifest.read_text())
    spec, result = TrialSpec.from_dict(doc["spec"]), TrialResult.from_dict(doc["result"])
    files = {k: manifest.with_name(v) for k, v in doc["files"].items()}
    sequence = HOISequence.load_npz(files["sequence"]) if "sequence" in files else None
    replay = ReplayResult.load_npz(files["replay"]) if "replay" in files else None
    evaluation = json.loads(files["evaluation"].read_text()) if "evaluation" in files else None
    trial = {"run_id": doc["run_id"], "method": result.method, "trial_id": spec.trial_id, "scene_id": spec.scene_id,
             "instruction_id": spec.instruction_id, "seed": spec.seed, **spec.conditions.to_dict()}
    failure = None if result.failure_category is None else (result.failure_category, result.failure_message)
    # the protocol's layout (<run>/trials/<method>/<object>/<iii>.rrd): the meshes go to <run>/assets
    target = out / manifest.relative_to(manifest.parents[3]).with_suffix(".rrd")
    path = write_trial_recording(_true_scene(spec), sequence, replay, evaluation, target,
                                 measures=dict(result.metrics), trial=trial, failure=failure)
    stored = files.get("recording")
    others = [manifest, *(p for k, p in files.items() if k != "recording")]
    return {"trial": spec.trial_id, "stored_rrd": stored.stat().st_size if stored and stored.is_file() else 0,
            "new_rrd": path.stat().st_size, "artefacts": sum(p.stat().st_size for p in others if p.is_file()), "new_path": str(path)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m photohoi_bench.viz.recording_size", description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="a run's folder (<out>/<run id>) recorded with --record all or failures")
    parser.add_argument("--out", default=None, help="where to write the new recordings (default: a temporary folder)")
    parser.add_argument("--json", action="store_true", help="one JSON document on stdout")
    args = parser.parse_args(argv)
    manifests = sorted(Path(args.run_dir).glob("trials/*/*/[0-9][0-9][0-9].json"))
    if not manifests:
        sys.stderr.write(f"error: no trial manifests under {args.run_dir}/trials\n")
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out or tmp)
        rows = [rewrite_trial(m, out) for m in manifests]
        n = len(rows)
        total = {k: sum(r[k] for r in rows) for k in ("stored_rrd", "new_rrd", "artefacts")}
        assets = sorted((out / "assets").glob("*.r[rb][dl]"))
        total["assets"] = sum(p.stat().st_size for p in assets)
        stored_assets = sum(p.stat().st_size for p in Path(args.run_dir).glob("assets/*.r[rb][dl]"))
        doc = {"trials": n, "asset_files": len(assets),
               "per_trial_mb": {"stored_rrd": (total["stored_rrd"] + stored_assets) / n / MB,
                                "new_rrd": total["new_rrd"] / n / MB, "new_assets": total["assets"] / n / MB,
                                "artefacts": total["artefacts"] / n / MB,
                                "stored_total": (total["stored_rrd"] + stored_assets + total["artefacts"]) / n / MB,
                                "new_total": (total["new_rrd"] + total["assets"] + total["artefacts"]) / n / MB},
               "rows": rows}
    if args.json:
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
    else:
        for r in rows:
            sys.stdout.write(f"{r['trial']:32s} stored {r['stored_rrd'] / MB:6.3f} MB  new {r['new_rrd'] / MB:6.3f} MB  "
                             f"artefacts {r['artefacts'] / MB:6.3f} MB\n")
        p = doc["per_trial_mb"]
        sys.stdout.write(f"{n} trials, per trial: recording {p['stored_rrd']:.3f} MB -> {p['new_rrd']:.3f} MB + "
                         f"{p['new_assets']:.3f} MB of shared meshes ({doc['asset_files']} asset files); with the artefacts "
                         f"{p['stored_total']:.3f} -> {p['new_total']:.3f} MB\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
