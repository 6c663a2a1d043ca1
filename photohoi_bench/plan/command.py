"""The logic of ``photohoi-bench plan --scene ID --instruction TEXT [--json] [--out DIR]``.

Parse the instruction against the scene (paper Eq. vlm_parse), refine the scene on its support
(Eq. support_optimization), find the target pose (Eq. object_initial_target_pose) and plan the
object trajectory (Eq. object_trajectory). Writes ``<out>/<scene>-trajectory.npz``
(:meth:`ObjectTrajectory.save_npz`) and, through ``recorder``, ``<out>/<scene>-plan.rrd``
(rerun) and returns a
JSON-ready summary. The CLI owns the terminal; this module only logs.
"""

from __future__ import annotations

import logging
import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from photohoi_bench.core.errors import PlanningError
from photohoi_bench.core.types import Scene

if TYPE_CHECKING:
    from photohoi_bench.plan.planner import PlanResult

logger = logging.getLogger(__name__)

__all__ = ["run_plan_command"]


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")[:48] or "task"


def run_plan_command(
    scene_id: str,
    instruction: str,
    *,
    json_output: bool = False,
    out_dir: str | os.PathLike = "plans",
    recorder: Callable[[Scene, PlanResult, Path], Path] | None = None,
) -> dict:
    """Plan one instruction in a protocol scene; returns the summary (see keys below).

    Keys: ``scene_id``, ``instruction``, ``task`` (TaskSpec dict), ``support`` (max gap before /
    after the support optimisation, m), ``ok``; when planned: ``target`` (translation, rotation,
    relation, ...), ``replanned``, ``strategy``, ``attempts``, ``num_frames``, ``fps``,
    ``planning_time_s``, ``trajectory_path``, ``recording_path``; when planning failed:
    ``failure_reason`` and ``failure_message``. Parse errors propagate (ParseError).

    ``json_output`` is accepted for symmetry with the CLI flag (the summary is the same).
    ``recorder(scene, result, path)`` writes the rerun recording; the CLI passes
    :func:`photohoi_bench.viz.plan_log.write_plan_recording` (plan/ may not import viz/, a later
    stage). None: no recording.
    """
    from photohoi_bench.parse import parse_instruction
    from photohoi_bench.plan.collision import PlanningScene
    from photohoi_bench.plan.planner import plan_object_trajectory
    from photohoi_bench.recover.scene_files import load_scene
    from photohoi_bench.recover.support import optimize_support_contact

    scene = load_scene(scene_id)
    task = parse_instruction(instruction, scene)
    scene, support_report = optimize_support_contact(scene)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"{scene_id}-{_slug(instruction)}"
    summary: dict = {
        "scene_id": scene_id,
        "instruction": instruction,
        "task": task.to_dict(),
        "support": {
            "max_abs_gap_before_m": max(abs(g) for g in support_report.gaps_before.values()),
            "max_abs_gap_after_m": support_report.max_abs_gap_after,
        },
    }
    pscene = PlanningScene.from_scene(scene)
    try:
        result = plan_object_trajectory(pscene, task, scene.camera)
    except PlanningError as exc:
        summary.update(ok=False, failure_reason=exc.reason, failure_message=str(exc))
        logger.warning("planning failed: %s", exc)
        return summary
    traj_path = result.trajectory.save_npz(out / f"{stem}-trajectory.npz")
    summary.update(ok=True, **result.to_dict(), trajectory_path=str(traj_path))
    if recorder is not None:
        summary["recording_path"] = str(recorder(scene, result, out / f"{stem}-plan.rrd"))
    return summary
