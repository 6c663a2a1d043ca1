"""Write a recovered :class:`~photohoi_bench.core.types.Scene` as a ``photohoi-scene/v1`` file.

The inverse of :func:`~photohoi_bench.recover.scene_files.parse_scene_dict`, so that a scene
recovered from a photo runs through everything that reads ``scenes/*.yaml``. The format stores
what the protocol scenes need; a recovered scene loses (with a logged warning) what it cannot
hold: a tilted support normal (the file has a level table), and a camera that a look-at camera
with square pixels and a centred principal point cannot express (roll about the optical axis,
fx != fy, an off-centre principal point).
"""

from __future__ import annotations

import logging
import os
import re
from pathlib import Path

import numpy as np
import yaml

from photohoi_bench.core.types import Scene
from photohoi_bench.recover.scene_files import SCENE_FORMAT

logger = logging.getLogger(__name__)

__all__ = ["scene_to_file_dict", "write_scene_file"]


def _r(x, nd: int = 5):
    return [round(float(v), nd) for v in np.ravel(x)]


def _camera_dict(scene: Scene) -> dict:
    cam = scene.camera
    eye = cam.pose.translation
    z = cam.pose.rotation_matrix[:, 2]
    # target: where the optical axis meets the table (1 m ahead if it does not)
    n, top = np.asarray(scene.support.normal), scene.support.plane_point
    denom = float(n @ z)
    dist = float(n @ (top - eye)) / denom if abs(denom) > 1e-6 else 1.0
    dist = dist if 0.05 < dist < 20 else 1.0
    out = {"eye": _r(eye), "target": _r(eye + dist * z), "fov_y_deg": round(float(np.degrees(2 * np.arctan(0.5 * cam.height / cam.fy))), 4),
           "width": int(cam.width), "height": int(cam.height)}
    x = cam.pose.rotation_matrix[:, 0]
    if abs(x[2]) > np.sin(np.radians(0.5)) or abs(cam.fx - cam.fy) > 1e-3 * cam.fy or abs(cam.cx - cam.width / 2) > 0.5 or abs(cam.cy - cam.height / 2) > 0.5:
        logger.warning("scene %s: the camera (roll %.1f deg, fx %.1f, fy %.1f, cx %.1f, cy %.1f) is stored as a level look-at camera",
                       scene.scene_id, np.degrees(np.arcsin(np.clip(x[2], -1, 1))), cam.fx, cam.fy, cam.cx, cam.cy)
    return out


def scene_to_file_dict(scene: Scene, *, base_dir: str | os.PathLike | None = None) -> dict:
    """The scene-file dict of ``scene``; user-mesh paths are made relative to ``base_dir`` when inside it."""
    from scipy.spatial.transform import Rotation

    s = scene.support
    tilt = float(np.degrees(np.arccos(np.clip(s.normal[2], -1.0, 1.0))))
    if tilt > 0.5:
        logger.warning("scene %s: support tilted %.2f deg; the file stores a level table", scene.scene_id, tilt)
    objects = []
    for o in scene.objects:
        ref = o.object_id
        if ref.startswith("mesh:") and base_dir is not None:
            p = Path(ref[5:]).resolve()
            try:
                ref = "mesh:" + str(p.relative_to(Path(base_dir).resolve()))
            except ValueError:
                pass
        entry: dict = {"id": o.instance_id, "object": ref, "position": _r(o.pose.translation)}
        rot = o.pose.rotation_matrix
        if abs(rot[2, 2] - 1.0) < 1e-9:
            entry["yaw_deg"] = round(float(np.degrees(np.arctan2(rot[1, 0], rot[0, 0]))), 4)
        else:
            entry["rpy_deg"] = _r(Rotation.from_matrix(rot).as_euler("xyz", degrees=True), 4)
        if abs(o.pose.scale - 1.0) > 1e-9:
            entry["scale"] = round(float(o.pose.scale), 5)
        if o.params:
            entry["params"] = {k: float(v) for k, v in o.params.items()}
        if o.color:
            entry["color"] = o.color
        if o.attributes:
            entry["attributes"] = {k: str(v) for k, v in o.attributes.items()}
        objects.append(entry)
    instructions = []
    for ins in scene.instructions:
        t = ins.task
        task = {"action": t.action, "interaction": t.interaction_object, "relation": t.relation}
        if t.goal_object is not None:
            task["goal"] = t.goal_object
        if t.task_objects:
            task["task_objects"] = list(t.task_objects)
        instructions.append({"id": ins.instruction_id, "text": ins.text, "task": task})
    sid = re.sub(r"[^a-z0-9_-]+", "-", scene.scene_id.lower()).strip("-_") or "photo"
    doc = {
        "format": SCENE_FORMAT,
        "scene_id": sid,
        "description": scene.description,
        "support": {"id": s.instance_id, "center_xy": _r(s.center_xy), "size": _r(s.size), "top_height": round(float(s.top_height), 6),
                    "thickness": round(float(s.thickness), 5)},
        "camera": _camera_dict(scene),
        "objects": objects,
        "instructions": instructions,
    }
    return doc


def write_scene_file(scene: Scene, path: str | os.PathLike) -> Path:
    """Write ``scene`` to ``path`` (``.yaml``; its stem should be the scene id for ``load_scene_file``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = scene_to_file_dict(scene, base_dir=path.parent)
    header = f"# Recovered scene {doc['scene_id']} (format {SCENE_FORMAT}; see scenes/README.md). Written by photohoi_bench.recover.scene_writer.\n"
    path.write_text(header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=140))
    return path
