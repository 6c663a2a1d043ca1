"""The naive object path of the reference baselines that plan no object motion (issue #8).

Text2HOI, DiffH2O and Grasp'D generate hand(-object) motion without scene-aware planning (paper
Sec. "Related Work: Hand-object Interaction Synthesis": they "assume that object geometry or
motion-related conditions are provided"; Sec. "Experiments: Real-World Photograph Results": all
methods get the same recovered scene and "must still synthesize an interaction that satisfies the
instructed target relation"). Their re-implementations therefore carry the object along a
documented naive path:

- **goal**: the target pose T_1 of :func:`photohoi_bench.plan.target.target_pose` (pure geometry of
  the recovered scene, the same place PhotoHOI aims for), so that the baselines differ from
  PhotoHOI in how they get there, not where;
- **path**: straight segments, lifted: straight up by ``NAIVE_LIFT_M`` above the higher of start
  and goal, a straight line across, straight down onto the goal (a push slides straight along the
  support, lift 0; "lifted" goes straight up to the planner's held pose);
- **timing**: minimum jerk over the arc length (``plan.trajectory.PathCurve``, the planner's
  speed rule), orientation SLERPed from start to goal, 30 fps;
- **no** swept collision check against the other objects, **no** replanning (no higher lifts,
  via points over obstacles or RRT) and no support-aware adjustment of the path: it may cut
  through other objects. That is the difference from ``plan.plan_object_trajectory``.
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.core.types import DEFAULT_FPS, ObjectTrajectory, Scene, TaskSpec
from photohoi_bench.methods.contract import SynthesisError

__all__ = ["NAIVE_LIFT_M", "naive_object_path"]

#: lift of the naive path (m): the planner's first candidate lift (plan.planner.LIFT_SCHEDULE_M[0])
NAIVE_LIFT_M = 0.10


def naive_object_path(scene: Scene, task: TaskSpec, *, fps: float = DEFAULT_FPS, lift: float = NAIVE_LIFT_M,
                      cache_dir: str | None = None) -> ObjectTrajectory:
    """The naive ObjectTrajectory of ``task.interaction_object`` (module docstring).

    Raises:
        SynthesisError: when the goal pose cannot be computed (the PlanningError's reason given).
    """
    from photohoi_bench.core.errors import PlanningError
    from photohoi_bench.plan.collision import PlanningScene
    from photohoi_bench.plan.target import target_pose
    from photohoi_bench.plan.trajectory import PathCurve, num_frames_for_length

    pscene = PlanningScene.from_scene(scene, cache_dir=cache_dir)
    try:
        target = target_pose(pscene, task, scene.camera)
    except PlanningError as exc:
        raise SynthesisError(f"naive path: no goal pose for {task.interaction_object} ({exc})") from exc
    moving = pscene.bodies[task.interaction_object]
    up = np.asarray(pscene.up, np.float64)
    t0, r0 = moving.pose[:3, 3].copy(), moving.pose[:3, :3].copy()
    t1, r1 = np.asarray(target.translation, np.float64), np.asarray(target.rotation_matrix, np.float64)
    if task.action == "push" or task.relation == "lifted":
        way = np.stack([t0, t1])  # a slide, or straight up to the held pose
    else:
        h0, h1 = float(np.dot(t0, up)), float(np.dot(t1, up))
        top = max(h0, h1) + lift
        way = np.stack([t0, t0 + (top - h0) * up, t1 + (top - h1) * up, t1])
    length = float(np.linalg.norm(np.diff(way, axis=0), axis=1).sum())
    curve = PathCurve("polyline", way, r0, r1, num_frames_for_length(length, fps), fps)
    return curve.to_trajectory(task.interaction_object)
