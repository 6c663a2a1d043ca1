"""rerun recording of a planned object trajectory: the scene, the target pose, the path and the
moving object frame by frame (timeline ``frame``), plus the replanning attempts as text."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from photohoi_bench.core.types import Scene
from photohoi_bench.viz.colors import object_rgba
from photohoi_bench.viz.rerun_log import log_scene, new_recording

logger = logging.getLogger(__name__)

__all__ = ["log_plan", "write_plan_recording"]

PATH_RGBA8 = [40, 160, 255, 255]
TARGET_RGBA8 = [60, 200, 90, 120]


def _rgba8(rgba) -> list[int]:
    return [int(round(255 * c)) for c in rgba]


def log_plan(rec, scene: Scene, result, prefix: str = "world/plan") -> None:
    """Log a :class:`~photohoi_bench.plan.planner.PlanResult` into the recording ``rec``."""
    import rerun as rr

    from photohoi_bench.objects import build_object

    obj = scene.object(result.task.interaction_object)
    geo = build_object(obj.object_id, obj.params)
    local = np.asarray(geo.mesh.vertices) * obj.pose.scale
    faces = np.asarray(geo.mesh.faces)
    traj = result.trajectory
    rec.log(f"{prefix}/path", rr.LineStrips3D([traj.positions], colors=[PATH_RGBA8]), static=True)
    target = result.target
    rec.log(
        f"{prefix}/target",
        rr.Mesh3D(vertex_positions=local @ target.rotation_matrix.T + target.translation, triangle_indices=faces, albedo_factor=TARGET_RGBA8),
        static=True,
    )
    lines = [f"task: {result.task.action} {result.task.interaction_object} {result.task.relation} {result.task.goal_object or ''}",
             f"target rule: {target.orientation_rule}; replanned: {result.replanned}"]
    lines += [f"attempt {i}: {a.strategy}: " + ("ok" if a.collision is None else f"hits {a.collision.other} at frame {a.collision.frame:.2f}") for i, a in enumerate(result.attempts)]
    rec.log(f"{prefix}/summary", rr.TextDocument("\n".join(lines)), static=True)
    rec.log(f"{prefix}/object", rr.Mesh3D(vertex_positions=local, triangle_indices=faces, albedo_factor=_rgba8(object_rgba(obj))), static=True)
    for t in range(traj.num_frames):
        rec.set_time("frame", sequence=t)
        rec.log(f"{prefix}/object", rr.Transform3D(translation=traj.positions[t], mat3x3=traj.rotation_matrices[t]))


def write_plan_recording(scene: Scene, result, path: str | os.PathLike) -> Path:
    """An ``.rrd`` with the scene (the moving object hidden at its start) and the planned motion."""
    rec = new_recording(f"plan-{scene.scene_id}-{result.task.interaction_object}", path)
    log_scene(rec, scene)
    import rerun as rr

    rec.log(f"world/scene/objects/{result.task.interaction_object}", rr.Clear(recursive=False), static=True)
    log_plan(rec, scene, result)
    rec.flush()
    logger.info("wrote plan recording %s", path)
    return Path(path)
