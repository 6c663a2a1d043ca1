"""rerun recording of a physics replay: the scene, the simulated interaction object and other
objects moving over simulated time (timeline ``sim_time``), the simulated wrist and object paths,
the kinematic (planned) hand mesh of the sequence frame at each sample, and the events as a log."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from photohoi_bench.core.types import HOISequence, ReplayResult, Scene
from photohoi_bench.viz.colors import object_rgba
from photohoi_bench.viz.rerun_log import log_scene, new_recording

logger = logging.getLogger(__name__)

__all__ = ["log_replay", "write_replay_recording"]

TIMELINE = "sim_time"
OBJECT_PATH_RGBA8 = [40, 160, 255, 255]
WRIST_PATH_RGBA8 = [255, 140, 40, 255]
HAND_RGBA8 = [217, 178, 153, 160]
WRIST_RADIUS_M = 0.01


def _rgba8(rgba) -> list[int]:
    return [int(round(255 * c)) for c in rgba]


def _quat_to_matrix(q: np.ndarray) -> np.ndarray:
    from photohoi_bench.geometry import rotations as rot

    return rot.quat_to_matrix(np.asarray(q, dtype=np.float64))


def log_replay(rec, scene: Scene, sequence: HOISequence, result: ReplayResult, prefix: str = "world/sim",
               hand_mesh: bool = True) -> None:
    """Log a :class:`~photohoi_bench.core.types.ReplayResult` into ``rec`` (the scene's static
    meshes of the moving objects should be cleared by the caller; see :func:`write_replay_recording`)."""
    import rerun as rr

    from photohoi_bench.objects import build_object

    def local_mesh(instance_id: str):
        obj = scene.object(instance_id)
        geo = build_object(obj.object_id, obj.params)
        return np.asarray(geo.mesh.vertices) * obj.pose.scale, np.asarray(geo.mesh.faces), _rgba8(object_rgba(obj))

    movers = [(result.object_id, result.object_positions, result.object_quat_wxyz)]
    movers += [(oid, result.other_positions[:, k], result.other_quat_wxyz[:, k]) for k, oid in enumerate(result.other_ids)]
    for oid, _, _ in movers:
        v, f, c = local_mesh(oid)
        rec.log(f"{prefix}/objects/{oid}", rr.Mesh3D(vertex_positions=v, triangle_indices=f, albedo_factor=c), static=True)
    rec.log(f"{prefix}/object_path", rr.LineStrips3D([result.object_positions], colors=[OBJECT_PATH_RGBA8]), static=True)
    rec.log(f"{prefix}/wrist_path", rr.LineStrips3D([result.wrist_positions], colors=[WRIST_PATH_RGBA8]), static=True)
    lines = [f"backend: {result.backend}; diverged: {result.diverged} {result.message}".rstrip()]
    lines += [f"{e.time:7.3f} s  {e.kind}  {e.other}  {e.detail}".rstrip() for e in result.events]
    rec.log(f"{prefix}/events", rr.TextDocument("\n".join(lines)), static=True)

    hand_v, hand_f = None, None
    if hand_mesh:
        from photohoi_bench.hand import default_rig, forward, make_params

        hand = sequence.hand
        frames = np.clip(np.round(result.times * hand.fps).astype(np.int64), 0, sequence.num_frames - 1)
        rig = default_rig(hand.side)
        out = forward(rig, make_params(hand_pose=hand.hand_pose[frames], global_orient=hand.global_orient[frames],
                                       transl=hand.transl[frames], scale=np.full(len(frames), float(hand.scale))))
        hand_v, hand_f = out.vertices, np.asarray(rig.faces)

    event_times = sorted(result.events, key=lambda e: e.time)
    ei = 0
    for i, t in enumerate(result.times):
        rec.set_time(TIMELINE, duration=float(t))
        for oid, pos, quat in movers:
            rec.log(f"{prefix}/objects/{oid}", rr.Transform3D(translation=pos[i], mat3x3=_quat_to_matrix(quat[i])))
        rec.log(f"{prefix}/wrist", rr.Points3D([result.wrist_positions[i]], radii=[WRIST_RADIUS_M], colors=[WRIST_PATH_RGBA8]))
        if hand_v is not None:
            rec.log(f"{prefix}/planned_hand", rr.Mesh3D(vertex_positions=hand_v[i], triangle_indices=hand_f, albedo_factor=HAND_RGBA8))
        while ei < len(event_times) and event_times[ei].time <= t + 1e-9:
            e = event_times[ei]
            rec.log(f"{prefix}/event_log", rr.TextLog(f"{e.kind} {e.other} {e.detail}".strip()))
            ei += 1


def write_replay_recording(scene: Scene, sequence: HOISequence, result: ReplayResult, path: str | os.PathLike) -> Path:
    """An ``.rrd`` with the scene (static support and camera; the simulated objects move) and the replay."""
    import rerun as rr

    rec = new_recording(f"replay-{scene.scene_id}-{result.object_id}", path)
    log_scene(rec, scene)
    for oid in (result.object_id, *result.other_ids):
        rec.log(f"world/scene/objects/{oid}", rr.Clear(recursive=False), static=True)
    log_replay(rec, scene, sequence, result)
    rec.flush()
    logger.info("wrote replay recording %s", path)
    return Path(path)
