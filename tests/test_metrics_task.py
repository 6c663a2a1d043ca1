"""TSR / SCR success conditions on synthetic replays (no physics)."""

from __future__ import annotations

import dataclasses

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
from photohoi_bench.metrics.task import (
    SceneGeometry,
    convex_hull_only,
    evaluate_task,
    kinematic_collisions,
)

TOP = 0.75
FPS = 30.0
N = 90  # approach 0-20, grasp 20-30, manipulation 30-70, release 70-80, retreat 80-90
SETTLE = 30
PHASES = (Phase("approach", 0, 20), Phase("grasp", 20, 30), Phase("manipulation", 30, 70),
          Phase("release", 70, 80), Phase("retreat", 80, 90))
# camera in front of the table (-y) looking at it: image right = +x, "behind" = +y
CAMERA = Camera.look_at([0.0, -0.9, 1.35], [0.0, 0.0, TOP])


def _obj(iid, oid, xy):
    return SceneObject(iid, oid, SimilarityTransform(np.eye(3), np.array([xy[0], xy[1], TOP])))


def _scene(*extra):
    objects = (_obj("block-1", "block", (0.0, 0.0)), _obj("block-2", "block", (0.25, 0.0)),
               _obj("block-3", "block", (0.12, 0.0)), *extra)
    return Scene("synthetic", SupportSurface(top_height=TOP), objects, CAMERA)


@pytest.fixture(scope="module")
def scene():
    return _scene()


@pytest.fixture(scope="module")
def geo(scene):
    return SceneGeometry(scene, hull_fn=convex_hull_only)  # blocks are convex: exact hulls


def _path(start, end, lift=0.12):
    """(N, 3) planned object positions: rest, lifted arc during manipulation, rest at ``end``."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    pos = np.tile(start, (N, 1))
    s = np.clip((np.arange(N) - 30) / 39.0, 0, 1)
    pos[:] = start + (end - start) * s[:, None]
    pos[:, 2] += lift * np.sin(np.pi * s)
    return pos


def _sequence(task, positions):
    hand = HandSequence(np.zeros((N, 3)), np.zeros((N, 45)), np.tile([0.0, 0.0, 1.6], (N, 1)))  # far above
    traj = ObjectTrajectory(task.interaction_object, positions, np.tile(np.eye(3), (N, 1, 1)), FPS)
    return HOISequence("synthetic", "test", task, hand, traj, PHASES)


def _replay(scene, seq, sim_positions=None, *, contacts=None, other_shift=None, events=(), diverged=False):
    """A replay whose object follows ``sim_positions`` (default: the plan), then rests."""
    plan = seq.object_trajectory.positions
    pos = plan if sim_positions is None else sim_positions
    pos = np.vstack([pos, np.tile(pos[-1], (SETTLE, 1))])
    n = len(pos)
    times = np.arange(n) / FPS
    others = [o for o in scene.objects if o.instance_id != seq.task.interaction_object]
    other_pos = np.tile(np.array([o.pose.translation for o in others])[None], (n, 1, 1))
    if other_shift is not None:
        k, delta = other_shift
        other_pos[60:, k] += delta
    hand_contacts = np.zeros(n, dtype=np.int64)
    hand_contacts[25:75] = 4
    if contacts is not None:
        hand_contacts = contacts
    support = np.where((np.arange(n) < 30) | (np.arange(n) >= 75), 2, 0).astype(np.int64)
    quat = np.tile([1.0, 0, 0, 0], (n, 1))
    return ReplayResult(
        backend="synthetic", object_id=seq.task.interaction_object, record_dt=1 / FPS, times=times,
        object_positions=pos, object_quat_wxyz=quat, wrist_positions=np.zeros((n, 3)), wrist_quat_wxyz=quat,
        finger_qpos=np.zeros((n, 20)), hand_object_contacts=hand_contacts, hand_object_force=hand_contacts * 1.0,
        object_support_contacts=support, other_ids=tuple(o.instance_id for o in others), other_positions=other_pos,
        other_quat_wxyz=np.tile([1.0, 0, 0, 0], (n, len(others), 1)), hand_other_contacts=np.zeros((n, len(others)), dtype=np.int64),
        object_other_contacts=np.zeros((n, len(others)), dtype=np.int64), events=tuple(events),
        sequence_end_time=(N - 1) / FPS, diverged=diverged,
    )


def _place(relation, goal, end):
    task = TaskSpec("place", "block-1", relation, goal, ("block-1", goal))
    return _sequence(task, _path([0.0, 0.0, TOP], end))


ON_BLOCK2 = [0.25, 0.0, TOP + 0.04]


def test_place_on_goal_succeeds(scene, geo):
    seq = _place("on", "block-2", ON_BLOCK2)
    ev = evaluate_task(scene, seq, _replay(scene, seq), geometry=geo)
    assert ev.tsr and ev.scr, ev.reasons
    assert ev.failure_category is None and not ev.failed


def test_ends_beside_goal_is_relation_not_met(scene, geo):
    seq = _place("on", "block-2", [0.25, 0.12, TOP])  # carried well, put down beside the goal
    ev = evaluate_task(scene, seq, _replay(scene, seq), geometry=geo)
    assert not ev.tsr and ev.scr and ev.failure_category == "relation_not_met"
    assert "footprint" in ev.condition("relation").reason


def test_drop_during_manipulation(scene, geo):
    seq = _place("on", "block-2", ON_BLOCK2)
    sim = seq.object_trajectory.positions.copy()
    sim[45:] = [sim[45, 0], sim[45, 1], TOP]  # falls to the table halfway
    ev = evaluate_task(scene, seq, _replay(scene, seq, sim), geometry=geo)
    assert not ev.tsr and ev.failure_category == "dropped"
    assert "planned path" in ev.condition("carried").reason
    # a drop event alone also fails the carry
    ev = evaluate_task(scene, seq, _replay(scene, seq, events=(SimEvent("drop", 1.8),)), geometry=geo)
    assert not ev.tsr and ev.failure_category == "dropped"


def test_object_never_moves_is_not_grasped(scene, geo):
    seq = _place("on", "block-2", ON_BLOCK2)
    ev = evaluate_task(scene, seq, _replay(scene, seq, np.tile([0.0, 0.0, TOP], (N, 1)), contacts=np.zeros(N + SETTLE, dtype=np.int64)), geometry=geo)
    assert not ev.tsr and ev.failure_category == "not_grasped"


def test_displaced_other_object_fails_scr(scene, geo):
    seq = _place("on", "block-2", ON_BLOCK2)
    ev = evaluate_task(scene, seq, _replay(scene, seq, other_shift=(1, [0.02, 0.0, 0.0])), geometry=geo)
    assert ev.tsr and not ev.scr
    assert ev.failure_category in ("scene_disturbed", "collision")
    assert "block-3" in ev.condition("scene_undisturbed").reason


def test_not_released_and_diverged(scene, geo):
    seq = _place("on", "block-2", ON_BLOCK2)
    held = np.full(N + SETTLE, 3, dtype=np.int64)
    ev = evaluate_task(scene, seq, _replay(scene, seq, contacts=held), geometry=geo)
    assert not ev.tsr and ev.failure_category == "relation_not_met" and not ev.condition("released").passed
    ev = evaluate_task(scene, seq, _replay(scene, seq, diverged=True), geometry=geo)
    assert not ev.tsr and not ev.scr and ev.failure_category == "diverged"


def test_kinematic_path_through_another_object(scene, geo):
    seq = _place("on", "block-2", ON_BLOCK2)
    straight = _sequence(seq.task, _path([0.0, 0.0, TOP], [0.25, 0.0, TOP + 0.04], lift=0.0))
    hits = kinematic_collisions(scene, straight, geo)
    assert hits and {h[2] for h in hits} == {"block-3"} and hits[0][1] == "object"
    ev = evaluate_task(scene, straight, _replay(scene, straight), geometry=geo)
    assert not ev.scr and ev.failure_category == "collision"
    assert "block-3" in ev.condition("kinematic_collision_free").reason
    assert not kinematic_collisions(scene, seq, geo)  # the lifted path clears it


@pytest.mark.parametrize(
    "relation, end, opposite",
    [
        ("left_of", [0.25 - 0.10, 0.15, TOP], [0.25 + 0.10, 0.15, TOP]),
        ("right_of", [0.25 + 0.10, 0.15, TOP], [0.25 - 0.10, 0.15, TOP]),
        ("in_front_of", [0.25, -0.10, TOP], [0.25, 0.10, TOP]),
        ("behind", [0.25, 0.10, TOP], [0.25, -0.10, TOP]),
    ],
)
def test_camera_frame_relations(relation, end, opposite):
    # goal block-4 at (0.25, 0.15) for left/right (off the other blocks' row), block-2 otherwise
    goal = "block-4" if relation in ("left_of", "right_of") else "block-2"
    scene = _scene(_obj("block-4", "block", (0.25, 0.15)))
    geo = SceneGeometry(scene, hull_fn=convex_hull_only)
    if goal == "block-2":
        end = [end[0], end[1], TOP]
    task = TaskSpec("place", "block-1", relation, goal, ("block-1", goal))
    ok = _sequence(task, _path([0.0, 0.0, TOP], end, lift=0.2))
    assert evaluate_task(scene, ok, _replay(scene, ok), geometry=geo).condition("relation").passed
    bad = _sequence(task, _path([0.0, 0.0, TOP], opposite, lift=0.2))
    ev = evaluate_task(scene, bad, _replay(scene, bad), geometry=geo)
    assert not ev.tsr and ev.failure_category == "relation_not_met"


def test_next_to(scene, geo):
    task = TaskSpec("place", "block-1", "next_to", "block-2", ("block-1", "block-2"))
    near = _sequence(task, _path([0.0, 0.0, TOP], [0.25, 0.08, TOP]))
    assert evaluate_task(scene, near, _replay(scene, near), geometry=geo).tsr
    far = _sequence(task, _path([0.0, 0.0, TOP], [0.25, 0.25, TOP]))
    assert evaluate_task(scene, far, _replay(scene, far), geometry=geo).failure_category == "relation_not_met"


def test_pick_up_held_and_dropped(scene, geo):
    task = TaskSpec("pick_up", "block-1", "lifted", None, ("block-1",))
    pos = np.tile([0.0, 0.0, TOP], (N, 1))
    pos[30:, 2] += 0.15 * np.clip((np.arange(N - 30)) / 20.0, 0, 1)
    seq = _sequence(task, pos)
    held = np.zeros(N + SETTLE, dtype=np.int64)
    held[25:] = 4
    replay = _replay(scene, seq, contacts=held)
    ev = evaluate_task(scene, seq, replay, geometry=geo)
    assert ev.tsr, ev.reasons
    dropped = pos.copy()
    dropped[50:, 2] = TOP
    lost = held.copy()
    lost[50:] = 0
    ev = evaluate_task(scene, seq, _replay(scene, seq, dropped, contacts=lost), geometry=geo)
    assert not ev.tsr and ev.failure_category == "dropped"


def test_push_slides_on_the_support(scene, geo):
    task = TaskSpec("push", "block-1", "in_front_of", "block-2", ("block-1", "block-2"))
    seq = _sequence(task, _path([0.0, 0.0, TOP], [0.25, -0.10, TOP], lift=0.0))
    ev = evaluate_task(scene, seq, _replay(scene, seq), geometry=geo)
    assert ev.condition("pushed").passed and ev.condition("stays_on_support").passed
    assert ev.condition("relation").passed
    tipped = seq.object_trajectory.positions.copy()
    tipped[40:, 2] += 0.05
    ev = evaluate_task(scene, seq, _replay(scene, seq, tipped), geometry=geo)
    assert not ev.tsr


def test_on_plate_and_in_bin():
    scene = Scene("synthetic2", SupportSurface(top_height=TOP),
                  (_obj("block-1", "block", (0.0, 0.0)), _obj("plate-1", "plate", (0.3, 0.0)), _obj("bin-1", "bin", (-0.3, 0.1))), CAMERA)
    geo = SceneGeometry(scene, hull_fn=convex_hull_only)
    floor = 0.005  # the plate's inner floor is about 5 mm above the table
    for relation, goal, end, beside in (
        ("on", "plate-1", [0.3, 0.0, TOP + floor], [0.3, 0.2, TOP]),
        ("in", "bin-1", [-0.3, 0.1, TOP + 0.0045], [-0.3, 0.3, TOP]),
    ):
        task = TaskSpec("place", "block-1", relation, goal, ("block-1", goal))
        seq = _sequence(task, _path([0.0, 0.0, TOP], end, lift=0.25))
        ev = evaluate_task(scene, seq, _replay(scene, seq), geometry=geo)
        assert ev.condition("relation").passed and ev.tsr, (relation, ev.reasons)
        miss = _sequence(task, _path([0.0, 0.0, TOP], beside, lift=0.25))
        ev = evaluate_task(scene, miss, _replay(scene, miss), geometry=geo)
        assert not ev.condition("relation").passed, relation


def test_evaluation_record(scene, geo):
    seq = _place("on", "block-2", ON_BLOCK2)
    d = evaluate_task(scene, seq, _replay(scene, seq), geometry=geo).to_dict()
    assert d["tsr"] and d["scr"] and d["failure_category"] is None
    assert [c["name"] for c in d["conditions"]][:3] == ["replay_valid", "scene_consistent", "kinematic_collision_free"]
    with pytest.raises(ValueError):
        bad = dataclasses.replace(seq.task, interaction_object="nope", task_objects=("nope", "block-2"))
        evaluate_task(scene, dataclasses.replace(seq, task=bad, object_trajectory=dataclasses.replace(seq.object_trajectory, instance_id="nope")), _replay(scene, seq), geometry=geo)


def test_hand_inside_the_object_fails_scr(scene, geo):
    """hand_penetration_free: the kinematic hand sunk into the carried block (the physics replay
    itself follows the plan) is an SCR failure of category ``penetration``."""
    from photohoi_bench.metrics.task import HAND_OBJECT_MAX_PENETRATION_M, hand_object_penetration

    lift = _sequence(TaskSpec("pick_up", "block-1", "lifted", task_objects=("block-1",)),
                     _path([0.0, 0.0, TOP], [0.0, 0.0, TOP]))
    assert evaluate_task(scene, lift, _replay(scene, lift), geometry=geo).condition("hand_penetration_free").passed
    # the wrist rides at the block's centre (2 cm above its base), the fingers to -x, away from
    # the other blocks: the palm is inside block-1 and nothing else is touched
    hand = dataclasses.replace(lift.hand, transl=lift.object_trajectory.positions + [0.0, 0.0, 0.02],
                               global_orient=np.tile([0.0, 0.0, np.pi], (N, 1)))
    sunk = dataclasses.replace(lift, hand=hand)
    frames, depth = hand_object_penetration(scene, sunk)
    assert frames[0] == 20 and frames[-1] == 69  # every grasp + manipulation frame
    assert depth.min() > HAND_OBJECT_MAX_PENETRATION_M
    ev = evaluate_task(scene, sunk, _replay(scene, sunk), geometry=geo)
    assert not ev.scr and ev.failure_category == "penetration", ev.reasons
    assert ev.condition("kinematic_collision_free").passed
    assert "mm deep inside block-1" in ev.condition("hand_penetration_free").reason


def test_released_in_the_air_is_not_set_down(scene, geo):
    seq = _place("on", "block-2", ON_BLOCK2)
    ev = evaluate_task(scene, seq, _replay(scene, seq, events=(SimEvent("drop", 2.45),)), geometry=geo)
    assert not ev.tsr and ev.failure_category == "dropped"
    assert ev.condition("carried").passed and not ev.condition("set_down").passed


def test_resting_on_the_goal_object_alone_is_supported(scene, geo):
    """judge-v2.2: placement_supported counts the goal object's contacts; a block resting on the
    goal block touches the table nowhere (before, that failed SCR as 'unstable')."""
    seq = _place("on", "block-2", ON_BLOCK2)
    rep = _replay(scene, seq)
    support = rep.object_support_contacts.copy()
    support[75:] = 0  # set down on block-2: no contact with the table
    goal = rep.other_ids.index("block-2")
    on_goal = rep.object_other_contacts.copy()
    on_goal[75:, goal] = 4
    ev = evaluate_task(scene, seq, dataclasses.replace(rep, object_support_contacts=support, object_other_contacts=on_goal),
                       geometry=geo)
    assert ev.condition("placement_supported").passed and ev.tsr and ev.scr, ev.reasons
    # touching another object than the goal does not count as support
    elsewhere = np.zeros_like(on_goal)
    elsewhere[75:, rep.other_ids.index("block-3")] = 4
    ev = evaluate_task(scene, seq, dataclasses.replace(rep, object_support_contacts=support, object_other_contacts=elsewhere),
                       geometry=geo)
    assert not ev.condition("placement_supported").passed and not ev.scr
