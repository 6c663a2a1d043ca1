"""Bad input to every command (issue #20): exit 2, one line on stderr naming the file or flag and
the field (and the likely unit where a unit cannot be right), never a traceback, and no file
written: each case runs in an empty working folder (the default store is runs/results.sqlite
there) whose listing is compared before and after. Also: the flags' help and vocabulary, and
the JSON keys of ``validate`` that docs/cli.md documents."""

from __future__ import annotations

import argparse
import json
import os
import re
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from photohoi_bench.cli.main import build_parser, main

DOCS = Path(__file__).resolve().parents[1] / "docs" / "cli.md"


def _listing(root: Path) -> dict[str, tuple[int, float]]:
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime) for p in sorted(root.rglob("*"))}


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def bad(capsys, root: Path, argv: list[str], *needles: str) -> str:
    """Run ``argv``; assert exit 2, one stderr line containing every needle, no traceback, and the
    folder unchanged. Returns the line."""
    before = _listing(root)
    code = main(argv)
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("warning:")]
    assert code == 2, (argv, code, err)
    assert len(lines) == 1 and lines[0].startswith("error: "), (argv, err)
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (argv, n, lines[0])
    assert _listing(root) == before, (argv, "files changed")
    return lines[0]


# --- fixtures: a small results store with one recorded run ----------------------------------------
@pytest.fixture
def store(workdir):
    from photohoi_bench.core.types import TrialResult
    from photohoi_bench.protocol.spec import get_protocol
    from photohoi_bench.protocol.store import ResultsStore

    db = workdir / "runs" / "results.sqlite"
    spec = get_protocol("real-photo-v1").spec_for("real-photo-v1/mug/000", "heuristic-grasp-v1")
    with ResultsStore(db) as s:
        s.create_run("r1", protocol="real-photo-v1", methods=["heuristic-grasp-v1"], seed=spec.seed, trials_per_object=1,
                     objects=["mug"], config={"run_dir": str(workdir / "out" / "r1"), "record": "all"}, versions={},
                     git_commit=None)
        s.put_result("r1", spec, TrialResult(spec.trial_id, "heuristic-grasp-v1", False, True, failure_category="not_grasped",
                                             failure_message="never lifted"), "trials/heuristic-grasp-v1/mug/000.rrd")
        s.finish_session("r1", s.start_session("r1", 0), complete=True)
    return db


# --- stores and runs: read-only commands never create or change a file -----------------------------
def test_unknown_run_or_missing_store_creates_nothing(capsys, workdir):
    for argv in (["results", "r9"], ["report", "r9"], ["inspect", "r9"], ["trial", "r9", "real-photo-v1/mug/000"],
                 ["run", "--resume", "r9"], ["runs", "prune", "--run", "r9"]):
        bad(capsys, workdir, argv, "--db", "runs/results.sqlite")
    assert main(["ls", "runs"]) == 0 and not (workdir / "runs").exists()
    capsys.readouterr()


@pytest.mark.parametrize("content", [b"", b"name: not a store\n", b"SQLite format 2\x00 nearly"])
def test_a_db_that_is_not_sqlite_is_named_and_left_alone(capsys, workdir, content):
    f = workdir / "empty.yaml"
    f.write_bytes(content)
    for argv in (["results", "r1"], ["ls", "runs"], ["report", "r1"], ["inspect", "r1"], ["runs", "prune", "--older-than", "0"],
                 ["run", "--methods", "heuristic-grasp-v1", "--objects", "mug", "--trials-per-object", "1"]):
        bad(capsys, workdir, [*argv, "--db", str(f)], "--db", "empty.yaml")
    assert f.read_bytes() == content


def test_unknown_run_in_an_existing_store(capsys, store, workdir):
    line = bad(capsys, workdir, ["results", "r9", "--db", str(store)], "r9", "r1")
    assert "no run" in line
    bad(capsys, workdir, ["run", "--resume", "r9", "--db", str(store)], "r9")
    assert not (store.parent / "results.sqlite-wal").exists()  # opened read-only, immutable: no journal left


def test_resume_with_a_method_the_run_lacks(capsys, store, workdir):
    bad(capsys, workdir, ["run", "--resume", "r1", "--methods", "photohoi-v6", "--db", str(store)],
        "photohoi-v6", "not among the run's methods", "heuristic-grasp-v1")


def test_inspect_unknown_trial_method_or_object(capsys, store, workdir):
    for flag, value in (("--trial", "real-photo-v1/mug/099"), ("--method", "photohoi-v9"), ("--object", "teapot")):
        bad(capsys, workdir, ["inspect", "r1", "--db", str(store), flag, value], f"inspect {flag}", value)


def test_inspect_pruned_recording(capsys, store, workdir):
    bad(capsys, workdir, ["inspect", "r1", "--db", str(store)], "recording", "000.rrd")


def test_run_rejects_before_creating_the_store(capsys, workdir):
    cases = [
        (["--methods", "photohoi-v9"], ("--methods", "photohoi-v9")),
        (["--methods", "heuristic-grasp-v1", "--objects", "teapot"], ("--objects", "teapot")),
        (["--methods", "heuristic-grasp-v1", "--trials-per-object", "0"], ("--trials-per-object",)),
        (["--methods", "heuristic-grasp-v1", "--protocol", "real-photo-v9"], ("--protocol", "real-photo-v9")),
        (["--methods", "heuristic-grasp-v1", "--workers", "-1"], ("--workers",)),
        (["--methods", "heuristic-grasp-v1,heuristic-grasp-v1"], ("--methods", "twice")),
    ]
    for extra, needles in cases:
        bad(capsys, workdir, ["run", *extra], *needles)
    assert not (workdir / "runs").exists()


# --- input files whose units cannot be right -------------------------------------------------------
def _rest_keypoints():
    from photohoi_bench.hand import default_rig, forward, make_params

    return np.asarray(forward(default_rig(), make_params()).keypoints[0])


@pytest.mark.parametrize("doc,unit", [({"unit": "m"}, "mm"), ({}, "mm"), ({"unit": "cm"}, "mm")])
def test_hand_fit_keypoints_1000x_off(capsys, workdir, doc, unit):
    kp = workdir / "kp.json"
    kp.write_text(json.dumps({"keypoints": (_rest_keypoints() * 1000).tolist(), **doc}))
    line = bad(capsys, workdir, ["hand", "fit", "--keypoints", str(kp)], "kp.json", "'keypoints'", f'"unit": "{unit}"')
    if not doc:
        assert "no 'unit' field" in line


def test_hand_fit_keypoints_metres_labelled_mm_and_bad_files(capsys, workdir):
    kp = workdir / "kp.json"
    kp.write_text(json.dumps({"keypoints": _rest_keypoints().tolist(), "unit": "mm"}))
    bad(capsys, workdir, ["hand", "fit", "--keypoints", str(kp)], "kp.json", '"unit": "m"')
    npy = workdir / "kp.npy"
    np.save(npy, _rest_keypoints() * 1000)
    bad(capsys, workdir, ["hand", "fit", "--keypoints", str(npy)], "kp.npy", "mm")
    kp.write_text(json.dumps({"keypoints": _rest_keypoints().tolist(), "unit": "inch"}))
    bad(capsys, workdir, ["hand", "fit", "--keypoints", str(kp)], "kp.json", "'unit'", "inch")
    bad(capsys, workdir, ["hand", "fit", "--keypoints", str(workdir / "absent.json")], "--keypoints", "absent.json")


def _box(path: Path, size: float) -> Path:
    import trimesh

    trimesh.creation.box(extents=(size, size, size)).export(path)
    return path


def test_validate_a_mesh_in_millimetres_or_the_size_of_a_room(capsys, workdir):
    """``validate`` reports (exit 1, its documented status for files that fail validation) with
    an error naming the likely unit; it writes nothing."""
    mm, room, ok = _box(workdir / "cube_mm.stl", 100.0), _box(workdir / "room.obj", 4.0), _box(workdir / "cube.obj", 0.1)
    before = _listing(workdir)
    code = main(["validate", str(mm), str(room), str(ok), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 1 and doc["failed"] == 2 and _listing(workdir) == before
    by = {Path(i["path"]).name: i for i in doc["items"]}
    assert "millimetres" in by["cube_mm.stl"]["errors"][0] and "100 m" in by["cube_mm.stl"]["errors"][0]
    assert "room" in by["room.obj"]["errors"][0] and by["cube.obj"]["ok"] is True


def test_user_meshes_in_millimetres_are_rejected_where_used(capsys, workdir):
    from photohoi_bench.core.types import HandState

    mm = _box(workdir / "cube_mm.stl", 100.0)
    hand = workdir / "hand.json"
    HandState().save_json(hand)
    bad(capsys, workdir, ["evaluate-grasp", "--hand", str(hand), "--object", str(mm)], "--object", "cube_mm.stl", "millimetres")
    bad(capsys, workdir, ["synthesize", "--object", str(mm), "--instruction", "pick it up", "--out", "out"],
        "--object", "cube_mm.stl", "millimetres")


def test_evaluate_grasp_handstate_lacking_fields(capsys, workdir):
    for missing in ("hand_pose", "transl", "global_orient"):
        doc = {"record": "HandState", "global_orient": [0.0] * 3, "hand_pose": [0.0] * 45, "transl": [0.0] * 3}
        del doc[missing]
        f = workdir / f"no_{missing}.json"
        f.write_text(json.dumps(doc))
        bad(capsys, workdir, ["evaluate-grasp", "--hand", str(f), "--object", "can"], "--hand", f.name, repr(missing))


def test_evaluate_grasp_hand_far_from_its_object(capsys, workdir):
    from photohoi_bench.core.types import HandState

    far = workdir / "far.json"
    HandState(transl=np.array([80.0, 0.0, 40.0])).save_json(far)  # millimetres written as metres
    bad(capsys, workdir, ["evaluate-grasp", "--hand", str(far), "--object", "can"], "far.json", "'transl'", "millimetres")
    world = workdir / "world.json"
    HandState(transl=np.array([0.0, 0.0, 1.5])).save_json(world)
    bad(capsys, workdir, ["evaluate-grasp", "--hand", str(world), "--object", "can"], "'transl'", "--object-pose")
    bad(capsys, workdir, ["evaluate-grasp", "--hand", str(world), "--object", "can", "--friction", "-1"], "--friction")


# --- early rejection: synthesize, replay --------------------------------------------------------------
def test_synthesize_leaves_no_out_folder(capsys, workdir):
    base = ["synthesize", "--instruction", "put the banana on the plate", "--out", "new-out"]
    bad(capsys, workdir, [*base, "--scene", "kitchen-99"], "--scene", "kitchen-99")
    bad(capsys, workdir, [*base, "--scene", "kitchen-01", "--method", "photohoi-v9"], "--method", "photohoi-v9")
    bad(capsys, workdir, [*base], "exactly one of")
    bad(capsys, workdir, [*base, "--image", "absent.png"], "--image", "absent.png")
    assert not (workdir / "new-out").exists()


def test_replay_missing_file_before_the_physics(capsys, workdir):
    import sys

    fresh = "photohoi_bench.sim.replay" not in sys.modules
    bad(capsys, workdir, ["replay", "absent.npz", "--scene", "kitchen-01"], "absent.npz")
    bad(capsys, workdir, ["replay", "seq.txt", "--scene", "kitchen-01"], "seq.txt")
    if fresh:  # rejected before the simulator was imported
        assert "photohoi_bench.sim.replay" not in sys.modules


def test_an_unknown_method_is_rejected_before_any_model_code(workdir):
    """In a fresh interpreter: `run` with an unknown method imports neither torch nor mujoco."""
    import subprocess
    import sys

    code = ("import sys; from photohoi_bench.cli.main import main; rc = main(['run', '--methods', 'nope']); "
            "print(rc, 'torch' in sys.modules, 'mujoco' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=workdir,
                         env={**os.environ, "MUJOCO_GL": "egl"})
    assert out.stdout.split() == ["2", "False", "False"], out.stdout + out.stderr
    assert not (workdir / "runs").exists()


# --- one vocabulary -------------------------------------------------------------------------------------
def _all_parsers(parser: argparse.ArgumentParser, prefix: str = ""):
    yield prefix or "photohoi-bench", parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _all_parsers(sub, f"{prefix} {name}".strip())


def test_every_flag_of_every_command_has_help():
    missing = []
    for name, parser in _all_parsers(build_parser()):
        for action in parser._actions:
            if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction, argparse._VersionAction)):
                continue
            if not action.help or action.help == argparse.SUPPRESS:
                missing.append(f"{name}: {'/'.join(action.option_strings) or action.dest}")
    assert not missing, missing


def test_one_meaning_per_flag():
    """--backend is the physics backend wherever it is not a deprecated alias; the recording
    switch is --no-record; --db defaults to the one store."""
    from photohoi_bench.protocol.store import DEFAULT_DB_PATH

    for name, parser in _all_parsers(build_parser()):
        for action in parser._actions:
            deprecated = (action.help or "").startswith("deprecated alias")
            if "--backend" in action.option_strings and not deprecated:
                assert "physics" in action.help, name
            assert "--no-recording" not in action.option_strings or deprecated, name
            if "--db" in action.option_strings:
                assert action.default == DEFAULT_DB_PATH, name


def test_deprecated_aliases_still_work(capsys, workdir):
    args = build_parser().parse_args(["plan", "--scene", "kitchen-01", "--instruction", "x", "--no-recording"])
    assert args.no_record is True
    args = build_parser().parse_args(["recover", "--image", "a.png", "--instruction", "x", "--out", "o", "--backend", "sam3d"])
    assert args.recovery_backend == "sam3d"
    assert "deprecated" in capsys.readouterr().err


# --- JSON keys documented in docs/cli.md are the printed ones -----------------------------------------
def _documented_keys(section: str) -> set[str]:
    text = DOCS.read_text()
    m = re.search(rf"<!-- keys:{section} -->(.*?)<!-- /keys -->", text, re.S)
    assert m, f"docs/cli.md has no key list '{section}'"
    return set(re.findall(r"`([a-z_0-9]+)`", m.group(1)))


def test_validate_mesh_item_keys_are_the_documented_ones(capsys, workdir):
    ok = _box(workdir / "cube.obj", 0.1)
    assert main(["validate", str(ok), "--json"]) == 0
    item = json.loads(capsys.readouterr().out)["items"][0]
    assert set(item) == _documented_keys("validate-mesh")
    assert item["volume_m3"] == pytest.approx(1e-3) and item["degenerate_faces_removed"] == 0


def test_validate_document_keys_are_the_documented_ones(capsys, workdir):
    ok = _box(workdir / "cube.obj", 0.1)
    main(["validate", str(ok), "--json"])
    assert set(json.loads(capsys.readouterr().out)) == _documented_keys("validate")


def test_runs_prune_dry_run_and_prune(capsys, store, workdir):
    trials = workdir / "out" / "r1" / "trials" / "m"
    trials.mkdir(parents=True)
    (trials / "000.rrd").write_bytes(b"x" * 5000)
    assert main(["runs", "prune", "--run", "r1", "--db", str(store), "--dry-run", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["dry_run"] and doc["freed_bytes"] == 5000 and (trials / "000.rrd").exists()
    assert main(["runs", "prune", "--older-than", "0", "--db", str(store), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["freed_bytes"] == 5000 and not (workdir / "out" / "r1" / "trials").exists()
    with sqlite3.connect(store) as c:  # the results are kept
        assert c.execute("SELECT COUNT(*) FROM results").fetchone()[0] == 1
