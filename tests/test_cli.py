"""The photohoi-bench command: stable --json outputs, exit codes, and the demo job."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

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


def test_ls_methods_lists_the_reference_method(capsys):
    code, doc = run_json(capsys, "ls", "methods")
    assert code == 0 and doc["kind"] == "methods" and doc["count"] == len(doc["items"]) >= 1
    ref = next(i for i in doc["items"] if i["id"] == "heuristic-grasp-v1")
    assert ref["kind"] == "reference" and ref["published"] is False


def test_superseded_methods_name_a_registered_successor_and_leave_the_demo_default(capsys):
    """Every ``superseded_by`` names a registered method of the same kind that is not itself
    superseded along a cycle; the demo's default (current_methods) is the rest, one PhotoHOI."""
    from photohoi_bench.methods.registry import METHODS, current_methods

    code, doc = run_json(capsys, "ls", "methods")
    by_id = {i["id"]: i for i in doc["items"]}
    for item in doc["items"]:
        if "superseded_by" in item:
            nxt = by_id[item["superseded_by"]]
            assert nxt["kind"] == item["kind"], item
            seen = {item["id"]}
            while "superseded_by" in nxt:  # the chain ends at a current method
                assert nxt["id"] not in seen
                seen.add(nxt["id"])
                nxt = by_id[nxt["superseded_by"]]
    current = current_methods()
    assert set(current) == {m for m in METHODS.names() if "superseded_by" not in by_id[m]}
    assert {"heuristic-grasp-v1", "graspd-ref", "track-ref-v5"} <= set(current)
    # (.get: other tests register kind-less stand-in methods in the same process)
    assert [m for m in current if by_id[m].get("kind") == "photohoi"] == ["photohoi-v8"]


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


def test_demo_runs_a_short_protocol_and_writes_report_and_recordings(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--objects", "can", "--methods", "heuristic-grasp-v1,photohoi-v1", "--trials-per-object", "1",
                 "--workers", "0"]) == 0
    summary = json.loads((out / "demo.json").read_text())
    assert summary["scenes_valid"] == 30 and summary["trials"] == len(summary["methods"]) >= 1
    assert len(list((out / "scenes").glob("*.png"))) == 30
    assert len(summary["recordings"]) == summary["trials"] and all(Path(p).stat().st_size > 10_000 for p in summary["recordings"])
    report = Path(summary["report"]).read_text()
    assert all(m in report for m in summary["methods"]) and "TSR" in report


def test_hand_info_json(capsys):
    code, doc = run_json(capsys, "hand", "info")
    assert code == 0 and doc["watertight"] is True and doc["n_vertices"] >= 700
    assert doc["joint_names"][0] == "wrist" and len(doc["joint_names"]) == 16
    assert 0.17 < doc["hand_length_m"] < 0.20
    # hand info computes these without trimesh (it would cost the command a second): the same figures
    import trimesh

    from photohoi_bench.hand import default_rig

    rig = default_rig()
    mesh = trimesh.Trimesh(np.array(rig.vertices), np.array(rig.faces), process=False)
    assert doc["is_volume"] is bool(mesh.is_volume) and doc["volume_m3"] == pytest.approx(mesh.volume, rel=1e-9)


def test_hand_fit_round_trip(capsys, tmp_path):
    from photohoi_bench.core.types import HandState
    from photohoi_bench.hand import default_rig, forward, make_params, rig_for, sample_pose_within_limits

    rig = default_rig()
    pose = sample_pose_within_limits(rig, np.random.default_rng(3), 1, 0.1)
    target = forward(rig, make_params(hand_pose=pose)).keypoints[0]
    kp_file = tmp_path / "kp.json"
    kp_file.write_text(json.dumps({"keypoints": (target * 1000).tolist(), "unit": "mm"}))
    # keypoints of the rig itself: the shape prior centred on the rig's anatomy (the default, mano, is for MANO's)
    code, doc = run_json(capsys, "hand", "fit", "--keypoints", str(kp_file), "--prior", "rig")
    assert code == 0 and doc["mean_error_mm"] < 2.0
    state = HandState.load_json(doc["out"])
    rig = rig_for(state.side, 1.0, state.shape)  # the fitted hand's proportions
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


# --- evaluate-grasp, replay, controls write ------------------------------------------------------
CONTROL_SCENE = "control:can"
CAN_TOP = 0.75  # control_scene's table height: the can's canonical origin in the world


@pytest.fixture(scope="module")
def control_sequences(tmp_path_factory):
    """Good (.npz) and offset (.json) pick-up controls of the can, written by ``controls write``."""
    folder = tmp_path_factory.mktemp("controls")
    paths = {"good": folder / "good.npz", "offset": folder / "offset.json"}
    for variant, path in paths.items():
        assert main(["controls", "write", "--scene", CONTROL_SCENE, "--instance", "obj", "--variant", variant, "--out", str(path)]) == 0
        assert path.is_file()
    return paths


def _grasp_state(sequence_path):
    from photohoi_bench.core.types import HOISequence

    seq = HOISequence.load_npz(sequence_path)
    return seq.hand.state(seq.phase("grasp").end - 1)


def test_evaluate_grasp_json(capsys, tmp_path, control_sequences):
    from photohoi_bench.core.types import HandState

    state = _grasp_state(control_sequences["good"])
    hand = tmp_path / "hand.json"
    # in the can's own frame (the can stands at (0, 0, CAN_TOP) in the control scene)
    HandState(state.global_orient, state.hand_pose, state.transl - np.array([0.0, 0.0, CAN_TOP]), state.scale, state.side).save_json(hand)
    code, doc = run_json(capsys, "evaluate-grasp", "--hand", str(hand), "--object", "can")
    assert code == 0
    assert {"hand", "hand_frame", "object", "object_pose", "geometric", "simulation_displacement_cm", "hold_test",
            "lift_and_shake", "backend", "friction", "side", "scale", "timing"} <= set(doc)
    assert set(doc["geometric"]) >= {"iv_cm3", "id_mm", "cr_percent", "cr_coupled_percent", "sp_mm"}
    hold = doc["hold_test"]
    assert hold["passed"] is True and hold["directions"] == ["+x", "-x", "+y", "-y", "+z", "-z"]
    assert len(hold["per_direction_displacement_m"]) == 6 and all(hold["per_direction_contact"])
    assert doc["lift_and_shake"]["passed"] is True
    assert doc["hand_frame"] == "object" and doc["geometric"]["cr_percent"] > 5.0


def test_evaluate_grasp_failing_grasp_exits_0(capsys, tmp_path):
    from photohoi_bench.core.types import HandState, RigidPose

    hand, pose = tmp_path / "hand.json", tmp_path / "pose.json"
    HandState(transl=np.array([0.3, 0.0, 1.0])).save_json(hand)  # far from the object
    RigidPose(np.eye(3), np.array([0.0, 0.0, 0.75])).save_json(pose)
    code, doc = run_json(capsys, "evaluate-grasp", "--hand", str(hand), "--object", "block", "--object-pose", str(pose))
    assert code == 0 and doc["hand_frame"] == "world"
    assert doc["hold_test"]["passed"] is False and doc["lift_and_shake"]["passed"] is False
    assert doc["geometric"]["cr_percent"] == 0.0


def test_evaluate_grasp_bad_inputs(capsys, tmp_path):
    bad = tmp_path / "hand.json"
    bad.write_text(json.dumps({"record": "HandState", "hand_pose": [0.0] * 44}))
    assert main(["evaluate-grasp", "--hand", str(bad), "--object", "can"]) == 2
    err = capsys.readouterr().err
    assert "hand.json" in err and "hand_pose" in err
    good = tmp_path / "ok.json"
    from photohoi_bench.core.types import HandState

    HandState().save_json(good)
    assert main(["evaluate-grasp", "--hand", str(good), "--object", "teapot"]) == 2
    assert "teapot" in capsys.readouterr().err
    assert main(["evaluate-grasp", "--hand", str(good), "--object", str(tmp_path / "absent.obj")]) == 2
    assert "absent.obj" in capsys.readouterr().err
    pose = tmp_path / "pose.json"
    pose.write_text(json.dumps({"rotation_matrix": [[2, 0, 0], [0, 1, 0], [0, 0, 1]], "translation": [0, 0, 0]}))
    assert main(["evaluate-grasp", "--hand", str(good), "--object", "can", "--object-pose", str(pose)]) == 2
    err = capsys.readouterr().err
    assert "pose.json" in err and "rotation_matrix" in err


def test_replay_good_control(capsys, tmp_path, control_sequences):
    record = tmp_path / "good.rrd"
    code, doc = run_json(capsys, "replay", str(control_sequences["good"]), "--scene", CONTROL_SCENE, "--record", str(record))
    assert code == 0 and doc["tsr"] is True and doc["scr"] is True and doc["failure_category"] is None
    assert {"sequence", "scene_id", "backend", "task", "diverged", "message", "events", "tsr", "scr", "failure_category",
            "failure_message", "conditions", "reasons", "geometric", "recording", "timing"} <= set(doc)
    kinds = [e["kind"] for e in doc["events"]]
    assert "first_contact" in kinds and "lift_off" in kinds
    assert doc["reasons"] == [] and all(c["passed"] for c in doc["conditions"])
    assert set(doc["geometric"]) >= {"iv_cm3", "id_mm", "cr_percent", "cr_coupled_percent", "sp_mm", "frames"}
    assert Path(doc["recording"]).stat().st_size > 10_000


def test_replay_offset_control_fails_with_reason(capsys, control_sequences):
    code, doc = run_json(capsys, "replay", str(control_sequences["offset"]), "--scene", CONTROL_SCENE)
    assert code == 0 and doc["tsr"] is False and doc["failure_category"] == "not_grasped"
    carried = next(c for c in doc["conditions"] if c["name"] == "carried")
    assert carried["passed"] is False and "never carried" in carried["reason"]
    assert any(r.startswith("carried:") for r in doc["reasons"])
    # judge-v2's grip may let a fingertip graze the can (tests/test_sim_replay.py); it never lifts it
    assert "lift_off" not in [e["kind"] for e in doc["events"]]


def test_replay_and_controls_bad_inputs(capsys, tmp_path, control_sequences):
    assert main(["replay", str(tmp_path / "absent.npz"), "--scene", CONTROL_SCENE]) == 2
    assert "absent.npz" in capsys.readouterr().err
    wrong = tmp_path / "seq.txt"
    wrong.write_text("hello")
    assert main(["replay", str(wrong), "--scene", CONTROL_SCENE]) == 2
    assert "seq.txt" in capsys.readouterr().err
    broken = tmp_path / "broken.json"
    doc = json.loads(Path(control_sequences["offset"]).read_text())
    doc["hand"]["hand_pose"] = [row[:44] for row in doc["hand"]["hand_pose"]]
    broken.write_text(json.dumps(doc))
    assert main(["replay", str(broken), "--scene", CONTROL_SCENE]) == 2
    err = capsys.readouterr().err
    assert "broken.json" in err and "hand_pose" in err
    # a sequence of another scene
    assert main(["replay", str(control_sequences["good"]), "--scene", "control:block"]) == 2
    assert "scene_id" in capsys.readouterr().err
    assert main(["replay", str(control_sequences["good"]), "--scene", "kitchen-99"]) == 2
    assert "kitchen-99" in capsys.readouterr().err
    assert main(["controls", "write", "--scene", CONTROL_SCENE, "--instance", "nope", "--out", str(tmp_path / "x.npz")]) == 2
    assert "--instance" in capsys.readouterr().err
    assert main(["controls", "write", "--scene", CONTROL_SCENE, "--instance", "obj", "--variant", "wobbly", "--out", str(tmp_path / "x.npz")]) == 2
    assert "--variant" in capsys.readouterr().err
