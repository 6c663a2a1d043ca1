"""The offline task parser (paper Eq. vlm_parse): scene instructions, synonyms, attributes, errors."""

from __future__ import annotations

import numpy as np
import pytest

from photohoi_bench.core.errors import ParseError, RegistryError
from photohoi_bench.core.types import Camera, Scene, SceneObject, SimilarityTransform, SupportSurface
from photohoi_bench.parse import PARSERS, TaskParser, get_parser, parse_instruction
from photohoi_bench.recover.scene_files import load_scene, scene_paths

SCENES = {sid: load_scene(sid) for sid in scene_paths()}
CASES = [(sid, ins.instruction_id) for sid, sc in SCENES.items() for ins in sc.instructions]


def test_ninety_scene_instructions():
    assert len(CASES) == 90


@pytest.mark.parametrize("scene_id,instruction_id", CASES)
def test_scene_instruction_parses_to_ground_truth(scene_id, instruction_id):
    scene = SCENES[scene_id]
    ins = scene.instruction(instruction_id)
    got = parse_instruction(ins.text, scene)
    gt = ins.task
    assert (got.action, got.interaction_object, got.relation, got.goal_object) == (gt.action, gt.interaction_object, gt.relation, gt.goal_object)
    assert got.task_objects == gt.task_objects


def _obj(iid, oid, xy, color="", scale=1.0):
    return SceneObject(iid, oid, SimilarityTransform(np.eye(3), np.array([xy[0], xy[1], 0.75]), scale), color=color)


def _scene(objects) -> Scene:
    cam = Camera.look_at([0.0, -0.9, 1.35], [0.0, 0.02, 0.75])
    return Scene("test", SupportSurface(), tuple(objects), cam)


TWO_MUGS = _scene([_obj("mug-1", "mug", (0.2, 0.0), "red"), _obj("mug-2", "mug", (-0.2, 0.1), "blue", 1.2),
                   _obj("plate-1", "plate", (0.0, 0.25), "white"), _obj("banana-1", "banana", (0.0, -0.2), "yellow")])
TWO_CUPS = _scene([_obj("cup-a", "cup", (0.25, 0.0)), _obj("cup-b", "cup", (-0.25, 0.0)), _obj("spoon-1", "spoon", (0.0, -0.2)),
                   _obj("bowl-1", "bowl", (0.0, 0.2))])


@pytest.mark.parametrize(
    "text,expected",
    [
        ("Put the red mug on the plate", ("place", "mug-1", "on", "plate-1")),
        ("put the blue mug onto the plate", ("place", "mug-2", "on", "plate-1")),
        ("Place the bigger mug on top of the dish", ("place", "mug-2", "on", "plate-1")),
        ("move the smaller coffee mug next to the banana", ("place", "mug-1", "next_to", "banana-1")),
        ("I am hungry, put the banana on the plate", ("place", "banana-1", "on", "plate-1")),
        ("Could you set the ripe banana beside the dinner plate please", ("place", "banana-1", "next_to", "plate-1")),
        ("Grab the banana", ("pick_up", "banana-1", "lifted", None)),
        ("pick the banana up", ("pick_up", "banana-1", "lifted", None)),
        ("lift up the red mug", ("pick_up", "mug-1", "lifted", None)),
        ("Slide the plate to the left of the blue mug", ("push", "plate-1", "left_of", "mug-2")),
        ("shove the banana behind the red mug", ("push", "banana-1", "behind", "mug-1")),
        ("grab the banana and put it in the red mug", ("place", "banana-1", "in", "mug-1")),
        ("Put the fruit in front of the plate.", ("place", "banana-1", "in_front_of", "plate-1")),
        ("put the banana to the right-hand side of the plate", ("place", "banana-1", "right_of", "plate-1")),
        ("Move the banana to the plate", ("place", "banana-1", "on", "plate-1")),
        ("put the banana into the red mug", ("place", "banana-1", "in", "mug-1")),
    ],
)
def test_phrasings_synonyms_attributes(text, expected):
    t = parse_instruction(text, TWO_MUGS)
    assert (t.action, t.interaction_object, t.relation, t.goal_object) == expected


def test_left_and_right_cup_by_image_position():
    left = parse_instruction("Put the spoon in the left cup", TWO_CUPS)
    right = parse_instruction("Put the spoon in the right cup", TWO_CUPS)
    # the camera looks along +y, so world -x is image left
    assert (left.goal_object, right.goal_object) == ("cup-b", "cup-a")
    assert parse_instruction("Push the leftmost cup next to the bowl", TWO_CUPS).interaction_object == "cup-b"


def test_plurals_fold_to_singular():
    t = parse_instruction("put the spoon in one of the bowls", TWO_CUPS)
    assert t.goal_object == "bowl-1"


def test_ambiguous_reference_lists_candidates():
    with pytest.raises(ParseError) as err:
        parse_instruction("Put the spoon in the cup", TWO_CUPS)
    assert set(err.value.candidates) == {"cup-a", "cup-b"}
    assert "cup-a" in str(err.value) and "cup-b" in str(err.value) and "ambiguous" in str(err.value)


def test_unknown_reference_lists_the_scene():
    with pytest.raises(ParseError) as err:
        parse_instruction("Put the teapot on the plate", TWO_MUGS)
    assert "teapot" in str(err.value) and "mug-1" in str(err.value)
    assert set(err.value.candidates) >= {"mug-1", "plate-1"}
    with pytest.raises(ParseError, match="no green"):
        parse_instruction("Put the green mug on the plate", TWO_MUGS)
    with pytest.raises(ParseError, match="no action verb"):
        parse_instruction("The banana is yellow", TWO_MUGS)


def test_contract_and_registry():
    parser = get_parser("rules-v1")
    assert isinstance(parser, TaskParser)
    assert "rules-v1" in PARSERS.names()
    with pytest.raises(RegistryError):
        get_parser("rules-v0")
    spec = get_parser("rules-v1", include_obstacles=True).parse("Put the banana on the plate", TWO_MUGS)
    assert spec.task_objects[:2] == ("banana-1", "plate-1")
