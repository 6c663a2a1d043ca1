"""Parser accuracy on a hand-written paraphrase set (issue 4, "Parser accuracy").

``tests/data/paraphrases.yaml`` holds instructions written by hand with varied human phrasing
(polite, indirect, with reasons, attributes, synonyms, reordered clauses) over all 30 protocol
scenes, each with the TaskSpec the speaker means. The requirement is exact-match accuracy on
(action, interaction object, relation, goal) >= 95%; every miss is listed in the failure message.
``tests/data/parse_errors.yaml`` holds instructions that must raise ParseError.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest
import yaml

from photohoi_bench.core.errors import ParseError
from photohoi_bench.parse import parse_instruction
from photohoi_bench.recover.scene_files import load_scene, scene_paths

DATA = Path(__file__).parent / "data"
MIN_ACCURACY = 0.95
RELATIONS = {"on", "in", "next_to", "left_of", "right_of", "in_front_of", "behind", "lifted"}


def _load(name: str) -> list[dict]:
    with open(DATA / name, encoding="utf-8") as fh:
        return yaml.safe_load(fh)


CASES = _load("paraphrases.yaml")
ERRORS = _load("parse_errors.yaml")
SCENES = {sid: load_scene(sid) for sid in scene_paths()}


def _expected(case: dict) -> tuple:
    t = case["task"]
    return (t["action"], t["interaction"], t["relation"], t.get("goal"))


def test_paraphrase_set_is_well_formed():
    assert len(CASES) >= 180
    per_scene = Counter(c["scene"] for c in CASES)
    assert set(per_scene) == set(SCENES), "every protocol scene has paraphrases"
    assert min(per_scene.values()) >= 5, per_scene
    assert len({(c["scene"], c["text"].lower()) for c in CASES}) == len(CASES), "duplicate entries"
    for c in CASES:
        action, interaction, relation, goal = _expected(c)
        ids = {o.instance_id for o in SCENES[c["scene"]].objects}
        assert action in {"place", "pick_up", "push"}, c
        assert relation in RELATIONS, c  # catches an unquoted YAML `on` (read as True)
        assert interaction in ids, c
        assert (goal is None) == (relation == "lifted"), c
        assert goal is None or (goal in ids and goal != interaction), c
    assert len(ERRORS) >= 15


def test_paraphrase_accuracy():
    misses = []
    for c in CASES:
        want = _expected(c)
        try:
            t = parse_instruction(c["text"], SCENES[c["scene"]])
            got = (t.action, t.interaction_object, t.relation, t.goal_object)
        except ParseError as err:
            got = f"ParseError: {err}"
        if got != want:
            misses.append(f"  [{c['scene']}] {c['text']!r}\n      want {want}\n      got  {got}")
    accuracy = 1.0 - len(misses) / len(CASES)
    assert accuracy >= MIN_ACCURACY, (
        f"paraphrase accuracy {accuracy:.1%} ({len(CASES) - len(misses)}/{len(CASES)}) < {MIN_ACCURACY:.0%}; misses:\n"
        + "\n".join(misses)
    )


@pytest.mark.parametrize("case", ERRORS, ids=[f"{e['scene']}:{e['text']}" for e in ERRORS])
def test_unparseable_instructions_raise(case):
    with pytest.raises(ParseError):
        parse_instruction(case["text"], SCENES[case["scene"]])
