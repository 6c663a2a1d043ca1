"""Parser accuracy on the paraphrase sets: ``python -m photohoi_bench.parse.benchmark [--data DIR] [-v]``.

Prints, for each set in ``tests/data`` (or ``--data``), the exact-match accuracy on (action,
interaction object, relation, goal) per kind of phrasing, and for the ambiguous held-out set how
many are reported as ambiguous with every reading among the candidates. ``-v`` lists each miss.
It only calls :func:`~photohoi_bench.parse.parse_instruction`, so it also measures older
parsers (see docs/parse.md, "Figures").
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

import yaml

#: the paraphrase sets with a ground-truth task, in the order printed
SETS = ("paraphrases.yaml", "paraphrases_heldout.yaml", "paraphrases_heldout_b.yaml")
#: the held-out set of ambiguous instructions
UNSURE_SET = "parse_unsure_heldout.yaml"


def _default_data() -> Path:
    return Path(__file__).resolve().parents[2] / "tests" / "data"


def accuracy(cases: list[dict], scenes: dict) -> tuple[int, Counter, Counter, list[str]]:
    """(passes, passes per kind, cases per kind, miss lines) of ``cases`` (paraphrase entries)."""
    from photohoi_bench.core.errors import ParseError
    from photohoi_bench.parse import parse_instruction

    ok, by_kind, total, misses = 0, Counter(), Counter(), []
    for c in cases:
        t = c["task"]
        want = (t["action"], t["interaction"], t["relation"], t.get("goal"))
        try:
            p = parse_instruction(c["text"], scenes[c["scene"]])
            got = (p.action, p.interaction_object, p.relation, p.goal_object)
        except ParseError as err:
            got = f"ParseError: {err}"
        kind = c.get("kind", "all")
        total[kind] += 1
        if got == want:
            ok += 1
            by_kind[kind] += 1
        else:
            misses.append(f"  [{c['scene']}] {c['text']!r}\n     want {want}\n     got  {got}")
    return ok, by_kind, total, misses


def ambiguity(cases: list[dict], scenes: dict) -> tuple[int, list[str]]:
    """(how many raise ParseError naming every reading, miss lines) of the ambiguous cases."""
    from photohoi_bench.core.errors import ParseError
    from photohoi_bench.parse import parse_instruction

    ok, misses = 0, []
    for c in cases:
        want = set(c.get("readings") or c["goal_readings"])
        try:
            p = parse_instruction(c["text"], scenes[c["scene"]])
            misses.append(f"  [{c['scene']}] {c['text']!r}: resolved silently to {p.interaction_object} {p.relation} {p.goal_object}")
        except ParseError as err:
            if want <= set(err.candidates):
                ok += 1
            else:
                misses.append(f"  [{c['scene']}] {c['text']!r}: raised, candidates {err.candidates} (want {sorted(want)})")
    return ok, misses


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=_default_data(), help="folder of the paraphrase sets (default tests/data)")
    ap.add_argument("-v", "--verbose", action="store_true", help="list every miss")
    args = ap.parse_args(argv)
    from photohoi_bench.recover.scene_files import load_scene, scene_paths

    scenes = {sid: load_scene(sid) for sid in scene_paths()}
    for name in SETS:
        path = args.data / name
        if not path.exists():
            continue
        cases = yaml.safe_load(path.read_text(encoding="utf-8"))
        ok, by_kind, total, misses = accuracy(cases, scenes)
        kinds = ", ".join(f"{k} {by_kind[k]}/{total[k]}" for k in sorted(total))
        sys.stdout.write(f"{name}: {ok}/{len(cases)} ({ok / len(cases):.1%})  [{kinds}]\n")
        if args.verbose:
            sys.stdout.writelines(m + "\n" for m in misses)
    path = args.data / UNSURE_SET
    if path.exists():
        cases = yaml.safe_load(path.read_text(encoding="utf-8"))
        ok, misses = ambiguity(cases, scenes)
        sys.stdout.write(f"{UNSURE_SET}: {ok}/{len(cases)} reported as ambiguous with every reading\n")
        if args.verbose:
            sys.stdout.writelines(m + "\n" for m in misses)
    return 0


if __name__ == "__main__":
    sys.exit(main())
