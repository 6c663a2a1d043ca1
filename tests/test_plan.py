"""Target poses, trajectories, swept collision checks and replanning (paper Eq.
object_initial_target_pose, Eq. object_trajectory)."""

from __future__ import annotations


import numpy as np
import pytest
import trimesh

from photohoi_bench.core.errors import PlanningError
from photohoi_bench.core.types import TaskSpec
from photohoi_bench.plan.collision import PlanningScene
from photohoi_bench.plan.planner import PlanConfig, plan_object_trajectory
from photohoi_bench.plan.target import relation_holds, target_pose
from photohoi_bench.plan.trajectory import PathCurve, cubic_bezier, lifted_bezier_controls, min_jerk
from photohoi_bench.recover.scene_files import load_scene

UP = np.array([0.0, 0.0, 1.0])
TASKS = [  # (scene, instruction) covering every relation, push and pick up
    ("kitchen-01", "i1"), ("kitchen-01", "i2"), ("kitchen-01", "i3"), ("kitchen-02", "i1"), ("kitchen-02", "i2"),
    ("kitchen-03", "i1"), ("kitchen-03", "i3"), ("bin-20", "i3"), ("cutlery-14", "i3"), ("dish-17", "i3"), ("bin-21", "i1"),
]


@pytest.fixture(scope="module")
def scenes():
    out = {}
    for sid in {s for s, _ in TASKS}:
        sc = load_scene(sid)
        out[sid] = (sc, PlanningScene.from_scene(sc))
    return out


def _pose(r, t):
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = r, t
    return m


def _box(centre, extents):
    b = trimesh.creation.box(extents=extents)
    b.apply_translation(centre)
    return b


# -- trajectory maths ---------------------------------------------------------------------------
def test_min_jerk_and_bezier_boundaries():
    u = np.linspace(0, 1, 101)
    a = min_jerk(u)
    assert a[0] == 0 and a[-1] == 1 and np.all(np.diff(a) >= 0)
    c = lifted_bezier_controls([0, 0, 0.75], [0.3, 0.1, 0.76], 0.1, UP)
    p = cubic_bezier(np.array([0.0, 1.0]), c)
    assert np.allclose(p[0], [0, 0, 0.75]) and np.allclose(p[1], [0.3, 0.1, 0.76])


def _curve():
    r1 = trimesh.transformations.rotation_matrix(1.2, [0, 0, 1])[:3, :3]
    return PathCurve("bezier", lifted_bezier_controls([0, 0, 0.75], [0.3, 0.1, 0.76], 0.1, UP), np.eye(3), r1, 46)


def test_trajectory_endpoints_rest_and_slerp():
    curve = _curve()
    traj = curve.to_trajectory("x")
    assert np.array_equal(traj.positions[0], [0, 0, 0.75]) and np.array_equal(traj.positions[-1], [0.3, 0.1, 0.76])
    assert np.array_equal(traj.rotation_matrices[0], np.eye(3)) and np.array_equal(traj.rotation_matrices[-1], curve.r1)
    h = 1e-3
    for s in (0.0, curve.num_frames - 1.0):
        p = curve.positions_at(np.array([s - 2 * h, s - h, s]) if s > 0 else np.array([0, h, 2 * h]))
        vel = np.linalg.norm(p[1] - p[0]) / h * curve.fps
        acc = np.linalg.norm(p[2] - 2 * p[1] + p[0]) / h**2 * curve.fps**2
        assert vel < 1e-4 and acc < 1e-1, (s, vel, acc)
    rot = traj.rotation_matrices
    assert np.allclose(np.einsum("nji,njk->nik", rot, rot), np.eye(3), atol=1e-9)
    rel = np.einsum("nji,njk->nik", rot[:-1], rot[1:])
    step = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert step.max() < 0.1  # continuous


# -- target poses ----------------------------------------------------------------------------------
@pytest.mark.parametrize("scene_id,instruction_id", TASKS)
def test_target_pose_satisfies_relation(scenes, scene_id, instruction_id):
    scene, ps = scenes[scene_id]
    task = scene.instruction(instruction_id).task
    target = target_pose(ps, task, scene.camera)
    moving = ps.bodies[task.interaction_object]
    pose = target.matrix
    assert relation_holds(ps, moving, pose, task, scene.camera)
    assert not ps.pose_collisions(moving, pose, resting_on=target.resting_on, first_only=False)
    pts = moving.world_hull_points(pose)
    assert scene.support.contains_xy(pts[:, :2].min(0)) and scene.support.contains_xy(pts[:, :2].max(0))
    low = float(pts[:, 2].min() - scene.support.top_height)
    if task.relation == "lifted":
        assert low > 0.1
    elif target.resting_on is None:
        assert abs(low) < 1e-3  # resting on the table
    if moving.keep_upright:
        assert target.rotation_matrix[:, 2] @ UP > 0.999
    if target.orientation_rule == "keep start rotation":
        assert np.allclose(target.rotation_matrix, moving.pose[:3, :3])


def _dense_free(ps, moving, curve, resting_on, per_frame=8):
    s = np.linspace(0, curve.num_frames - 1, (curve.num_frames - 1) * per_frame + 1)
    for si, p, r in zip(s, curve.positions_at(s), curve.rotations_at(s)):
        if np.linalg.norm(p - curve.controls[0]) <= 3e-3:
            continue
        hits = ps.pose_collisions(moving, _pose(r, p), resting_on=resting_on)
        if hits:
            return si, hits
    return None


@pytest.mark.parametrize("scene_id,instruction_id", TASKS)
def test_planned_trajectory_is_collision_free(scenes, scene_id, instruction_id):
    scene, ps = scenes[scene_id]
    task = scene.instruction(instruction_id).task
    result = plan_object_trajectory(ps, task, scene.camera)
    traj = result.trajectory
    moving = ps.bodies[task.interaction_object]
    assert np.array_equal(traj.positions[0], moving.pose[:3, 3]) and np.allclose(traj.positions[-1], result.target.translation)
    assert _dense_free(ps, moving, result.curve, result.target.resting_on) is None
    if task.action == "push":
        assert np.allclose(traj.positions[:, 2], traj.positions[0, 2])  # slides on the support


def test_planning_is_deterministic(scenes):
    scene, ps = scenes["bin-21"]
    task = scene.instruction("i3").task if any(i.instruction_id == "i3" for i in scene.instructions) else scene.instructions[0].task
    a = plan_object_trajectory(ps, task, scene.camera, PlanConfig(seed=4))
    b = plan_object_trajectory(ps, task, scene.camera, PlanConfig(seed=4))
    assert np.array_equal(a.trajectory.positions, b.trajectory.positions)


# -- swept checks, replanning, failures ------------------------------------------------------------
def test_thin_wall_does_not_slip_between_frames():
    scene = load_scene("kitchen-01")
    ps = PlanningScene.from_scene(scene)
    moving = ps.bodies["apple-1"]
    start = moving.pose[:3, 3] + np.array([0.0, 0.0, 0.05])
    # 5 mm wall across a fast straight move (>= 10 cm per frame)
    wall_x = start[0] + 0.25
    ps.add_obstacle("wall", [_box([wall_x, start[1], start[2] + 0.04], [0.005, 0.4, 0.3])])
    curve = PathCurve("polyline", np.stack([start, start + [0.5, 0, 0]]), moving.pose[:3, :3], moving.pose[:3, :3], 4)
    frames = [ps.pose_collisions(moving, _pose(r, p)) for p, r in zip(*curve.frames())]
    assert not any(frames), "the test needs a wall that every frame misses"
    hit = ps.sweep_collisions(moving, curve, skip_start=False)
    assert hit is not None and hit.other == "wall" and 0 < hit.frame < 3


def test_run_plan_command_writes_trajectory_and_recording(tmp_path):
    from photohoi_bench.core.types import ObjectTrajectory
    from photohoi_bench.plan.command import run_plan_command

    from photohoi_bench.viz.plan_log import write_plan_recording

    out = run_plan_command("kitchen-01", "I am hungry, put the banana on the plate", json_output=True, out_dir=tmp_path, recorder=write_plan_recording)
    assert out["ok"] and out["task"]["goal_object"] == "plate-1" and out["replanned"] is False
    traj = ObjectTrajectory.load_npz(out["trajectory_path"])
    assert traj.instance_id == "banana-1" and np.allclose(traj.positions[-1], out["target"]["translation"])
    assert (tmp_path / out["recording_path"].split("/")[-1]).stat().st_size > 0
    failed = run_plan_command("tray-19", "Push the tray in front of the bin", out_dir=tmp_path)
    assert not failed["ok"] and failed["failure_reason"] == "off_support"


def test_blocked_straight_path_triggers_replanning():
    scene = load_scene("kitchen-01")
    ps = PlanningScene.from_scene(scene)
    task = scene.instruction("i1").task  # banana on the plate
    target = target_pose(ps, task, scene.camera)
    mid = (ps.bodies["banana-1"].pose[:3, 3] + target.translation) / 2
    ps.add_obstacle("pillar", [_box([mid[0], mid[1], 0.75 + 0.12], [0.03, 0.03, 0.24])])
    result = plan_object_trajectory(ps, task, scene.camera, target=target)
    assert result.replanned and result.attempts[0].collision is not None and result.attempts[0].collision.other == "pillar"
    assert result.attempts[-1].collision is None
    assert _dense_free(ps, ps.bodies["banana-1"], result.curve, target.resting_on) is None
    assert np.allclose(result.trajectory.positions[-1], target.translation)


def test_enclosed_goal_fails_with_no_path_within_budget():
    scene = load_scene("kitchen-01")
    ps = PlanningScene.from_scene(scene)
    task = scene.instruction("i1").task
    c = ps.bodies["plate-1"].pose[:3, 3]
    half, h, w = 0.17, 0.2, 0.01
    walls = [
        _box([c[0] + half, c[1], 0.75 + h / 2], [w, 2 * half + w, h]), _box([c[0] - half, c[1], 0.75 + h / 2], [w, 2 * half + w, h]),
        _box([c[0], c[1] + half, 0.75 + h / 2], [2 * half + w, w, h]), _box([c[0], c[1] - half, 0.75 + h / 2], [2 * half + w, w, h]),
        _box([c[0], c[1], 0.75 + h + w / 2], [2 * half + w, 2 * half + w, w]),
    ]
    for i, wall in enumerate(walls):
        ps.add_obstacle(f"cage-{i}", [wall])
    with pytest.raises(PlanningError) as err:
        plan_object_trajectory(ps, task, scene.camera, PlanConfig(rrt_iterations=200, rrt_restarts=1))
    assert err.value.reason == "no_path" and "cage" in str(err.value)
    assert "1 x 200 RRT iterations" in str(err.value)


def test_goal_too_small_and_target_occupied():
    scene = load_scene("bin-21")
    ps = PlanningScene.from_scene(scene)
    with pytest.raises(PlanningError) as err:
        target_pose(ps, TaskSpec("place", "bin-1", "on", "cup-1", ("bin-1", "cup-1")), scene.camera)
    assert err.value.reason == "goal_too_small"
    with pytest.raises(PlanningError) as err:
        target_pose(ps, TaskSpec("place", "bin-1", "in", "cup-1", ("bin-1", "cup-1")), scene.camera)
    assert err.value.reason == "goal_too_small"
    scene = load_scene("kitchen-01")
    ps = PlanningScene.from_scene(scene)
    c = ps.bodies["plate-1"].pose[:3, 3]
    ps.add_obstacle("lid", [_box([c[0], c[1], 0.75 + 0.03], [0.3, 0.3, 0.02])])
    with pytest.raises(PlanningError) as err:
        target_pose(ps, scene.instruction("i1").task, scene.camera)
    assert err.value.reason == "target_occupied"
