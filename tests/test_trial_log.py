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
    # scene meshes
    assert "world/scene/table" in ents and "world/scene/objects/block-2" in ents and "world/scene/camera" in ents
    # the hand mesh per frame, the planned and simulated object poses, on both time lines
    for key in ("hand", "planned_object"):
        assert timed <= ents[ENTITY[key]], (key, ents.get(ENTITY[key]))
        assert "static" in ents[ENTITY[key]]  # faces / object mesh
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
        if ep == ENTITY["hand"] and not chunk.is_static:
            rows += chunk.num_rows
        if ep == ENTITY["summary"]:
            col = next(c for c in batch.schema.names if c.endswith("text"))
            summary = str(batch.column(col).to_pylist()[0][0])
        if ep == ENTITY["events"]:
            col = next(c for c in batch.schema.names if c.endswith(":text"))
            events += [v[0] for v in batch.column(col).to_pylist()]
    assert rows == N  # one hand mesh per sequence frame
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
