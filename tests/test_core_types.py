"""Data-model round trips (dict, JSON, NPZ), validation errors and the registry."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from photohoi_bench.core.errors import RegistryError, SchemaError
from photohoi_bench.core.registry import Registry
from photohoi_bench.core.types import (
    Camera,
    HandSequence,
    HandState,
    HOISequence,
    Instruction,
    ObjectTrajectory,
    Phase,
    RigidPose,
    Scene,
    SceneObject,
    SimilarityTransform,
    SupportSurface,
    TaskSpec,
    TrialConditions,
    TrialResult,
    TrialSpec,
)


def _rot(seed: int) -> np.ndarray:
    return Rotation.random(random_state=seed).as_matrix()


def make_scene() -> Scene:
    objs = (
        SceneObject("banana-1", "banana", SimilarityTransform(_rot(0), np.array([0.1, 0.0, 0.75]), 1.1), color="yellow"),
        SceneObject("plate-1", "plate", SimilarityTransform(np.eye(3), np.array([-0.2, 0.1, 0.75])), params={"diameter": 0.25}),
    )
    task = TaskSpec("place", "banana-1", "on", "plate-1", ("banana-1", "plate-1"))
    cam = Camera.look_at([0, -0.9, 1.3], [0, 0, 0.75])
    return Scene("demo", SupportSurface(), objs, cam, (Instruction("i1", "put the banana on the plate", task),))


def make_sequence(T: int = 12) -> HOISequence:
    rng = np.random.default_rng(0)
    rots = Rotation.random(T, random_state=1).as_matrix()
    hand = HandSequence(rng.normal(size=(T, 3)), rng.normal(size=(T, 45)) * 0.1, rng.normal(size=(T, 3)), 1.05, "right")
    traj = ObjectTrajectory("banana-1", rng.normal(size=(T, 3)), rots)
    phases = (Phase("approach", 0, 4), Phase("grasp", 4, 6), Phase("manipulation", 6, 10), Phase("release", 10, 12))
    task = TaskSpec("place", "banana-1", "on", "plate-1", ("banana-1", "plate-1"))
    return HOISequence("demo", "photohoi-v1", task, hand, traj, phases, {"seed": 3})


def _assert_same(a, b):
    assert json.dumps(a.to_dict(), sort_keys=True) == json.dumps(b.to_dict(), sort_keys=True)


@pytest.mark.parametrize(
    "record",
    [
        RigidPose(_rot(3), np.array([1.0, 2.0, 3.0])),
        SimilarityTransform(_rot(4), np.array([0.0, 1.0, 0.0]), 0.5),
        make_scene(),
        make_sequence(),
        HandState(np.ones(3) * 0.1, np.zeros(45), np.zeros(3), 0.9, "left"),
        TrialSpec("real-photo-v1", "mug/007", "photohoi-v1", "mug", 7, "kitchen-01", "i1", 123, TrialConditions(friction=0.8)),
        TrialResult("mug/007", "photohoi-v1", False, True, {"iv_cm3": 1.5}, "dropped", "object fell at t=2.1 s"),
    ],
    ids=lambda r: type(r).__name__,
)
def test_round_trips(record, tmp_path):
    cls = type(record)
    _assert_same(cls.from_dict(record.to_dict()), record)
    _assert_same(cls.load_json(record.save_json(tmp_path / "r.json")), record)
    _assert_same(cls.load_npz(record.save_npz(tmp_path / "r.npz")), record)
    # JSON must be plain JSON (no numpy objects)
    json.dumps(record.to_dict())


def test_npz_keeps_arrays_exact(tmp_path):
    seq = make_sequence()
    back = HOISequence.load_npz(seq.save_npz(tmp_path / "s.npz"))
    np.testing.assert_array_equal(back.hand.hand_pose, seq.hand.hand_pose)
    np.testing.assert_array_equal(back.object_trajectory.rotation_matrices, seq.object_trajectory.rotation_matrices)


def test_records_are_frozen_and_arrays_read_only():
    pose = RigidPose()
    with pytest.raises(Exception):
        pose.translation = np.ones(3)  # type: ignore[misc]
    with pytest.raises(ValueError):
        pose.translation[0] = 1.0


def test_pose_algebra():
    a = RigidPose(_rot(5), np.array([0.1, -0.2, 0.3]))
    b = RigidPose(_rot(6), np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(a.compose(b).matrix, a.matrix @ b.matrix, atol=1e-12)
    np.testing.assert_allclose(a.compose(a.inverse()).matrix, np.eye(4), atol=1e-12)
    s = SimilarityTransform(_rot(7), np.array([0.0, 0.0, 1.0]), 2.0)
    p = np.random.default_rng(0).normal(size=(5, 3))
    np.testing.assert_allclose(s.apply(p), (s.matrix @ np.c_[p, np.ones(5)].T).T[:, :3])


def test_camera_projects_target_to_centre():
    cam = Camera.look_at([0.3, -0.9, 1.3], [0.0, 0.0, 0.75], width=640, height=480)
    np.testing.assert_allclose(cam.project(np.array([[0.0, 0.0, 0.75]])), [[320, 240]], atol=1e-9)
    # +x world (to the right of a camera looking along +y) projects to the right half
    assert cam.project(np.array([[0.2, 0.0, 0.75]]))[0, 0] > 320


@pytest.mark.parametrize(
    "build, field",
    [
        (lambda: RigidPose(np.diag([1.0, 1.0, -1.0]), np.zeros(3)), "rotation_matrix"),
        (lambda: RigidPose(np.eye(3) * 2, np.zeros(3)), "rotation_matrix"),
        (lambda: RigidPose(np.eye(3), np.array([np.nan, 0, 0])), "translation"),
        (lambda: SimilarityTransform(np.eye(3), np.zeros(3), -1.0), "scale"),
        (lambda: TaskSpec("teleport", "a", "on", "b"), "action"),
        (lambda: TaskSpec("place", "a", "on"), "goal_object"),
        (lambda: TaskSpec("place", "a", "on", "a"), "goal_object"),
        (lambda: HandState(hand_pose=np.zeros(44)), "hand_pose"),
        (lambda: ObjectTrajectory("x", np.zeros((3, 3)), np.tile(np.eye(3), (4, 1, 1))), "rotation_matrices"),
        (lambda: Phase("dance", 0, 3), "name"),
        (lambda: TrialResult("t", "m", False, False), "failure category"),
        (lambda: TrialResult("t", "m", True, True, failure_category="dropped"), "failure category"),
        (lambda: TrialResult("t", "m", False, True, failure_category="exploded"), "failure_category"),
    ],
)
def test_invalid_records_name_the_field(build, field):
    with pytest.raises(SchemaError, match=field):
        build()


def test_scene_rejects_task_naming_unknown_object():
    scene = make_scene()
    bad = TaskSpec("place", "banana-1", "on", "bowl-9", ("banana-1", "bowl-9"))
    with pytest.raises(SchemaError, match="bowl-9"):
        Scene("demo", scene.support, scene.objects, scene.camera, (Instruction("i2", "put it in the bowl", bad),))


def test_sequence_phases_must_tile_frames():
    seq = make_sequence()
    with pytest.raises(SchemaError, match="phases"):
        HOISequence(seq.scene_id, seq.method, seq.task, seq.hand, seq.object_trajectory, (Phase("approach", 0, 5),))


def test_from_dict_errors_name_field_and_version():
    d = make_scene().to_dict()
    d["objects"][0]["pose"]["scale"] = "big"
    with pytest.raises(SchemaError, match=r"objects.*scale"):
        Scene.from_dict(d)
    d = make_scene().to_dict()
    d["schema_version"] = 99
    with pytest.raises(SchemaError, match="schema_version 99"):
        Scene.from_dict(d)
    d = make_scene().to_dict()
    d["colour"] = "red"
    with pytest.raises(SchemaError, match="colour"):
        Scene.from_dict(d)


def test_load_json_names_file(tmp_path):
    bad = tmp_path / "broken.json"
    bad.write_text("{not json")
    with pytest.raises(SchemaError, match="broken.json"):
        Scene.load_json(bad)
    with pytest.raises(SchemaError, match="missing.json"):
        Scene.load_json(tmp_path / "missing.json")


def test_registry_lazy_duplicates_and_suggestions():
    reg: Registry = Registry("method")
    reg.register("photohoi-v1", "photohoi_bench.core.types:TaskSpec", paper="PhotoHOI")

    @reg.register("graspd-ref")
    class GraspDRef:  # noqa: D401 - a stand-in entry for the test
        pass

    assert reg.names() == ["graspd-ref", "photohoi-v1"]
    assert reg.get("photohoi-v1") is TaskSpec  # resolved lazily
    assert reg.get("graspd-ref") is GraspDRef
    assert reg.metadata("photohoi-v1") == {"paper": "PhotoHOI"}
    with pytest.raises(RegistryError, match="duplicate"):
        reg.register("photohoi-v1", object())
    with pytest.raises(RegistryError, match="did you mean 'photohoi-v1'"):
        reg.get("photohoi-v2")
    reg.register("broken", "photohoi_bench.core.types:NoSuchThing")
    with pytest.raises(AttributeError):
        reg.get("broken")
