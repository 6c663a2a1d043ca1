"""The 30 protocol scenes: coverage, validity, and clear errors for bad scene files."""

from __future__ import annotations

import copy
from collections import Counter
from pathlib import Path

import pytest
import yaml

from photohoi_bench.core.errors import SceneFileError
from photohoi_bench.core.types import RELATIONS
from photohoi_bench.objects import OBJECTS
from photohoi_bench.recover.scene_files import (
    check_physical_consistency,
    load_scene,
    load_scene_file,
    parse_scene_dict,
    scene_paths,
    validate_scene_file,
)

SCENES = scene_paths()


def test_there_are_thirty_scenes():
    assert len(SCENES) == 30


@pytest.mark.parametrize("scene_id", sorted(SCENES))
def test_scene_is_valid_and_physically_consistent(scene_id):
    report = validate_scene_file(SCENES[scene_id])
    assert report.ok, report.errors
    scene = load_scene_file(SCENES[scene_id])
    assert 3 <= len(scene.objects) <= 8
    assert len(scene.instructions) >= 2


def test_coverage_of_relations_and_objects():
    scenes = [load_scene_file(p) for p in SCENES.values()]
    relations = Counter(i.task.relation for s in scenes for i in s.instructions)
    actions = Counter(i.task.action for s in scenes for i in s.instructions)
    assert set(relations) == set(RELATIONS), relations
    assert {"place", "pick_up", "push"} <= set(actions)
    scenes_as_interaction = Counter()
    for s in scenes:
        for oid in {s.object(i.task.interaction_object).object_id for i in s.instructions}:
            scenes_as_interaction[oid] += 1
    for oid in OBJECTS.names():
        assert scenes_as_interaction[oid] >= 2, f"{oid} is the interaction object in only {scenes_as_interaction[oid]} scene(s)"


def _scene_dict(scene_id: str = "kitchen-01") -> dict:
    return yaml.safe_load(SCENES[scene_id].read_text())


def _write(tmp_path: Path, data: dict, name: str | None = None) -> Path:
    path = tmp_path / f"{name or data['scene_id']}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_load_by_id_suggests_close_names():
    with pytest.raises(Exception, match="did you mean 'kitchen-01'"):
        load_scene("kitchen-1")


def test_missing_and_malformed_files_name_the_file(tmp_path):
    with pytest.raises(SceneFileError, match="nope.yaml: scene file not found"):
        load_scene_file(tmp_path / "nope.yaml")
    bad = tmp_path / "broken.yaml"
    bad.write_text("objects: [unclosed\n")
    with pytest.raises(SceneFileError, match="broken.yaml: not valid YAML"):
        load_scene_file(bad)


def test_schema_errors_name_the_field(tmp_path):
    data = _scene_dict()
    del data["objects"][1]["position"]
    with pytest.raises(SceneFileError, match=r"\$\.objects\[1\]: 'position' is a required property"):
        load_scene_file(_write(tmp_path, data))
    data = _scene_dict()
    data["instructions"][0]["task"]["relation"] = "onto"
    with pytest.raises(SceneFileError, match=r"\$\.instructions\[0\]\.task\.relation"):
        load_scene_file(_write(tmp_path, data))
    data = _scene_dict()
    data["format"] = "photohoi-scene/v0"
    with pytest.raises(SceneFileError, match=r"\$\.format"):
        load_scene_file(_write(tmp_path, data))


def test_unknown_object_id_is_named_with_suggestion(tmp_path):
    data = _scene_dict()
    data["objects"][0]["object"] = "bananna"
    with pytest.raises(SceneFileError, match=r"objects\[0\] \(banana-1\)\.object: unknown object 'bananna'; did you mean 'banana'"):
        load_scene_file(_write(tmp_path, data))


def test_instruction_naming_an_absent_object(tmp_path):
    data = _scene_dict()
    data["instructions"][0]["task"]["goal"] = "bowl-1"
    with pytest.raises(SceneFileError, match=r"instructions\[0\] \(i1\)\.task: names object 'bowl-1', which is not in the scene"):
        load_scene_file(_write(tmp_path, data))


def test_scene_id_must_match_file_name(tmp_path):
    with pytest.raises(SceneFileError, match="must match the file name"):
        load_scene_file(_write(tmp_path, _scene_dict(), name="other"))


def test_floating_sunk_and_overlapping_objects_are_reported():
    base = _scene_dict()
    floating = copy.deepcopy(base)
    floating["objects"][0]["position"][2] += 0.01
    problems = check_physical_consistency(parse_scene_dict(floating))
    assert any("banana-1: floats 10.0 mm" in p for p in problems), problems
    sunk = copy.deepcopy(base)
    sunk["objects"][1]["position"][2] -= 0.005
    problems = check_physical_consistency(parse_scene_dict(sunk))
    assert any("plate-1: penetrates the support by 5.0 mm" in p for p in problems), problems
    overlap = copy.deepcopy(base)
    overlap["objects"][3]["position"] = list(overlap["objects"][2]["position"])  # apple into the mug
    problems = check_physical_consistency(parse_scene_dict(overlap))
    assert any("interpenetrate" in p and "apple-1" in p and "mug-1" in p for p in problems), problems
    off = copy.deepcopy(base)
    off["objects"][0]["position"][0] = 0.7
    problems = check_physical_consistency(parse_scene_dict(off))
    assert any("leaves the table top" in p for p in problems), problems
    assert check_physical_consistency(parse_scene_dict(base)) == []


def test_validate_reports_instead_of_raising(tmp_path):
    data = _scene_dict()
    data["objects"][0]["position"][2] += 0.02
    report = validate_scene_file(_write(tmp_path, data))
    assert not report.ok and any("floats" in e for e in report.errors)
    assert report.to_dict()["ok"] is False
