"""Trial recordings (viz/trial_log.py): written from a synthetic sequence/replay, verified with
the rerun CLI and read back with rerun's RRD reader to check the entities."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from photohoi_bench.core.types import (
    Camera,
    HandSequence,
    HOISequence,
    ObjectTrajectory,
    Phase,
    ReplayResult,
    Scene,
    SceneObject,
    SimEvent,
    SimilarityTransform,
    SupportSurface,
    TaskSpec,
)
from photohoi_bench.metrics.task import ConditionResult, TaskEvaluation

TOP = 0.75
FPS = 30.0
N = 60
SETTLE = 15
PHASES = (Phase("approach", 0, 15), Phase("grasp", 15, 20), Phase("manipulation", 20, 45),
          Phase("release", 45, 52), Phase("retreat", 52, 60))


def _rerun_bin() -> str:
    exe = Path(sys.executable).with_name("rerun")
    if exe.exists():
        return str(exe)
    found = shutil.which("rerun")
    if not found:
        pytest.skip("the rerun CLI is not installed next to this Python")
    return found


def _env() -> dict:
    return {**os.environ, "RERUN_ANALYTICS": "false"}


def _scene() -> Scene:
    def obj(iid, xy):
        return SceneObject(iid, "block", SimilarityTransform(np.eye(3), np.array([xy[0], xy[1], TOP])))

    return Scene("synthetic", SupportSurface(top_height=TOP), (obj("block-1", (0.0, 0.0)), obj("block-2", (0.25, 0.0))),
                 Camera.look_at([0.0, -0.9, 1.35], [0.0, 0.0, TOP]))


def _sequence() -> HOISequence:
    task = TaskSpec("place", "block-1", "on", "block-2", ("block-1", "block-2"))
    s = np.clip((np.arange(N) - 20) / 24.0, 0, 1)
    pos = np.array([0.0, 0.0, TOP]) + np.array([0.25, 0.0, 0.04]) * s[:, None]
    pos[:, 2] += 0.1 * np.sin(np.pi * s)
    transl = pos + np.array([0.0, -0.08, 0.05])
    hand = HandSequence(np.tile([1.5, 0.0, 0.0], (N, 1)), np.zeros((N, 45)), transl)
    traj = ObjectTrajectory("block-1", pos, np.tile(np.eye(3), (N, 1, 1)), FPS)
    return HOISequence("synthetic", "test-method", task, hand, traj, PHASES)


def _replay(seq: HOISequence) -> ReplayResult:
    pos = seq.object_trajectory.positions.copy()
    pos[35:] = [pos[35, 0], pos[35, 1], TOP]  # dropped halfway
    pos = np.vstack([pos, np.tile(pos[-1], (SETTLE, 1))])
    n = len(pos)
    quat = np.tile([1.0, 0, 0, 0], (n, 1))
    contacts = np.zeros(n, dtype=np.int64)
    contacts[15:35] = 4
    return ReplayResult(
        backend="synthetic", object_id="block-1", record_dt=1 / FPS, times=np.arange(n) / FPS, object_positions=pos,
        object_quat_wxyz=quat, wrist_positions=seq.hand.transl[np.minimum(np.arange(n), N - 1)], wrist_quat_wxyz=quat,
        finger_qpos=np.zeros((n, 22)), hand_object_contacts=contacts, hand_object_force=contacts * 2.5,
        object_support_contacts=np.where(contacts > 0, 0, 2).astype(np.int64), other_ids=("block-2",),
        other_positions=np.tile([[0.25, 0.0, TOP]], (n, 1, 1)), other_quat_wxyz=np.tile([1.0, 0, 0, 0], (n, 1, 1)),
        hand_other_contacts=np.zeros((n, 1), dtype=np.int64), object_other_contacts=np.zeros((n, 1), dtype=np.int64),
        events=(SimEvent("first_contact", 0.5, other="hand"), SimEvent("lift_off", 0.7), SimEvent("drop", 1.17, detail="fell 5 cm")),
        sequence_end_time=(N - 1) / FPS)


def _evaluation() -> TaskEvaluation:
    conds = (ConditionResult("replay_valid", True, ("tsr", "scr")),
             ConditionResult("carried", False, ("tsr",), "dropped", "left the planned path by 9.1 cm at 1.17 s", 0.091),
             ConditionResult("relation", False, ("tsr",), "relation_not_met", "not on block-2"))
    return TaskEvaluation(False, True, conds, "dropped", "the object was dropped during manipulation", {"final_offset_m": 0.09})


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    from photohoi_bench.viz.trial_log import write_trial_recording

    seq = _sequence()
    path = tmp_path_factory.mktemp("rec") / "trial.rrd"
    out = write_trial_recording(_scene(), seq, _replay(seq), _evaluation(), path,
                                measures={"iv_cm3": 1.25, "id_mm": 4.0, "cr_percent": 12.5, "sp_mm": 0.3},
                                trial={"run_id": "r1", "method": "test-method", "trial_id": "block-007", "seed": 7})
    assert out == path and path.stat().st_size > 50_000
    return path


def _entities(path: Path) -> dict[str, set[str]]:
    """entity path -> timeline names of its chunks ('static' for static chunks)."""
    from rerun.chunk import RrdReader

    out: dict[str, set[str]] = {}
    for chunk in RrdReader(path).stream():
        tl = set(chunk.timeline_names) or {"static"}
        if chunk.is_static:
            tl |= {"static"}
        out.setdefault(chunk.entity_path.lstrip("/"), set()).update(tl)
    return out


def test_recording_verifies(recording):
    r = subprocess.run([_rerun_bin(), "rrd", "verify", str(recording)], capture_output=True, text=True, env=_env(), timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr


def test_recording_entities(recording):
    from photohoi_bench.viz.trial_log import ENTITY, FRAME_TIMELINE, TIME_TIMELINE

    ents = _entities(recording)
    timed = {TIME_TIMELINE, FRAME_TIMELINE}
    # scene meshes; the objects the simulator moves are only under world/sim (each mesh once)
    assert "world/scene/table" in ents and "world/scene/camera" in ents
    assert not any(e.startswith("world/scene/objects/") for e in ents)
    # the hand (wrist transform per frame, finger shapes at keyframes), the planned and simulated
    # object poses, on both time lines
    for key in ("hand", "hand_fingers", "planned_object"):
        assert timed <= ents[ENTITY[key]], (key, ents.get(ENTITY[key]))
        assert "static" in ents[ENTITY[key]]  # palm / finger faces / object mesh
    for oid in ("block-1", "block-2"):
        assert timed <= ents[f"{ENTITY['sim_objects']}/{oid}"]
    for s in ("hand_object", "object_support", "hand_other", "object_other"):
        assert timed <= ents[f"{ENTITY['contacts']}/{s}"]
    assert timed <= ents[f"{ENTITY['height']}/simulated"] and timed <= ents[f"{ENTITY['height']}/planned"]
    assert TIME_TIMELINE in ents[ENTITY["phases"]] and TIME_TIMELINE in ents[ENTITY["events"]]
    assert ents[ENTITY["summary"]] == {"static"}


def test_recording_content(recording):
    """Per-frame hand vertices, the summary text and the blueprint are in the file."""
    from rerun.chunk import RrdReader

    from photohoi_bench.viz.trial_log import ENTITY

    reader = RrdReader(recording)
    assert reader.blueprints(), "no blueprint stored in the recording"
    rows = 0
    summary = ""
    events = []
    for chunk in reader.stream():
        ep = chunk.entity_path.lstrip("/")
        batch = chunk.to_record_batch()
        if ep == ENTITY["hand"] and not chunk.is_static and any(c.startswith("Transform3D") for c in batch.schema.names):
            rows += chunk.num_rows
        if ep == ENTITY["summary"]:
            col = next(c for c in batch.schema.names if c.endswith("text"))
            summary = str(batch.column(col).to_pylist()[0][0])
        if ep == ENTITY["events"]:
            col = next(c for c in batch.schema.names if c.endswith(":text"))
            events += [v[0] for v in batch.column(col).to_pylist()]
    assert rows == N  # one wrist transform per sequence frame
    assert "FAILED" in summary and "dropped" in summary and "left the planned path" in summary and "iv_cm3" in summary
    assert any(e.startswith("drop") for e in events)


def test_recording_without_replay(tmp_path):
    """A trial that failed before simulation still gets a recording with the failure reason."""
    from photohoi_bench.viz.trial_log import ENTITY, write_trial_recording

    p = write_trial_recording(_scene(), None, None, None, tmp_path / "early.rrd", failure=("synthesis", "no grasp found"),
                              trial={"trial_id": "block-001"})
    r = subprocess.run([_rerun_bin(), "rrd", "verify", str(p)], capture_output=True, text=True, env=_env(), timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    ents = _entities(p)
    assert ENTITY["summary"] in ents and ENTITY["hand"] not in ents


def test_recording_relpath():
    from photohoi_bench.viz.trial_log import trial_recording_relpath

    assert trial_recording_relpath("photohoi-v1", "mug-003") == "recordings/photohoi-v1/mug-003.rrd"
    with pytest.raises(ValueError):
        trial_recording_relpath("../x", "mug-003")


def _logged(path: Path) -> dict:
    """entity -> {column: [values per row]} (times included) of a recording."""
    from rerun.chunk import RrdReader

    out: dict = {}
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        cols = out.setdefault((chunk.entity_path.lstrip("/"), chunk.is_static), {})
        for name in batch.schema.names:
            cols.setdefault(name, []).extend(batch.column(name).to_pylist())
    return out


def test_hand_transforms_and_keyframes_reproduce_the_mesh(tmp_path):
    """World vertices rebuilt from what the file holds (wrist transform with scale every frame,
    palm once, finger shapes at keyframes, latest-at) equal the skinned mesh of every frame
    within HAND_KEYFRAME_TOL_M wherever the fingers rest, and exactly at every keyframe."""
    from photohoi_bench.core.types import HandSequence
    from photohoi_bench.hand import default_rig, forward, make_params
    from photohoi_bench.viz.trial_log import ENTITY, HAND_KEYFRAME_TOL_M, split_hand, write_trial_recording

    seq = _sequence()
    curl = np.clip((np.arange(N) - 15) / 5.0, 0, 1)[:, None] * np.tile([0.0, 0.0, 0.8], 15)[None]  # closes over 5 frames
    rng = np.random.default_rng(0)
    hand = HandSequence(rng.normal(0, 0.5, (N, 3)), curl, seq.hand.transl, scale=1.1)
    seq = HOISequence(seq.scene_id, seq.method, seq.task, hand, seq.object_trajectory, seq.phases)
    path = write_trial_recording(_scene(), seq, None, None, tmp_path / "hand.rrd")
    data = _logged(path)
    tf = data[(ENTITY["hand"], False)]
    assert len(tf["frame"]) == N
    keys = data[(ENTITY["hand_fingers"], False)]
    key_frames = [f[0] if isinstance(f, list) else f for f in keys["frame"]]
    assert 2 <= len(key_frames) < N
    rig = default_rig()
    palm, fingers = split_hand(rig)
    palm_v = np.array(data[(ENTITY["hand"], True)]["Mesh3D:vertex_positions"][0])
    truth = forward(rig, make_params(hand_pose=hand.hand_pose, global_orient=hand.global_orient, transl=hand.transl,
                                     scale=np.full(N, 1.1))).vertices
    for k in range(N):
        R = np.array(tf["Transform3D:mat3x3"][k]).reshape(3, 3, order="F")
        t = np.array(tf["Transform3D:translation"][k]).reshape(3)
        sc = np.array(tf["Transform3D:scale"][k]).reshape(3)
        j = max(i for i, f in enumerate(key_frames) if f <= k)
        shape = np.array(keys["Mesh3D:vertex_positions"][j])
        world_f = (shape * sc) @ R.T + t
        world_p = (palm_v * sc) @ R.T + t
        err_f = np.abs(world_f - truth[k][fingers.vertices]).max()
        err_p = np.abs(world_p - truth[k][palm.vertices]).max()
        assert err_p < 1e-5, (k, err_p)
        if k in key_frames:
            assert err_f < 1e-5, (k, err_f)
        elif not 15 <= k <= 20:  # fingers at rest: within the keyframe tolerance
            assert err_f <= HAND_KEYFRAME_TOL_M + 1e-6, (k, err_f)


def test_run_recordings_share_their_meshes(tmp_path):
    """Under a run's trials/ folder the meshes and the blueprint go to <run>/assets once; the
    trial file names them, and inspect routes them to the trial's recording id for the viewer."""
    from photohoi_bench.viz.inspect import rerun_executable, with_run_assets
    from photohoi_bench.viz.trial_log import read_assets_pointer, write_trial_recording

    seq = _sequence()
    paths = []
    for i in range(2):
        p = tmp_path / "run" / "trials" / "m" / "block" / f"00{i}.rrd"
        paths.append(write_trial_recording(_scene(), seq, _replay(seq), _evaluation(), p, trial={"run_id": "r", "trial_id": f"t{i}"}))
    assets = sorted((tmp_path / "run" / "assets").iterdir())
    assert assets and any(a.suffix == ".rbl" for a in assets)
    names_after_one = {a.name for a in assets}
    pointer = read_assets_pointer(paths[1])
    assert pointer["recording_id"] == "r-t1" and len(pointer["assets"]) >= 4
    assert {Path(a).name for a in pointer["assets"]} | {"trial.rbl"} == names_after_one  # the second trial wrote nothing new
    stand_alone = write_trial_recording(_scene(), seq, _replay(seq), _evaluation(), tmp_path / "alone.rrd")
    assert paths[0].stat().st_size < stand_alone.stat().st_size
    ents = _entities(paths[0])
    assert "world/scene/table" not in ents and "assets" in ents
    routed = tmp_path / "routed"
    routed.mkdir()
    files = with_run_assets([paths[1]], routed, rerun_executable())
    assert files[0].suffix == ".rbl" and files[-1] == paths[1]
    merged = tmp_path / "merged.rrd"
    r = subprocess.run([_rerun_bin(), "rrd", "merge", *map(str, files[1:]), "-o", str(merged)], capture_output=True, text=True,
                       env=_env(), timeout=60)
    assert r.returncode == 0, r.stderr
    from rerun.chunk import RrdReader

    assert len(RrdReader(merged).recordings()) == 1  # one recording: the viewer shows meshes and motion together
    ents = _entities(merged)
    assert "world/scene/table" in ents and "world/sim/objects/block-1" in ents and "static" in ents["world/hand"]


def test_pose_keyframes_bound_the_shown_pose():
    """An object at rest costs one sample; wherever it is shown (latest-at), it is within the
    tolerance of its true pose at the centre and at the lever points."""
    from photohoi_bench.geometry.rotations import axis_angle_to_matrix
    from photohoi_bench.viz.trial_log import OBJECT_LEVER_M, OBJECT_POSE_TOL_M, pose_keyframes

    T = 300
    s = np.clip((np.arange(T) - 100) / 100.0, 0, 1)  # rests, moves 20 cm while turning 90 degrees, rests
    pos = np.stack([0.2 * s, np.zeros(T), np.full(T, 0.75)], 1)
    rot = axis_angle_to_matrix(np.stack([np.zeros(T), np.zeros(T), 0.5 * np.pi * s], 1))
    keep = pose_keyframes(pos, rot)
    assert keep[0] == 0 and len(keep) < 120  # ~1 per moving sample at most, 1 for each rest
    assert len(pose_keyframes(np.tile(pos[:1], (T, 1)), np.tile(rot[:1], (T, 1, 1)))) == 1
    for k in range(T):
        j = keep[keep <= k].max()
        for axis in range(2):
            err = np.linalg.norm((pos[j] + OBJECT_LEVER_M * rot[j][:, axis]) - (pos[k] + OBJECT_LEVER_M * rot[k][:, axis]))
            assert err <= OBJECT_POSE_TOL_M + 1e-12
        assert np.linalg.norm(pos[j] - pos[k]) <= OBJECT_POSE_TOL_M + 1e-12
