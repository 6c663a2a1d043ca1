"""Input checks of a replay, run before any physics is built.

Every failure raises :class:`SequenceError` (a :class:`~photohoi_bench.core.errors.SchemaError`)
whose message names the field at fault and what was expected. The records validate shapes on
construction already; these checks do not trust that (arrays can be swapped in after the fact,
or come from ``object.__setattr__``/``from_dict`` bypasses) and add the checks that need the
scene: units by magnitude and agreement of the sequence with its scene. The start orientation is compared up to the
object's rotational symmetry about its vertical axis (:mod:`photohoi_bench.objects.symmetry`).
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.core.types import HAND_SIDES, HOISequence, Scene, TrialConditions
from photohoi_bench.hand.params import NUM_POSE

# Anything farther than this from the world origin is not a tabletop scene in metres: a
# sequence in millimetres puts a hand 0.3 m from the origin at 300.
MAX_ABS_POSITION_M = 10.0
# Hand and object must stay within this distance of the support's top centre (m).
MAX_DISTANCE_FROM_SUPPORT_M = 3.0
# Frame 0 of the object trajectory must match the scene object's pose within these tolerances,
# plus the trial's position jitter and recovery noise (m, rad).
FRAME0_POSITION_TOLERANCE_M = 0.02
FRAME0_ROTATION_TOLERANCE_RAD = np.deg2rad(10.0)
# Hand scale factors outside this range are not a human hand (the rig's own bounds).
HAND_SCALE_RANGE = (0.3, 3.0)
_ORTHO_TOL = 1e-4


class SequenceError(SchemaError):
    """A sequence is malformed, in the wrong units, or does not match its scene."""


def _array(name: str, value, shape: tuple) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise SequenceError(f"{name}: expected a numeric array of shape {shape}, got {type(value).__name__}") from None
    if arr.ndim != len(shape) or any(w is not None and w != g for w, g in zip(shape, arr.shape)):
        want = "(" + ", ".join("T" if w is None else str(w) for w in shape) + ")"
        raise SequenceError(f"{name}: expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise SequenceError(f"{name}: contains NaN or infinite values (first at index {tuple(int(i) for i in bad)})")
    return arr


def check_sequence(sequence: HOISequence) -> None:
    """Shapes, finiteness, joint count, rotation validity, phase tiling and units by magnitude."""
    hand, traj = sequence.hand, sequence.object_trajectory
    hp = np.asarray(hand.hand_pose)
    if hp.ndim == 2 and hp.shape[1] != NUM_POSE:
        hint = " (48 would include the global rotation: pass it as global_orient)" if hp.shape[1] == NUM_POSE + 3 else ""
        raise SequenceError(f"HOISequence.hand.hand_pose: expected {NUM_POSE} values per frame = 15 joints x 3 "
                            f"axis-angle (MANO order), got {hp.shape[1]}{hint}")
    transl = _array("HOISequence.hand.transl", hand.transl, (None, 3))
    n = len(transl)
    if n < 1:
        raise SequenceError("HOISequence.hand: needs at least one frame")
    _array("HOISequence.hand.global_orient", hand.global_orient, (n, 3))
    _array("HOISequence.hand.hand_pose", hand.hand_pose, (n, NUM_POSE))
    pos = _array("HOISequence.object_trajectory.positions", traj.positions, (n, 3))
    rots = _array("HOISequence.object_trajectory.rotation_matrices", traj.rotation_matrices, (n, 3, 3))
    err = np.abs(np.einsum("tji,tjk->tik", rots, rots) - np.eye(3)).max()
    if err > _ORTHO_TOL or np.any(np.linalg.det(rots) < 0):
        raise SequenceError("HOISequence.object_trajectory.rotation_matrices: not rotation matrices "
                            f"(max |R^T R - I| = {err:.2e})")
    if hand.side not in HAND_SIDES:
        raise SequenceError(f"HOISequence.hand.side: {hand.side!r} is not one of {HAND_SIDES}")
    if not (np.isfinite(hand.scale) and HAND_SCALE_RANGE[0] <= hand.scale <= HAND_SCALE_RANGE[1]):
        raise SequenceError(f"HOISequence.hand.scale: expected a hand size factor in {HAND_SCALE_RANGE}, got {hand.scale}")
    for name, fps in (("hand.fps", hand.fps), ("object_trajectory.fps", traj.fps)):
        if not (np.isfinite(fps) and fps > 0):
            raise SequenceError(f"HOISequence.{name}: expected a positive frame rate, got {fps}")
    if abs(hand.fps - traj.fps) > 1e-9:
        raise SequenceError(f"HOISequence: hand fps {hand.fps} and object_trajectory fps {traj.fps} differ")
    for name, arr in (("hand.transl", transl), ("object_trajectory.positions", pos)):
        big = float(np.abs(arr).max())
        if big > MAX_ABS_POSITION_M:
            raise SequenceError(f"HOISequence.{name}: |value| up to {big:.4g}, more than {MAX_ABS_POSITION_M} m "
                                "from the origin; positions must be in metres (millimetres?)")
    prev = 0
    for ph in sequence.phases:
        if ph.start != prev or ph.end <= ph.start:
            raise SequenceError(f"HOISequence.phases: {ph.name} covers [{ph.start}, {ph.end}), expected to start at {prev}")
        prev = ph.end
    if sequence.phases and prev != n:
        raise SequenceError(f"HOISequence.phases: end at frame {prev}, the sequence has {n} frames")


def check_against_scene(scene: Scene, sequence: HOISequence, conditions: TrialConditions) -> None:
    """The sequence belongs to ``scene``: same scene id, its interaction object exists, frame 0 of
    the object trajectory is at that object's pose, and hand and object stay near the support."""
    if sequence.scene_id != scene.scene_id:
        raise SequenceError(f"HOISequence.scene_id: {sequence.scene_id!r} does not match the scene {scene.scene_id!r}")
    oid = sequence.task.interaction_object
    ids = [o.instance_id for o in scene.objects]
    if oid not in ids:
        raise SequenceError(f"HOISequence.task.interaction_object: {oid!r} is not in scene {scene.scene_id!r} "
                            f"(objects: {', '.join(ids)})")
    if sequence.object_trajectory.instance_id != oid:
        raise SequenceError(f"HOISequence.object_trajectory.instance_id: {sequence.object_trajectory.instance_id!r} is not "
                            f"the task's interaction object {oid!r}")
    pose = scene.object(oid).pose
    traj = sequence.object_trajectory
    slack = float(np.linalg.norm(conditions.object_position_jitter) + np.linalg.norm(conditions.recovery_position_noise))
    dp = float(np.linalg.norm(np.asarray(traj.positions[0]) - pose.translation))
    if dp > FRAME0_POSITION_TOLERANCE_M + slack:
        raise SequenceError(
            f"HOISequence.object_trajectory.positions[0]: {np.round(traj.positions[0], 4).tolist()} is {dp * 100:.1f} cm from "
            f"{oid}'s scene position {np.round(pose.translation, 4).tolist()} (tolerance "
            f"{(FRAME0_POSITION_TOLERANCE_M + slack) * 100:.1f} cm): the sequence does not start from this scene")
    rel = pose.rotation_matrix.T @ np.asarray(traj.rotation_matrices[0])
    ang = float(np.arccos(np.clip((np.trace(rel) - 1) / 2, -1.0, 1.0)))
    tol = FRAME0_ROTATION_TOLERANCE_RAD + abs(conditions.object_yaw_jitter)
    if ang > tol:
        # a turn of a symmetric object about its vertical axis is the same start (photo
        # recovery of a box or a can returns any of them): measure against the nearest one
        from photohoi_bench.objects.symmetry import equivalent_yaw_error, object_yaw_symmetry

        obj = scene.object(oid)
        order = object_yaw_symmetry(obj.object_id, obj.params, obj.pose.scale)
        sym = equivalent_yaw_error(rel, order) if order != 1 else ang
        if sym > tol:
            what = ("no rotational symmetry" if order == 1 else "symmetric under any turn about its axis" if order == 0
                    else f"{order}-fold symmetric about its axis")
            raise SequenceError(f"HOISequence.object_trajectory.rotation_matrices[0]: {np.degrees(sym):.1f} deg from {oid}'s "
                                f"scene orientation or any equivalent one ({what}; tolerance "
                                f"{np.degrees(FRAME0_ROTATION_TOLERANCE_RAD):.0f} deg)")
    centre = scene.support.plane_point
    for name, arr in (("hand.transl", sequence.hand.transl), ("object_trajectory.positions", traj.positions)):
        d = float(np.linalg.norm(np.asarray(arr) - centre, axis=1).max())
        if d > MAX_DISTANCE_FROM_SUPPORT_M:
            raise SequenceError(f"HOISequence.{name}: goes {d:.3g} m from the support's centre (at most "
                                f"{MAX_DISTANCE_FROM_SUPPORT_M} m): wrong units or wrong scene frame")


def check_conditions(conditions: TrialConditions) -> None:
    """Physical trial parameters must be positive and finite."""
    for name in ("scale_factor", "mass_factor", "friction"):
        v = getattr(conditions, name)
        if not (np.isfinite(v) and v > 0):
            raise SequenceError(f"TrialConditions.{name}: expected a positive number, got {v}")


def check_replay_inputs(scene: Scene, sequence: HOISequence, conditions: TrialConditions) -> None:
    """All checks of this module, in order."""
    check_sequence(sequence)
    check_conditions(conditions)
    check_against_scene(scene, sequence, conditions)
