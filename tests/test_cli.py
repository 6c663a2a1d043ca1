"""The photohoi-bench command: stable --json outputs, exit codes, and the demo job."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from photohoi_bench.cli.main import main
from photohoi_bench.recover.scene_files import scene_paths


def run_json(capsys, *argv) -> tuple[int, dict]:
    code = main([*argv, "--json"])
    return code, json.loads(capsys.readouterr().out)


def test_ls_objects_and_scenes(capsys):
    code, doc = run_json(capsys, "ls", "objects")
    assert code == 0 and doc["kind"] == "objects" and doc["count"] == 20
    mug = next(i for i in doc["items"] if i["id"] == "mug")
    assert {"handle", "body"} <= set(mug["parts"]) and mug["keep_upright"] is True
    code, doc = run_json(capsys, "ls", "scenes")
    assert code == 0 and doc["count"] == 30
    assert all(item["instructions"] >= 2 for item in doc["items"])


def test_ls_methods_is_empty_but_well_formed(capsys):
    code, doc = run_json(capsys, "ls", "methods")
    assert code == 0 and doc == {"kind": "methods", "count": 0, "items": []}


def test_validate_scenes_folder(capsys):
    folder = next(iter(scene_paths().values())).parent
    code, doc = run_json(capsys, "validate", str(folder))
    assert code == 0 and doc["ok"] is True and doc["failed"] == 0
    assert sum(i["kind"] == "scene" for i in doc["items"]) == 30


def test_validate_bad_files_fails_with_errors(capsys, tmp_path):
    (tmp_path / "notes.obj").write_text("this is not a mesh\n")
    (tmp_path / "bad.yaml").write_text("format: photohoi-scene/v1\n")
    code, doc = run_json(capsys, "validate", str(tmp_path / "notes.obj"), str(tmp_path / "bad.yaml"), str(tmp_path / "absent.stl"))
    assert code == 1 and doc["ok"] is False and doc["failed"] == 3
    by_name = {Path(i["path"]).name: i for i in doc["items"]}
    assert "notes.obj" in by_name["notes.obj"]["errors"][0]
    assert any("scene_id" in e for e in by_name["bad.yaml"]["errors"])
    assert "no such file" in by_name["absent.stl"]["errors"][0]


def test_unknown_scene_is_a_clear_error(capsys):
    assert main(["show", "scene", "kitchen-99"]) == 2
    assert "unknown scene 'kitchen-99'" in capsys.readouterr().err


def test_show_scene_writes_image_and_recording(capsys, tmp_path):
    code, doc = run_json(capsys, "show", "scene", "kitchen-01", "--out", str(tmp_path))
    assert code == 0
    from PIL import Image

    img = np.asarray(Image.open(doc["image"]))
    assert img.shape == (480, 640, 3) and img.std() > 10  # a rendered scene, not a blank frame
    assert Path(doc["rerun"]).stat().st_size > 10_000


def test_demo_on_two_scenes(monkeypatch, tmp_path, capsys):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    for path in list(scene_paths().values())[:2]:
        shutil.copy(path, scenes / path.name)
    monkeypatch.setenv("PHOTOHOI_SCENES_DIR", str(scenes))
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    summary = json.loads((out / "scenes.json").read_text())
    assert summary["scenes"] == 2 and summary["valid"] == 2
    assert len(list((out / "previews").glob("*.png"))) == 2
    assert len(list((out / "recordings").glob("*.rrd"))) == 2
    assert "2/2 scenes valid" in (out / "report.md").read_text()


def test_hand_info_json(capsys):
    code, doc = run_json(capsys, "hand", "info")
    assert code == 0 and doc["watertight"] is True and doc["n_vertices"] >= 700
    assert doc["joint_names"][0] == "wrist" and len(doc["joint_names"]) == 16
    assert 0.17 < doc["hand_length_m"] < 0.20


def test_hand_fit_round_trip(capsys, tmp_path):
    from photohoi_bench.core.types import HandState
    from photohoi_bench.hand import default_rig, forward, make_params, sample_pose_within_limits

    rig = default_rig()
    pose = sample_pose_within_limits(rig, np.random.default_rng(3), 1, 0.1)
    target = forward(rig, make_params(hand_pose=pose)).keypoints[0]
    kp_file = tmp_path / "kp.json"
    kp_file.write_text(json.dumps({"keypoints": (target * 1000).tolist(), "unit": "mm"}))
    code, doc = run_json(capsys, "hand", "fit", "--keypoints", str(kp_file))
    assert code == 0 and doc["mean_error_mm"] < 2.0
    state = HandState.load_json(doc["out"])
    refit = forward(rig, make_params(hand_pose=state.hand_pose[None], global_orient=state.global_orient[None], transl=state.transl[None])).keypoints[0]
    assert np.abs(refit - target).max() < 5e-3


def test_hand_fit_bad_keypoints(capsys, tmp_path):
    bad = tmp_path / "kp.json"
    bad.write_text(json.dumps({"keypoints": [[0, 0, 0]] * 20}))
    assert main(["hand", "fit", "--keypoints", str(bad)]) == 2
    assert "21 x 3" in capsys.readouterr().err


def test_plan_command_json(capsys, tmp_path):
    code, doc = run_json(capsys, "plan", "--scene", "kitchen-01", "--instruction", "I am hungry, put the banana on the plate", "--out", str(tmp_path))
    assert code == 0 and doc["ok"] is True
    assert doc["task"]["interaction_object"] == "banana-1" and doc["task"]["goal_object"] == "plate-1"
    from photohoi_bench.core.types import ObjectTrajectory

    traj = ObjectTrajectory.load_npz(doc["trajectory_path"])
    assert traj.num_frames == doc["num_frames"] and Path(doc["recording_path"]).is_file()


def test_plan_unknown_reference_is_an_error(capsys, tmp_path):
    assert main(["plan", "--scene", "kitchen-01", "--instruction", "put the teapot on the plate", "--out", str(tmp_path)]) == 2
    assert "teapot" in capsys.readouterr().err
