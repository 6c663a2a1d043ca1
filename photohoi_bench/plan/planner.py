"""Scene-constrained object trajectory planning with collision checking and replanning.

:func:`plan_object_trajectory` implements the paper's planning loop:

1. ``T_0 = ObjPose``, ``T_1 = TargetPose`` (Eq. object_initial_target_pose, :mod:`.target`);
2. the candidate: the lifted cubic Bezier with minimum-jerk timing and SLERP
   (Eq. object_trajectory) with lift ``h`` = :data:`LIFT_SCHEDULE_M` [0] (pick up: a straight
   vertical move, ``h = 0``; push: a straight slide along the support, ``h = 0``);
3. swept collision check of the object's hulls against every other object's hulls at every frame
   with sub-frame samples (:meth:`~.collision.PlanningScene.sweep_collisions`);
4. on a collision, replanning with start and target fixed, in this order: raise the lift
   through :data:`LIFT_SCHEDULE_M`; then via points (straight up, across above the tallest
   obstacle + :data:`VIA_CLEARANCE_M`, straight down); then RRT-Connect in position space (3-D for carried objects,
   in the support plane for pushes) with SLERP orientation, shortcut, timed by minimum jerk over
   arc length; repeated with new seeds for :attr:`PlanConfig.rrt_restarts` restarts (or until the
   optional wall-clock cap :attr:`PlanConfig.time_budget_s`);
5. no collision-free candidate within the budget: :class:`PlanningError` with reason ``no_path``
   and the collision that stopped each attempt.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from photohoi_bench.core.errors import PlanningError
from photohoi_bench.core.types import DEFAULT_FPS, Camera, ObjectTrajectory, TaskSpec
from photohoi_bench.plan.collision import Body, Collision, PlanningScene
from photohoi_bench.plan.target import TargetPose, target_pose
from photohoi_bench.plan.trajectory import PathCurve, lifted_bezier_controls, num_frames_for_length
from photohoi_bench.geometry.rotations import slerp_matrix

logger = logging.getLogger(__name__)

__all__ = ["PlanConfig", "PlanResult", "Attempt", "plan_object_trajectory", "plan_task", "LIFT_SCHEDULE_M"]

#: lift heights h (m) of the lifted Bezier, first = the paper's candidate, then the raised replans
LIFT_SCHEDULE_M = (0.10, 0.16, 0.24, 0.32)
#: RRT-Connect: extension step (m), height of the workspace above the support (m)
RRT_STEP_M = 0.04
RRT_MAX_HEIGHT_M = 0.45
#: RRT-Connect: workspace margin around the table top (m)
RRT_TABLE_MARGIN_M = 0.0
#: via-point replan: clearance above the tallest obstacle (m)
VIA_CLEARANCE_M = 0.03
#: RRT-Connect: random shortcut tries on a found path
RRT_SHORTCUTS = 40


@dataclass(frozen=True)
class PlanConfig:
    """Planning budget and settings (times in seconds).

    The budget is counted in work (lift candidates, RRT iterations x restarts, shortcuts), so a
    plan is a pure function of its inputs and ``seed``. ``time_budget_s`` is an optional
    wall-clock cap for interactive use: with it, results depend on machine load.
    """

    fps: float = DEFAULT_FPS
    lift_schedule: tuple[float, ...] = LIFT_SCHEDULE_M
    use_rrt: bool = True
    rrt_iterations: int = 600
    rrt_restarts: int = 3
    time_budget_s: float | None = None
    seed: int = 0


@dataclass(frozen=True)
class Attempt:
    """One candidate trajectory: its strategy and the collision that rejected it (None: accepted)."""

    strategy: str
    collision: Collision | None


@dataclass(frozen=True)
class PlanResult:
    """A planned object trajectory and how it was found."""

    task: TaskSpec
    trajectory: ObjectTrajectory
    target: TargetPose
    curve: PathCurve
    attempts: tuple[Attempt, ...]
    planning_time_s: float

    @property
    def replanned(self) -> bool:
        """Whether the paper's first candidate collided and a replanned one was used."""
        return len(self.attempts) > 1

    @property
    def strategy(self) -> str:
        return self.attempts[-1].strategy

    def to_dict(self) -> dict:
        return {
            "task": self.task.to_dict(),
            "target": self.target.to_dict(),
            "replanned": self.replanned,
            "strategy": self.strategy,
            "attempts": [{"strategy": a.strategy, "collision": None if a.collision is None else {"other": a.collision.other, "frame": a.collision.frame}} for a in self.attempts],
            "num_frames": self.trajectory.num_frames,
            "fps": self.trajectory.fps,
            "planning_time_s": self.planning_time_s,
        }


def _curve_bezier(t0, r0, t1, r1, lift: float, up: np.ndarray, fps: float) -> PathCurve:
    controls = lifted_bezier_controls(t0, t1, lift, up)
    probe = PathCurve("bezier", controls, r0, r1, 2, fps)
    return PathCurve("bezier", controls, r0, r1, num_frames_for_length(probe.path_length(), fps), fps)


def _curve_polyline(waypoints: np.ndarray, r0, r1, fps: float) -> PathCurve:
    probe = PathCurve("polyline", waypoints, r0, r1, 2, fps)
    return PathCurve("polyline", waypoints, r0, r1, num_frames_for_length(probe.path_length(), fps), fps)


class _RRTConnect:
    """RRT-Connect (Kuffner & LaValle 2000) over object positions; rotation = SLERP by progress."""

    def __init__(self, pscene: PlanningScene, moving: Body, t0, r0, t1, r1, *, planar: bool, resting_on, rng, deadline: float):
        self.ps, self.moving = pscene, moving
        self.t0, self.t1, self.r0, self.r1 = t0, t1, r0, r1
        self.planar, self.resting_on, self.rng, self.deadline = planar, resting_on, rng, deadline
        up = pscene.up
        self.up = up
        sup = pscene.support
        half = sup.size / 2 - RRT_TABLE_MARGIN_M
        self.lo = np.array([sup.center_xy[0] - half[0], sup.center_xy[1] - half[1]])
        self.hi = np.array([sup.center_xy[0] + half[0], sup.center_xy[1] + half[1]])
        self.h0 = float(np.dot(t0 - pscene.plane_point, up))
        self.obstacles = pscene.others(moving.name)
        self.step = pscene.sweep_step(moving, self.obstacles)
        self.total = float(np.linalg.norm(t1 - t0)) + 1e-9

    def _rotation(self, p: np.ndarray) -> np.ndarray:
        d0, d1 = np.linalg.norm(p - self.t0), np.linalg.norm(p - self.t1)
        return slerp_matrix(self.r0, self.r1, d0 / max(d0 + d1, 1e-9))

    def _free(self, p: np.ndarray) -> bool:
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = self._rotation(p), p
        return not self.ps.pose_collisions(self.moving, pose, resting_on=self.resting_on)

    def segment_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Samples along a -> b every sweep step (skipping stretches shorter than the clearance)."""
        length = float(np.linalg.norm(b - a))
        s = 0.0
        while True:
            p = a + (b - a) * (s / length if length > 0 else 1.0)
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = self._rotation(p), p
            if self.ps.pose_collisions(self.moving, pose, resting_on=self.resting_on):
                if not (np.linalg.norm(p - self.t0) <= 3e-3):
                    return False
            if s >= length:
                return True
            clear = self.ps.clearance_lower_bound(self.moving, pose, self.obstacles)
            s = min(length, s + max(self.step, 0.8 * clear))

    def _sample(self) -> np.ndarray:
        """A random position over the table top (planar: at the start height)."""
        xy = self.rng.uniform(self.lo, self.hi)
        h = self.h0 if self.planar else self.rng.uniform(self.h0, self.h0 + RRT_MAX_HEIGHT_M)
        base = np.array([xy[0], xy[1], 0.0])
        base = base - np.dot(base - self.ps.plane_point, self.up) * self.up  # onto the support plane
        return base + h * self.up

    def _extend(self, tree: list, parents: list, q: np.ndarray) -> tuple[str, int]:
        nodes = np.array(tree)
        k = int(np.argmin(np.linalg.norm(nodes - q, axis=1)))
        near = tree[k]
        d = q - near
        dist = float(np.linalg.norm(d))
        new = q if dist <= RRT_STEP_M else near + d * (RRT_STEP_M / dist)
        if not self.segment_free(near, new):
            return "trapped", -1
        tree.append(new)
        parents.append(k)
        return ("reached" if dist <= RRT_STEP_M else "advanced"), len(tree) - 1

    def _connect(self, tree, parents, q) -> tuple[str, int]:
        while True:
            status, idx = self._extend(tree, parents, q)
            if status != "advanced" or time.perf_counter() > self.deadline:
                return status, idx

    @staticmethod
    def _path(tree, parents, idx) -> list[np.ndarray]:
        out = []
        while idx >= 0:
            out.append(tree[idx])
            idx = parents[idx]
        return out[::-1]

    def solve(self, iterations: int) -> np.ndarray | None:
        ta, pa = [self.t0.copy()], [-1]
        tb, pb = [self.t1.copy()], [-1]
        a_is_start = True
        for _ in range(iterations):
            if time.perf_counter() > self.deadline:
                return None
            q = self._sample()
            status, idx = self._extend(ta, pa, q)
            if status != "trapped":
                status2, idx2 = self._connect(tb, pb, ta[idx])
                if status2 == "reached":
                    path_a = self._path(ta, pa, idx)
                    path_b = self._path(tb, pb, idx2)
                    path = path_a + path_b[::-1][1:]
                    if not a_is_start:
                        path = path[::-1]
                    return self._shortcut(np.array(path))
            ta, pa, tb, pb = tb, pb, ta, pa
            a_is_start = not a_is_start
        return None

    def _shortcut(self, path: np.ndarray) -> np.ndarray:
        pts = list(path)
        for _ in range(RRT_SHORTCUTS):
            if len(pts) <= 2 or time.perf_counter() > self.deadline:
                break
            i, j = sorted(self.rng.choice(len(pts), 2, replace=False))
            if j - i < 2:
                continue
            if self.segment_free(pts[i], pts[j]):
                pts = pts[: i + 1] + pts[j:]
        return np.array(pts)


def plan_object_trajectory(
    pscene: PlanningScene, task: TaskSpec, camera: Camera, config: PlanConfig = PlanConfig(), *, target: TargetPose | None = None
) -> PlanResult:
    """Plan the interaction object's trajectory for ``task`` (see the module docstring).

    Raises:
        PlanningError: from the target search (goal_too_small, target_occupied, off_support,
            unsupported_task) or ``no_path`` when the budget is spent.
    """
    t_start = time.perf_counter()
    deadline = t_start + (config.time_budget_s if config.time_budget_s is not None else float("inf"))
    moving = pscene.bodies[task.interaction_object]
    if target is None:
        target = target_pose(pscene, task, camera)
    up = pscene.up
    t0, r0 = moving.pose[:3, 3].copy(), moving.pose[:3, :3].copy()
    t1, r1 = target.translation, target.rotation_matrix
    resting_on = target.resting_on
    planar = task.action == "push"
    attempts: list[Attempt] = []

    def finish(curve: PathCurve) -> PlanResult:
        attempts.append(Attempt(strategy, None))
        traj = curve.to_trajectory(moving.name)
        dt = time.perf_counter() - t_start
        logger.info("planned %s %s in %.1f ms (%s, %d attempts)", moving.name, task.relation, 1e3 * dt, strategy, len(attempts))
        return PlanResult(task, traj, target, curve, tuple(attempts), dt)

    if planar or task.relation == "lifted":
        schedule: tuple[float, ...] = (0.0,)
    else:
        schedule = config.lift_schedule
    for lift in schedule:
        strategy = "slide" if planar else ("lift straight up" if task.relation == "lifted" else f"lifted bezier h={lift:.2f} m")
        curve = _curve_bezier(t0, r0, t1, r1, lift, up, config.fps)
        hit = pscene.sweep_collisions(moving, curve, resting_on=resting_on)
        if hit is None:
            return finish(curve)
        attempts.append(Attempt(strategy, hit))
        if time.perf_counter() > deadline:
            break
    if not planar and task.relation != "lifted" and time.perf_counter() <= deadline:
        # via points over every obstacle: up, across at a clearing height, down
        tops = [float(pscene.height_above_support(b.mesh.vertices).max()) for b in pscene.others(moving.name)]
        below = float(-(moving.hull_points @ r0.T @ up).min())
        h_via = min(max(tops, default=0.0) + below + VIA_CLEARANCE_M, RRT_MAX_HEIGHT_M)
        h0, h1 = float(np.dot(t0 - pscene.plane_point, up)), float(np.dot(t1 - pscene.plane_point, up))
        if h_via > max(h0, h1):
            strategy = f"via points at {h_via:.2f} m"
            way = np.stack([t0, t0 + (h_via - h0) * up, t1 + (h_via - h1) * up, t1])
            curve = _curve_polyline(way, r0, r1, config.fps)
            hit = pscene.sweep_collisions(moving, curve, resting_on=resting_on)
            if hit is None:
                return finish(curve)
            attempts.append(Attempt(strategy, hit))
    if config.use_rrt:
        rng = np.random.default_rng(config.seed)
        for restart in range(config.rrt_restarts):
            if time.perf_counter() > deadline:
                break
            strategy = f"rrt-connect ({'planar' if planar else '3-D'}) #{restart}"
            rrt = _RRTConnect(pscene, moving, t0, r0, t1, r1, planar=planar, resting_on=resting_on, rng=rng, deadline=deadline)
            path = rrt.solve(config.rrt_iterations)
            if path is None:
                attempts.append(Attempt(strategy, None if time.perf_counter() <= deadline else Collision("budget", -1.0)))
                continue
            curve = _curve_polyline(path, r0, r1, config.fps)
            hit = pscene.sweep_collisions(moving, curve, resting_on=resting_on)
            if hit is None:
                return finish(curve)
            attempts.append(Attempt(strategy, hit))
    summary = "; ".join(f"{a.strategy}: " + ("no path found" if a.collision is None else f"hits {a.collision.other} at frame {a.collision.frame:.2f}") for a in attempts)
    raise PlanningError(
        f"no collision-free trajectory for {moving.name} to {task.relation} {task.goal_object or ''} within "
        + (f"{config.time_budget_s:.1f} s" if config.time_budget_s is not None else f"{config.rrt_restarts} x {config.rrt_iterations} RRT iterations")
        + f" ({len(attempts)} attempts: {summary})",
        reason="no_path",
    )


def plan_task(scene, task: TaskSpec, config: PlanConfig = PlanConfig(), *, cache_dir: str | None = None) -> PlanResult:
    """Convenience: build the planning scene of ``scene`` and plan ``task`` in it."""
    pscene = PlanningScene.from_scene(scene, cache_dir=cache_dir)
    return plan_object_trajectory(pscene, task, scene.camera, config)
