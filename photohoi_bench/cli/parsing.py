"""The ``parse`` subcommand: an instruction -> the TaskSpec it means in a scene, with how sure and why.

``photohoi-bench parse --scene kitchen-01 --instruction "put the cup next to the banana"`` prints
the task and the parser's confidence; where the parse is unsure (confidence below
:data:`~photohoi_bench.parse.contract.UNSURE_BELOW`, or rival readings) it also prints what it
understood and why, and the alternatives. Exit 0: parsed (sure or unsure); 1: ambiguous (readings
tie, all listed); 2: not parseable (one line naming the reason). See docs/parse.md.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

#: exit status of an ambiguous instruction (the readings that tie are printed)
EXIT_AMBIGUOUS = 1


def _task_text(task) -> str:
    goal = f" {task.goal_object}" if task.goal_object else ""
    return f"{task.action} {task.interaction_object} {task.relation}{goal}"


def cmd_parse(args) -> int:
    from photohoi_bench.parse.contract import get_parser
    from photohoi_bench.recover.scene_files import load_scene, load_scene_file

    scene = load_scene_file(args.scene) if Path(args.scene).suffix in (".yaml", ".yml") else load_scene(args.scene)
    result = get_parser(args.parser).analyse(args.instruction, scene)
    if args.json:
        doc = {"scene": scene.scene_id, "instruction": args.instruction, **result.to_dict()}
        sys.stdout.write(json.dumps(doc, indent=2, sort_keys=True) + "\n")
    else:
        out = sys.stdout.write
        confidence = "n/a" if result.confidence is None else f"{result.confidence:.2f}"
        if result.task is None:
            out(f"ambiguous (confidence {confidence}): {result.explanation}\n")
        else:
            out(f"task: {_task_text(result.task)}\n")
            out(f"confidence: {confidence}{' (unsure)' if result.unsure else ''}\n")
            if result.unsure or args.explain:
                out(f"understood: {result.explanation}\n")
        if result.alternatives and (result.unsure or args.explain):
            out("alternatives:\n")
            for alt in result.alternatives:
                out(f"  {alt.score:.2f}  {alt.explanation}\n")
    return EXIT_AMBIGUOUS if result.task is None else 0


def add_parse_command(sub) -> None:
    """Register ``parse`` on the top-level subparsers ``sub``."""
    p = sub.add_parser("parse", help="parse an instruction in a scene: the task, its confidence, and (when unsure) why and the alternatives")
    p.add_argument("--scene", required=True, help="protocol scene id (photohoi-bench ls scenes) or a scene file (.yaml)")
    p.add_argument("--instruction", required=True, help="free-form instruction text")
    p.add_argument("--parser", default="rules-v1", help="task parser: rules-v1 (default) or vlm-v1")
    p.add_argument("--explain", action="store_true", help="print the explanation and alternatives even when the parse is sure")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout (its keys: docs/parse.md)")
    p.set_defaults(func=cmd_parse)
