"""``photohoi-bench import``: read a baseline's native output into an HOISequence.

``photohoi-bench import FORMAT PATH --scene ID [--instance INSTANCE] [--instruction TEXT]
[--mano-model FILE] [--mano-model-left FILE] [--option KEY=VALUE ...] --out SEQ.npz [--json]``;
``photohoi-bench import --list [--json]`` lists the formats (also ``ls importers``). The
formats live in ``baselines.importers`` (``IMPORTERS``).

``--json`` keys: ``out, format, scene_id, task {action, interaction_object, relation,
goal_object}, num_frames, fps, side, phases [[name, start, end]], fit_error_mm {...}, figures
{...}, notes [...]``; ``--list --json``: ``{"kind": "importers", "count", "items": [{id, peer,
description, needs_mano}]}``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from photohoi_bench.cli.vocabulary import JSON_HELP, add_deprecated_alias

from photohoi_bench.core.errors import PhotoHOIError


def importer_items() -> list[dict]:
    from baselines.importers import IMPORTERS

    return [{"id": n, **IMPORTERS.metadata(n)} for n in IMPORTERS.names()]


def _options(pairs: list[str] | None) -> dict[str, str]:
    out = {}
    for p in pairs or []:
        key, sep, value = p.partition("=")
        if not sep or not key:
            raise PhotoHOIError(f"--option {p!r}: expected KEY=VALUE")
        out[key.strip()] = value.strip()
    return out


def cmd_import(args) -> int:
    if args.list:
        items = importer_items()
        if args.json:
            sys.stdout.write(json.dumps({"kind": "importers", "count": len(items), "items": items}, indent=2, sort_keys=True) + "\n")
        else:
            for i in items:
                sys.stdout.write(f"{i['id']:18s} {i.get('peer', ''):18s} MANO: {i.get('needs_mano', ''):40s} {i.get('description', '')}\n")
        return 0
    if not args.format or not args.path:
        raise PhotoHOIError("import: FORMAT and PATH are required (photohoi-bench import --list shows the formats)")
    if not args.scene or not args.out:
        raise PhotoHOIError("import: --scene and --out are required")
    out = Path(args.out)
    if out.suffix.lower() not in (".npz", ".json"):
        raise PhotoHOIError(f"--out {out}: expected a .npz or .json file name")
    from baselines.importers import import_sequence
    from photohoi_bench.cli.main import _scene_arg

    scene = _scene_arg(args.scene)
    mano = {"right": args.mano_model, "left": args.mano_model_left} if args.mano_model_left else args.mano_model
    result = import_sequence(args.format, args.path, scene=scene, object_instance=args.instance, instruction=args.instruction,
                             mano_model=mano, options=_options(args.option))
    seq = result.sequence
    out.parent.mkdir(parents=True, exist_ok=True)
    seq.save_npz(out) if out.suffix.lower() == ".npz" else seq.save_json(out)
    t = seq.task
    doc = {"out": str(out), "format": args.format, "scene_id": scene.scene_id,
           "task": {"action": t.action, "interaction_object": t.interaction_object, "relation": t.relation, "goal_object": t.goal_object},
           **result.to_dict()}
    if args.json:
        sys.stdout.write(json.dumps(doc, indent=2, sort_keys=True) + "\n")
        return 0
    w = sys.stdout.write
    w(f"wrote {out}: {args.format} -> {seq.num_frames} frames at {seq.hand.fps:g} fps, {seq.hand.side} hand, "
      f"{t.action} {t.interaction_object} {t.relation} {t.goal_object or ''}".rstrip() + "\n")
    w("phases: " + ", ".join(f"{p.name} [{p.start}, {p.end})" for p in seq.phases) + "\n")
    if result.fit_error_mm:
        w("fit error (mm): " + ", ".join(f"{k} {v:.2f}" for k, v in sorted(result.fit_error_mm.items())) + "\n")
    for n in result.notes:
        w(f"  - {n}\n")
    return 0


def add_import_parser(sub) -> None:
    p = sub.add_parser("import", help="read a baseline's native output (Text2HOI, OpenHOI, DiffH2O, Grasp'D, GraspTTA, MANO NPZ) into an HOISequence")
    p.add_argument("format", nargs="?", help="import format id (photohoi-bench import --list)")
    p.add_argument("path", nargs="?", help="the peer's output file or folder")
    p.add_argument("--list", action="store_true", help="list the import formats")
    p.add_argument("--scene", help="protocol scene id (or control:<object id>) to place the interaction in")
    p.add_argument("--instance", help="scene instance that is the interaction object (default: inferred)")
    add_deprecated_alias(p, "--object", "--instance", "instance")
    p.add_argument("--instruction", help="instruction text parsed against the scene (default: the scene's instruction on the object)")
    p.add_argument("--mano-model", help="your own MANO pickle (MANO_RIGHT.pkl; MANO_LEFT.pkl for a left hand): decodes PCA poses")
    p.add_argument("--mano-model-left", help="MANO_LEFT.pkl when both sides may be needed (then --mano-model is the right one)")
    p.add_argument("--option", action="append", metavar="KEY=VALUE", help="format option (repeatable; see the format's docs)")
    p.add_argument("--out", help="output HOISequence (.npz or .json)")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_import)
