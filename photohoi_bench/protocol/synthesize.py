"""One task end to end, outside a protocol run: parse -> support optimisation -> plan ->
synthesis -> physics replay -> measures (what ``photohoi-bench synthesize`` runs).

The scene comes from a protocol scene file, from a single user mesh placed on a table
(:func:`single_object_scene`), or from a photograph (``recover.recover_from_photo``). Unlike a
protocol trial there is no randomisation: the method sees the scene it is given and the judge
replays that same scene.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from photohoi_bench.core.types import (
    Camera, HOISequence, ObjectTrajectory, ReplayResult, Scene, SceneObject, SimilarityTransform, SupportSurface, TaskSpec,
)

logger = logging.getLogger(__name__)

__all__ = ["SynthesisOutcome", "single_object_scene", "synthesize_task"]


@dataclass
class SynthesisOutcome:
    """Everything one synthesis produced: the (refined) scene, the task, the planned trajectory
    (None for methods that plan themselves), the sequence, the replay, the judge's verdict, the
    geometric measures and the timings (s) of each stage."""

    scene: Scene
    task: TaskSpec
    trajectory: ObjectTrajectory | None
    sequence: HOISequence
    replay: ReplayResult
    evaluation: object
    measures: dict
    timings: dict = field(default_factory=dict)

    def summary(self) -> dict:
        v = self.evaluation.to_dict()
        return {
            "scene_id": self.scene.scene_id, "method": self.sequence.method,
            "task": {"action": self.task.action, "interaction_object": self.task.interaction_object,
                     "relation": self.task.relation, "goal_object": self.task.goal_object},
            "tsr": v["tsr"], "scr": v["scr"], "failure_category": v["failure_category"],
            "failure_message": v["failure_message"], "measures": self.measures, "timings": self.timings,
            "frames": int(self.sequence.hand.num_frames),
            "phases": [{"name": p.name, "start": p.start, "end": p.end} for p in self.sequence.phases],
        }


def single_object_scene(mesh_path: str | Path, *, scene_id: str = "user-mesh", name: str | None = None) -> Scene:
    """A table with one user mesh (metres, z up, watertight) standing on it at the centre."""
    from photohoi_bench.objects import object_geometry

    object_id = f"mesh:{Path(mesh_path).resolve()}"
    mesh = object_geometry(object_id, {}).mesh
    table = SupportSurface()
    lo = np.asarray(mesh.bounds[0])
    pose = SimilarityTransform(translation=np.array([0.0, 0.0, table.top_height - lo[2]]))
    label = name or Path(mesh_path).stem
    obj = SceneObject(f"{label}-1", object_id, pose, attributes={"name": label})
    cam = Camera.look_at(np.array([0.0, -0.9, table.top_height + 0.6]), np.array([0.0, 0.0, table.top_height]))
    return Scene(scene_id, table, (obj,), cam, description=f"user mesh {mesh_path} on a table")


def synthesize_task(scene: Scene, instruction: str | TaskSpec, method_name: str = "photohoi-v1", *, seed: int = 0,
                    backend: str = "mujoco") -> SynthesisOutcome:
    """Run one instruction in ``scene`` with a registered method (module docstring)."""
    from photohoi_bench.methods.contract import get_method
    from photohoi_bench.parse import parse_instruction
    from photohoi_bench.plan.planner import PlanConfig, plan_task
    from photohoi_bench.protocol.trial import judge_sequence
    from photohoi_bench.recover.support import optimize_support_contact
    from photohoi_bench.sim import replay as sim_replay

    timings: dict[str, float] = {}
    t = time.perf_counter()
    task = instruction if isinstance(instruction, TaskSpec) else parse_instruction(instruction, scene)
    timings["parse_s"] = time.perf_counter() - t
    t = time.perf_counter()
    refined, _ = optimize_support_contact(scene)
    timings["support_s"] = time.perf_counter() - t
    method = get_method(method_name)
    trajectory = None
    if not getattr(method, "plans_own_trajectory", False):
        t = time.perf_counter()
        trajectory = plan_task(refined, task, PlanConfig(seed=int(seed))).trajectory
        timings["plan_s"] = time.perf_counter() - t
    t = time.perf_counter()
    sequence = method.synthesize(refined, task, trajectory, seed=int(seed))
    timings["synthesis_s"] = time.perf_counter() - t
    t = time.perf_counter()
    replay = sim_replay(refined, sequence, backend=backend)
    timings["replay_s"] = time.perf_counter() - t
    t = time.perf_counter()
    evaluation, measures = judge_sequence(refined, sequence, replay)
    timings["measures_s"] = time.perf_counter() - t
    return SynthesisOutcome(refined, task, trajectory, sequence, replay, evaluation, measures, timings)
