"""Parser accuracy on a hand-written paraphrase set (issue 4, "Parser accuracy").

``tests/data/paraphrases.yaml`` holds instructions written by hand with varied human phrasing
(polite, indirect, with reasons, attributes, synonyms, reordered clauses) over all 30 protocol
scenes, each with the TaskSpec the speaker means. The requirement is exact-match accuracy on
(action, interaction object, relation, goal) >= 95%; every miss is listed in the failure message.
``tests/data/parse_errors.yaml`` holds instructions that must raise ParseError.

Issue 20 (part 7) adds held-out sets that were never used to tune the parser:
``paraphrases_heldout.yaml`` (written before the parser changed: synonyms across names,
references by attribute or category, requests with no verb), ``paraphrases_heldout_b.yaml``
(written after, by the same author, run once; its misses were left as misses) and
``parse_unsure_heldout.yaml`` (ambiguous instructions, which must be reported as such).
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
HELDOUT = _load("paraphrases_heldout.yaml")
HELDOUT_B = _load("paraphrases_heldout_b.yaml")
UNSURE = _load("parse_unsure_heldout.yaml")
KINDS = {"synonym", "attribute", "category", "verbless", "control"}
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


def _check_well_formed(c: dict) -> None:
    action, interaction, relation, goal = _expected(c)
    ids = {o.instance_id for o in SCENES[c["scene"]].objects}
    assert action in {"place", "pick_up", "push"}, c
    assert relation in RELATIONS, c  # catches an unquoted YAML `on` (read as True)
    assert interaction in ids, c
    assert (goal is None) == (relation == "lifted"), c
    assert goal is None or (goal in ids and goal != interaction), c


def _misses(cases: list[dict]) -> list[str]:
    misses = []
    for c in cases:
        want = _expected(c)
        try:
            t = parse_instruction(c["text"], SCENES[c["scene"]])
            got = (t.action, t.interaction_object, t.relation, t.goal_object)
        except ParseError as err:
            got = f"ParseError: {err}"
        if got != want:
            misses.append(f"  [{c['scene']}] {c['text']!r}\n      want {want}\n      got  {got}")
    return misses


def test_paraphrase_accuracy():
    misses = _misses(CASES)
    accuracy = 1.0 - len(misses) / len(CASES)
    assert accuracy >= MIN_ACCURACY, (
        f"paraphrase accuracy {accuracy:.1%} ({len(CASES) - len(misses)}/{len(CASES)}) < {MIN_ACCURACY:.0%}; misses:\n"
        + "\n".join(misses)
    )


def test_heldout_sets_are_well_formed():
    for cases in (HELDOUT, HELDOUT_B):
        assert len({(c["scene"], c["text"].lower()) for c in cases}) == len(cases), "duplicate entries"
        assert all(c["kind"] in KINDS for c in cases)
        for c in cases:
            _check_well_formed(c)
    assert len(HELDOUT) >= 60 and {c["scene"] for c in HELDOUT} == set(SCENES), "every protocol scene"
    train = {(c["scene"], c["text"].lower()) for c in CASES}
    assert not train & {(c["scene"], c["text"].lower()) for c in HELDOUT + HELDOUT_B}, "held-out entries in the tuning set"
    for c in UNSURE:
        ids = {o.instance_id for o in SCENES[c["scene"]].objects}
        assert len(c.get("readings") or c.get("goal_readings")) >= 2 and set(c.get("readings") or c["goal_readings"]) <= ids, c


@pytest.mark.parametrize("name,cases", [("paraphrases_heldout.yaml", HELDOUT), ("paraphrases_heldout_b.yaml", HELDOUT_B)])
def test_heldout_accuracy(name, cases):
    """Exact-match accuracy on the held-out paraphrases >= 95% (issue 20 part 7; misses listed)."""
    misses = _misses(cases)
    accuracy = 1.0 - len(misses) / len(cases)
    assert accuracy >= MIN_ACCURACY, (
        f"{name}: accuracy {accuracy:.1%} ({len(cases) - len(misses)}/{len(cases)}) < {MIN_ACCURACY:.0%}; misses:\n" + "\n".join(misses)
    )


@pytest.mark.parametrize("case", UNSURE, ids=[f"{u['scene']}:{u['text']}" for u in UNSURE])
def test_heldout_ambiguous_instructions_are_reported(case):
    """An ambiguous instruction is never resolved silently: analyse lists every reading, parse raises."""
    from photohoi_bench.parse import analyse_instruction

    scene = SCENES[case["scene"]]
    role, want = ("interaction_object", case["readings"]) if "readings" in case else ("goal_object", case["goal_readings"])
    result = analyse_instruction(case["text"], scene)
    assert result.task is None and result.unsure
    assert set(want) <= {getattr(a.task, role) for a in result.alternatives}
    with pytest.raises(ParseError) as err:
        parse_instruction(case["text"], scene)
    assert set(want) <= set(err.value.candidates)


@pytest.mark.parametrize("case", ERRORS, ids=[f"{e['scene']}:{e['text']}" for e in ERRORS])
def test_unparseable_instructions_raise(case):
    with pytest.raises(ParseError):
        parse_instruction(case["text"], SCENES[case["scene"]])
