"""rerun recordings: the only module family that imports rerun.

Computation never logs; these drivers take finished data (scenes, sequences, replay results)
and write ``.rrd`` files that open in the rerun viewer (``rerun FILE.rrd``). Analytics are off and
nothing is served: recordings go to files only.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from photohoi_bench.core.types import Scene
from photohoi_bench.viz.colors import object_rgba
from photohoi_bench.viz.preview import TABLE_RGBA

logger = logging.getLogger(__name__)

APPLICATION_ID = "photohoi-bench"


def _rgba8(rgba) -> list[int]:
    return [int(round(255 * c)) for c in rgba]


def new_recording(recording_id: str, path: str | os.PathLike):
    """A rerun RecordingStream that writes to ``path`` (the file's folder is created)."""
    os.environ.setdefault("RERUN_ANALYTICS", "false")
    import rerun as rr

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
    rec.save(str(path))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    return rec


def log_scene(rec, scene: Scene, prefix: str = "world/scene", skip: Iterable[str] = ()) -> None:
    """Log the table, the objects (world-frame meshes in their colours; not the instances in
    ``skip``, which the caller shows elsewhere) and the photo camera."""
    import rerun as rr

    from photohoi_bench.recover.scene_files import scene_object_mesh

    sup = scene.support
    table = table_mesh(scene)
    rec.log(
        f"{prefix}/{sup.instance_id}",
        rr.Mesh3D(vertex_positions=table.vertices, triangle_indices=table.faces, albedo_factor=_rgba8(TABLE_RGBA)),
        static=True,
    )
    skip = set(skip)
    for obj in scene.objects:
        if obj.instance_id in skip:
            continue
        mesh = scene_object_mesh(obj)
        rec.log(
            f"{prefix}/objects/{obj.instance_id}",
            rr.Mesh3D(
                vertex_positions=mesh.vertices,
                triangle_indices=mesh.faces,
                vertex_normals=mesh.vertex_normals,
                albedo_factor=_rgba8(object_rgba(obj)),
            ),
            static=True,
        )
    log_camera_and_instructions(rec, scene, prefix)


def table_mesh(scene: Scene):
    """The support as a world-frame box (trimesh)."""
    import trimesh

    sup = scene.support
    table = trimesh.creation.box(extents=[sup.size[0], sup.size[1], sup.thickness])
    table.apply_translation([sup.center_xy[0], sup.center_xy[1], sup.top_height - sup.thickness / 2])
    return table


def log_camera_and_instructions(rec, scene: Scene, prefix: str = "world/scene") -> None:
    """The photo camera (pose and pinhole) and the scene's instructions as a text document."""
    import rerun as rr

    cam = scene.camera
    rec.log(f"{prefix}/camera", rr.Transform3D(translation=cam.pose.translation, mat3x3=cam.pose.rotation_matrix), static=True)
    rec.log(
        f"{prefix}/camera",
        rr.Pinhole(image_from_camera=cam.intrinsics, width=cam.width, height=cam.height, camera_xyz=rr.ViewCoordinates.RDF),
        static=True,
    )
    lines = [f"{ins.instruction_id}: {ins.text}  ->  {ins.task.action} {ins.task.interaction_object} {ins.task.relation} {ins.task.goal_object or ''}" for ins in scene.instructions]
    rec.log(f"{prefix}/instructions", rr.TextDocument("\n".join(lines)), static=True)


def write_scene_recording(scene: Scene, path: str | os.PathLike, image: np.ndarray | None = None) -> Path:
    """An ``.rrd`` with the scene (and its rendered preview image on the camera, if given)."""
    import rerun as rr

    rec = new_recording(f"scene-{scene.scene_id}", path)
    log_scene(rec, scene)
    if image is not None:
        rec.log("world/scene/camera/image", rr.Image(image), static=True)
    rec.flush()
    logger.info("wrote rerun recording %s", path)
    return Path(path)
