"""``heuristic-grasp-v1``: the harness's reference method (not a published method).

It exists so that the protocol runs end to end with a method that is simple, deterministic and
physically sensible, and so that its numbers calibrate the harness: what a geometric power grasp
that rides the planner's trajectory scores. It is **not** PhotoHOI and not any peer's method;
never report it as a baseline of the paper.

What it does (the same grasp as the judge's scripted control
:func:`photohoi_bench.sim.controls.scripted_grasp_and_carry`, built from the pure geometry of
:mod:`photohoi_bench.hand.grasping`; it imports neither ``sim/`` nor ``metrics/``):

1. the interaction object's convex hulls (CoACD, the cached decomposition with the settings the
   physics uses) at the pose and scale of the recovered scene, as the method sees it;
2. a side power grasp: approach along the object's thinner horizontal axis from the goal's side,
   palm ``PALM_GAP`` off the near face, fingers closed joint by joint onto the hulls; an object
   thicker than ``MAX_WRAP_DEPTH_M`` (9 cm) along that axis cannot be wrapped: :class:`SynthesisError`;
3. the timeline (phases tile the frames): approach (the open hand slides in over
   ``APPROACH_DISTANCE``), grasp (fingers close, short hold), manipulation (the planner's object
   trajectory; the hand rides rigidly with the object, rotation included, then holds), and,
   unless the task is a pick-up (which ends holding the object), release (fingers open) and
   retreat (back off along the palm normal and up).

The ``seed`` is unused: the method has no randomness.
"""

from __future__ import annotations

import logging

import numpy as np

from photohoi_bench.core.types import HandSequence, HOISequence, ObjectTrajectory, Phase, Scene, TaskSpec
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import default_rig, euler_to_hand_pose
from photohoi_bench.hand.grasping import (
    APPROACH_DISTANCE, approach_axis, close_fingers, hull_planes, min_jerk, place_power_grasp,
)
from photohoi_bench.methods.contract import Method, SynthesisError
from photohoi_bench.methods.motion import canonical_hulls as _canonical_hulls  # the physics' CoACD settings, cached

logger = logging.getLogger(__name__)

__all__ = ["HeuristicGraspMethod"]

METHOD_NAME = "heuristic-grasp-v1"
METHOD_VERSION = "1.0"
HAND_SIDE = "right"

# Timeline (s) and retreat (m).
APPROACH_TIME_S = 0.8
CLOSE_TIME_S = 0.5
GRASP_HOLD_TIME_S = 0.3
PLACE_HOLD_TIME_S = 0.2
RELEASE_TIME_S = 0.4
RETREAT_TIME_S = 0.6
RETREAT_DISTANCE_M = 0.10
RETREAT_LIFT_M = 0.05
#: the thickest object (along the approach axis) the reference wraps: a human power grasp closes
#: round a 9 cm cylinder (the judge's scripted controls stay at hand.grasping.MAX_GRASP_DEPTH)
MAX_WRAP_DEPTH_M = 0.09


def _frames(seconds: float, fps: float) -> int:
    return max(int(round(seconds * fps)), 1)


class HeuristicGraspMethod(Method):
    """Planner trajectory + geometric side power grasp (see the module docstring)."""

    name = METHOD_NAME
    version = METHOD_VERSION
    plans_own_trajectory = False

    def __init__(self, side: str = HAND_SIDE) -> None:
        self.side = side

    def synthesize(self, scene: Scene, task: TaskSpec, trajectory: ObjectTrajectory | None, *, seed: int) -> HOISequence:
        if trajectory is None:
            raise SynthesisError(f"{self.name} needs the planner's object trajectory (got None)")
        if trajectory.instance_id != task.interaction_object:
            raise SynthesisError(f"trajectory of {trajectory.instance_id!r}, task object {task.interaction_object!r}")
        obj = scene.object(task.interaction_object)
        fps = float(trajectory.fps)
        p0, r0 = trajectory.positions[0], trajectory.rotation_matrices[0]
        verts, faces = _canonical_hulls(obj.object_id, tuple(sorted((obj.params or {}).items())))
        scale = float(obj.pose.scale)
        world_hulls = [(v * scale) @ r0.T + p0 for v in verts]
        allv = np.vstack(world_hulls)
        rig = default_rig(self.side)
        a = approach_axis(allv, r0, p0, trajectory.positions[-1])
        try:
            wrist_r, wrist_t = place_power_grasp(rig, allv, a, scene.support.top_height, name=task.interaction_object,
                                               max_depth=MAX_WRAP_DEPTH_M)
        except ValueError as exc:  # SchemaError: too thick to wrap
            raise SynthesisError(str(exc)) from exc
        closed = close_fingers(rig, wrist_r, wrist_t, hull_planes(world_hulls, faces))
        hold = task.action == "pick_up" or task.relation == "lifted"

        n_app = _frames(APPROACH_TIME_S, fps)
        n_close = _frames(CLOSE_TIME_S, fps)
        n_grasp = n_close + _frames(GRASP_HOLD_TIME_S, fps)
        n_traj = trajectory.num_frames
        n_man = n_traj + _frames(PLACE_HOLD_TIME_S, fps)
        n_rel = 0 if hold else _frames(RELEASE_TIME_S, fps)
        n_ret = 0 if hold else _frames(RETREAT_TIME_S, fps)
        total = n_app + n_grasp + n_man + n_rel + n_ret

        # object: still until manipulation, then the plan, then its last pose
        idx = np.clip(np.arange(total) - (n_app + n_grasp), 0, n_traj - 1)
        obj_pos = trajectory.positions[idx]
        obj_rot = trajectory.rotation_matrices[idx]
        # the hand rides rigidly with the object: T_wrist(t) = T_obj(t) T_obj(0)^-1 T_wrist(0)
        rel = obj_rot @ r0.T  # (T, 3, 3)
        wrist_rot = rel @ wrist_r
        wrist = np.einsum("tij,j->ti", rel, wrist_t - p0) + obj_pos
        pre = wrist_t - APPROACH_DISTANCE * a
        s = min_jerk(np.linspace(0.0, 1.0, n_app))
        wrist[:n_app] = pre + np.outer(s, wrist_t - pre)
        rel_end = n_app + n_grasp + n_man + n_rel
        if n_ret:
            back = -RETREAT_DISTANCE_M * (rel[rel_end - 1] @ a) + np.array([0.0, 0.0, RETREAT_LIFT_M])
            s = min_jerk(np.linspace(0.0, 1.0, n_ret))
            wrist[rel_end:] = wrist[rel_end - 1] + np.outer(s, back)

        euler = np.zeros((total, *closed.shape))
        s = min_jerk(np.linspace(0.0, 1.0, n_close))
        euler[n_app:n_app + n_close] = s[:, None, None] * closed[None]
        euler[n_app + n_close:rel_end - n_rel] = closed
        if n_rel:
            s = min_jerk(np.linspace(0.0, 1.0, n_rel))
            euler[rel_end - n_rel:rel_end] = (1 - s)[:, None, None] * closed[None]

        hand = HandSequence(
            global_orient=rot.matrix_to_axis_angle(wrist_rot),
            hand_pose=euler_to_hand_pose(rig, euler),
            transl=wrist,
            scale=1.0,
            side=self.side,
            fps=fps,
        )
        names = ("approach", "grasp", "manipulation", "release", "retreat")
        counts = (n_app, n_grasp, n_man, n_rel, n_ret)
        bounds = np.cumsum((0, *counts))
        phases = tuple(Phase(nm, int(bounds[i]), int(bounds[i + 1])) for i, nm in enumerate(names) if counts[i] > 0)
        return HOISequence(
            scene_id=scene.scene_id,
            method=self.name,
            task=task,
            hand=hand,
            object_trajectory=ObjectTrajectory(task.interaction_object, obj_pos, obj_rot, fps),
            phases=phases,
            metadata={"method_version": self.version, "approach_direction": a.tolist(), "seed": int(seed),
                      "grasp_wrist_position": wrist_t.tolist()},
        )
