"""The shared frame of the four reference re-implementations: object path, grasp, timeline.

Every reference method differs from the others only in :meth:`ReferenceMethod.grasp` (the
terminal grasp, world frame, at the object's first trajectory pose) and in where its object path
comes from (``plans_own_trajectory``: the naive path of :mod:`.naive_path`, else the planner's).
The timeline is :func:`photohoi_bench.methods.motion.compose_sequence` with
``check_collisions=False``: none of the four published methods plans a scene-aware approach of
the hand (paper Sec. "Related Work": they generate hand(-object) motion from the object and the
text; PhotoHOI's approach replanning is its own, Sec. "Hand Motion Synthesis"), so the first
candidate approach is kept as it is.
"""

from __future__ import annotations

import abc
import logging
import time

import numpy as np

from photohoi_bench.core.types import HOISequence, ObjectTrajectory, Scene, TaskSpec
from photohoi_bench.hand import default_rig
from photohoi_bench.methods.contract import Method, SynthesisError

logger = logging.getLogger(__name__)

__all__ = ["ReferenceMethod"]

HAND_SIDE = "right"


class ReferenceMethod(Method):
    """Base of the reference re-implementations (module docstring)."""

    name = ""
    version = "1.0"
    plans_own_trajectory = True

    def __init__(self) -> None:
        self.rig = default_rig(HAND_SIDE)

    @abc.abstractmethod
    def grasp(self, scene: Scene, task: TaskSpec, r0: np.ndarray, p0: np.ndarray, rng: np.random.Generator, seed: int):
        """(Grasp, info dict) for the interaction object at rotation r0 (3, 3), position p0 (3,)."""

    def object_path(self, scene: Scene, task: TaskSpec, trajectory: ObjectTrajectory | None) -> ObjectTrajectory:
        if self.plans_own_trajectory:
            from baselines.reference.naive_path import naive_object_path

            return naive_object_path(scene, task)
        if trajectory is None:
            raise SynthesisError(f"{self.name} needs the planner's object trajectory (got None)")
        return trajectory

    def synthesize(self, scene: Scene, task: TaskSpec, trajectory: ObjectTrajectory | None, *, seed: int) -> HOISequence:
        from photohoi_bench.methods.motion import compose_sequence

        t0 = time.perf_counter()
        traj = self.object_path(scene, task, trajectory)
        if traj.instance_id != task.interaction_object:
            raise SynthesisError(f"trajectory of {traj.instance_id!r}, task object {task.interaction_object!r}")
        rng = np.random.default_rng(int(seed))
        grasp, info = self.grasp(scene, task, traj.rotation_matrices[0], traj.positions[0], rng, int(seed))
        if not (np.all(np.isfinite(grasp.euler)) and np.all(np.isfinite(grasp.wrist_position))):
            raise SynthesisError(f"{self.name}: non-finite grasp")
        meta = {"method_version": self.version, "seed": int(seed), "reference_reimplementation": True,
                "object_path": "naive" if self.plans_own_trajectory else "planner", **info}
        seq = compose_sequence(scene, task, traj, grasp, rig=self.rig, method=self.name, side=HAND_SIDE,
                               metadata=meta, check_collisions=False)
        logger.debug("%s: synthesised in %.2f s", self.name, time.perf_counter() - t0)
        return seq
