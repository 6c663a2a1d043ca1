"""Instructions as people write them (issue 20, part 7): names across kinds, references by
attribute or category, requests without a verb, and what the parser says when it is unsure.

The scenes here are built in the test (not the protocol scenes of the held-out paraphrase sets),
so that these cases exercise the mechanisms, not the held-out data.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from photohoi_bench.cli.main import main
from photohoi_bench.core.errors import ParseError
from photohoi_bench.core.types import Camera, Scene, SceneObject, SimilarityTransform, SupportSurface, TaskSpec
from photohoi_bench.parse import ParseResult, TaskParser, UNSURE_BELOW, analyse_instruction, parse_instruction
from photohoi_bench.parse.lexicon import CATEGORY, EXACT, NEAR, kind_names, name_match


def _obj(iid, oid, xy, color="", scale=1.0):
    return SceneObject(iid, oid, SimilarityTransform(np.eye(3), np.array([xy[0], xy[1], 0.75]), scale), color=color)


def _scene(*objects) -> Scene:
    return Scene("test", SupportSurface(), tuple(objects), Camera.look_at([0.0, -0.9, 1.35], [0.0, 0.02, 0.75]))


def _t(task: TaskSpec) -> tuple:
    return (task.action, task.interaction_object, task.relation, task.goal_object)


# a mug and no cup; a can and a bin; three fruits of three colours
KITCHEN = _scene(_obj("mug-1", "mug", (0.2, 0.1), "green"), _obj("can-1", "can", (-0.2, 0.1), "red"),
                 _obj("bin-1", "bin", (0.0, 0.3), "grey"), _obj("sponge-1", "sponge", (0.1, -0.2), "blue"),
                 _obj("remote-1", "remote", (-0.1, -0.2), "black"), _obj("plate-1", "plate", (0.3, -0.1), "white"))
FRUIT = _scene(_obj("apple-1", "apple", (-0.2, 0.0), "red"), _obj("banana-1", "banana", (0.0, 0.0), "yellow"),
               _obj("orange-1", "orange", (0.2, 0.0), "orange"), _obj("bowl-1", "bowl", (0.0, 0.25), "white"),
               _obj("knife-1", "knife", (0.0, -0.2), "silver"))
CUP_AND_MUG = _scene(_obj("cup-1", "cup", (0.2, 0.0), "white"), _obj("mug-1", "mug", (-0.2, 0.0), "white"),
                     _obj("spoon-1", "spoon", (0.0, -0.2), "silver"))


# --- the lexicon ---------------------------------------------------------------------------------
def test_lexicon_strengths_come_from_the_library_and_everyday_words():
    assert name_match("mug", "coffee mug").strength == EXACT  # a library synonym
    assert name_match("mug", "cup").strength == NEAR  # a neighbouring kind's name
    assert name_match("bin", "trash can").strength == NEAR  # an everyday word
    assert name_match("cereal_box", "box").strength == NEAR  # the head noun of "cereal box"
    assert name_match("bin", "box").strength == NEAR  # ... and of the bin's "storage box"
    assert name_match("banana", "fruit").strength == CATEGORY
    assert name_match("spoon", "utensil").strength == CATEGORY
    assert name_match("banana", "utensil") is None and name_match("mug", "stapler") is None
    assert all(m.reason for m in kind_names("marker").values())


# --- a synonym across names ----------------------------------------------------------------------
def test_a_neighbouring_name_resolves_to_the_only_kind_present_and_says_so():
    result = analyse_instruction("Put the sponge in the cup", KITCHEN)
    assert _t(result.task) == ("place", "sponge-1", "in", "mug-1")
    assert result.unsure and result.confidence < UNSURE_BELOW
    assert "'cup'" in result.explanation and "mug-1" in result.explanation


def test_the_exact_name_wins_where_both_kinds_are_present():
    result = analyse_instruction("Put the spoon in the cup", CUP_AND_MUG)
    assert _t(result.task) == ("place", "spoon-1", "in", "cup-1")
    assert result.confidence == pytest.approx(1.0) and not result.unsure
    assert _t(parse_instruction("Put the spoon in the mug", CUP_AND_MUG))[3] == "mug-1"


def test_a_longer_name_beats_its_last_word():
    # "trash can" names the bin even with a soda can in the scene
    assert _t(parse_instruction("put the sponge in the trash can", KITCHEN)) == ("place", "sponge-1", "in", "bin-1")
    assert _t(parse_instruction("put the sponge on the soda can", KITCHEN))[3] == "can-1"


def test_a_colour_that_rules_out_the_library_name_falls_back_to_a_neighbour():
    # "dish" is the plate's library synonym, but the plate is white: the blue dish is the bowl
    scene = _scene(_obj("plate-1", "plate", (0.2, 0.0), "white"), _obj("bowl-1", "bowl", (-0.2, 0.0), "blue"),
                   _obj("apple-1", "apple", (0.0, -0.2), "red"))
    assert parse_instruction("put the apple in the blue dish", scene).goal_object == "bowl-1"
    assert parse_instruction("put the apple on the dish", scene).goal_object == "plate-1"


# --- a reference by attribute or category -----------------------------------------------------
def test_a_category_word_names_the_only_member_present():
    result = analyse_instruction("Slide my cutlery next to the bowl", FRUIT)
    assert _t(result.task) == ("push", "knife-1", "next_to", "bowl-1")
    assert "category" in result.explanation


def test_a_category_with_several_members_is_narrowed_by_colour_or_another_clause():
    assert parse_instruction("put the yellow fruit in the bowl", FRUIT).interaction_object == "banana-1"
    result = analyse_instruction("I'm hungry, put my fruit in the bowl, the red one", FRUIT)
    assert _t(result.task) == ("place", "apple-1", "in", "bowl-1")
    assert "narrowed by 'the red one'" in result.explanation
    # a pronoun takes its referent from the other clauses
    assert parse_instruction("my fruit, the orange one: put it in the bowl", FRUIT).interaction_object == "orange-1"


def test_an_attribute_alone_names_an_object():
    assert _t(parse_instruction("Pick up the silver one", FRUIT)) == ("pick_up", "knife-1", "lifted", None)
    assert parse_instruction("put the black thing on the plate", KITCHEN).interaction_object == "remote-1"


# --- instructions with no verb -----------------------------------------------------------------
@pytest.mark.parametrize(
    "text,expected",
    [
        ("tidy up: sponge in the trash can", ("place", "sponge-1", "in", "bin-1")),
        ("the remote should go before the bin", ("place", "remote-1", "in_front_of", "bin-1")),
        ("the sponge needs to be put next to the plate", ("place", "sponge-1", "next_to", "plate-1")),
        ("Remote on the plate, thanks!", ("place", "remote-1", "on", "plate-1")),
        ("the can ought to go to the left of the plate", ("place", "can-1", "left_of", "plate-1")),
        ("the mug should be left of the bin", ("place", "mug-1", "left_of", "bin-1")),
        ("I'd like the sponge by the mug", ("place", "sponge-1", "next_to", "mug-1")),
        ("Could you fetch the remote?", ("pick_up", "remote-1", "lifted", None)),
        ("bring me the can", ("pick_up", "can-1", "lifted", None)),
    ],
)
def test_verbless_and_fetch_requests(text, expected):
    assert _t(parse_instruction(text, KITCHEN)) == expected


@pytest.mark.parametrize("text", ["the sponge is in the bin", "Is the remote on the plate?", "The mug is green",
                                  "where is the sponge", "put the stapler in the bin", "put the sponge"])
def test_statements_questions_and_unknown_objects_are_not_requests(text):
    with pytest.raises(ParseError):
        parse_instruction(text, KITCHEN)


# --- unsure: what it understood, why, and the alternatives -------------------------------------
def test_a_tie_is_reported_with_every_reading_and_raises_from_parse():
    result = analyse_instruction("put the fruit in the bowl", FRUIT)
    assert result.task is None and result.ambiguous and result.unsure
    assert {a.task.interaction_object for a in result.alternatives} == {"apple-1", "banana-1", "orange-1"}
    assert all(a.explanation and 0 < a.score <= 1 for a in result.alternatives)
    with pytest.raises(ParseError, match="ambiguous") as err:
        parse_instruction("put the fruit in the bowl", FRUIT)
    assert set(err.value.candidates) == {"apple-1", "banana-1", "orange-1"}


def test_result_serialises_and_a_plain_parser_reports_no_confidence():
    doc = analyse_instruction("the remote should go before the bin", KITCHEN).to_dict()
    assert set(doc) == {"task", "confidence", "unsure", "explanation", "alternatives", "parser"}
    assert doc["task"]["interaction_object"] == "remote-1" and doc["parser"] == "rules-v1"
    json.dumps(doc)

    class Fixed(TaskParser):
        name = "fixed"

        def parse(self, instruction, scene, image=None):
            return TaskSpec("pick_up", "can-1", "lifted", None, ("can-1",))

    res = Fixed().analyse("anything", KITCHEN)
    assert isinstance(res, ParseResult) and res.confidence is None and not res.unsure and res.task.interaction_object == "can-1"


# --- the CLI ----------------------------------------------------------------------------------------
def test_cli_parse_prints_explanation_and_alternatives_only_when_unsure(capsys):
    assert main(["parse", "--scene", "kitchen-01", "--instruction", "Put the apple next to the mug"]) == 0
    out = capsys.readouterr().out
    assert "task: place apple-1 next_to mug-1" in out and "understood:" not in out
    # kitchen-01 has a mug and no cup
    assert main(["parse", "--scene", "kitchen-01", "--instruction", "put the apple next to the cup"]) == 0
    out = capsys.readouterr().out
    assert "(unsure)" in out and "understood:" in out and "'cup'" in out
    # fruit-12 has three fruits: ambiguous, exit 1, every reading listed
    assert main(["parse", "--scene", "fruit-12", "--instruction", "put the fruit on the plate"]) == 1
    out = capsys.readouterr().out
    assert "ambiguous" in out and "alternatives:" in out
    assert all(f"place {f} on plate-1" in out for f in ("apple-1", "banana-1", "orange-1"))
    # unparseable: one line on stderr, exit 2
    assert main(["parse", "--scene", "kitchen-01", "--instruction", "Put the teapot on the plate"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "teapot" in err and len(err.strip().splitlines()) == 1


def test_cli_parse_json(capsys):
    assert main(["parse", "--scene", "bin-20", "--instruction", "tidy up: sponge in the trash can", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["task"]["goal_object"] == "bin-1" and doc["unsure"] is True and doc["scene"] == "bin-20"
    assert "trash can" in doc["explanation"]


# --- negation, self-corrections, typos -----------------------------------------------------------
@pytest.mark.parametrize("text", ["Don't put the sponge in the bin", "never lift the can", "please do not push the mug next to the bin"])
def test_a_negated_command_is_refused_not_obeyed(text):
    with pytest.raises(ParseError, match="negated"):
        parse_instruction(text, KITCHEN)


def test_after_a_negated_command_the_positive_one_is_read_and_it_names_the_object():
    task = parse_instruction("Don't put the sponge in the bin, put it next to the mug", KITCHEN)
    assert _t(task) == ("place", "sponge-1", "next_to", "mug-1")


@pytest.mark.parametrize(
    "text,expected",
    [
        ("put the sponge on the plate, I mean next to the mug", ("place", "sponge-1", "next_to", "mug-1")),
        ("put the sponge in the bin... no wait, on the plate", ("place", "sponge-1", "on", "plate-1")),
        ("push the can next to the plate, sorry, the bin", ("push", "can-1", "next_to", "bin-1")),
    ],
)
def test_a_self_correction_replaces_what_it_corrects(text, expected):
    result = analyse_instruction(text, KITCHEN)
    assert _t(result.task) == expected and "corrected by" in result.explanation


def test_a_one_letter_typo_in_a_long_name_is_read_with_lower_confidence():
    result = analyse_instruction("put the spnoge in the bin", KITCHEN)
    assert _t(result.task) == ("place", "sponge-1", "in", "bin-1")
    assert result.unsure and "'spnoge' read as 'sponge'" in result.explanation
    with pytest.raises(ParseError):
        parse_instruction("put the sponge in the bun", KITCHEN)  # short names are never matched with a typo
    with pytest.raises(ParseError):
        parse_instruction("put the sausage in the bin", KITCHEN)  # two letters off


# --- the VLM parser's analysis ---------------------------------------------------------------------
def test_vlm_analyse_reports_the_vlm_task_or_the_fallback_and_why(monkeypatch):
    from photohoi_bench.parse import vlm

    reply = json.dumps({"action": "pick_up", "interaction_object": "can-1", "goal_object": None, "relation": "lifted", "task_objects": ["can-1"]})
    parser = vlm.VLMTaskParser(vlm.VLMConfig(endpoint="http://127.0.0.1:9/v1", model="m", max_attempts=1, fallback="rules-v1"))
    monkeypatch.setattr(parser, "_complete", lambda messages, ids: reply)
    res = parser.analyse("bring me the can", KITCHEN)
    assert _t(res.task) == ("pick_up", "can-1", "lifted", None) and res.confidence is None and "VLM" in res.explanation

    def down(messages, ids):
        raise vlm._Transient("connection refused")

    monkeypatch.setattr(parser, "_complete", down)
    res = parser.analyse("put the sponge in the cup", KITCHEN)  # the rules parser: the only mug, unsure
    assert _t(res.task) == ("place", "sponge-1", "in", "mug-1") and res.unsure
    assert "connection refused" in res.explanation and "rules-v1" in res.explanation
