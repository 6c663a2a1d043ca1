"""Still previews of scenes, rendered with MuJoCo (headless: ``MUJOCO_GL=egl``).

The preview shows what the scene's camera sees, so a scene author can check the layout and the
camera-frame relations ("left of the plate" = to the left in this image).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from photohoi_bench.core.types import Camera, Scene
from photohoi_bench.viz.colors import object_rgba

logger = logging.getLogger(__name__)

TABLE_RGBA = (0.62, 0.47, 0.33, 1.0)
FLOOR_RGBA = (0.35, 0.36, 0.38, 1.0)


def _fmt(values) -> str:
    return " ".join(f"{v:.6g}" for v in np.asarray(values).ravel())


def mujoco_camera_xyaxes(camera: Camera) -> np.ndarray:
    """(6,) MuJoCo ``xyaxes`` of an OpenCV camera: MuJoCo cameras look along -z with y up."""
    r = camera.pose.rotation_matrix
    return np.concatenate([r[:, 0], -r[:, 1]])


def scene_preview_mjcf(scene: Scene) -> str:
    """A visual-only MJCF of the scene (table, objects, the photo camera, lights)."""
    from photohoi_bench.recover.scene_files import scene_object_mesh

    assets, geoms = [], []
    for obj in scene.objects:
        mesh = scene_object_mesh(obj)
        name = f"mesh_{obj.instance_id}"
        assets.append(f'<mesh name="{name}" vertex="{_fmt(mesh.vertices)}" face="{_fmt(mesh.faces.astype(int))}"/>')
        geoms.append(f'<geom name="{obj.instance_id}" type="mesh" mesh="{name}" rgba="{_fmt(object_rgba(obj))}" contype="0" conaffinity="0"/>')
    sup = scene.support
    half = np.array([sup.size[0] / 2, sup.size[1] / 2, sup.thickness / 2])
    centre = np.array([sup.center_xy[0], sup.center_xy[1], sup.top_height - sup.thickness / 2])
    cam = scene.camera
    fovy = np.degrees(2 * np.arctan(0.5 * cam.height / cam.fy))
    return f"""<mujoco model="preview-{scene.scene_id}">
  <visual><global offwidth="{cam.width}" offheight="{cam.height}"/><quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.4 0.4 0.4"/></visual>
  <asset>{''.join(assets)}</asset>
  <worldbody>
    <light pos="0.5 -0.5 2.6" dir="-0.2 0.2 -1" diffuse="0.6 0.6 0.6" castshadow="true"/>
    <geom name="floor" type="plane" size="4 4 0.1" rgba="{_fmt(FLOOR_RGBA)}" contype="0" conaffinity="0"/>
    <geom name="{sup.instance_id}" type="box" pos="{_fmt(centre)}" size="{_fmt(half)}" rgba="{_fmt(TABLE_RGBA)}" contype="0" conaffinity="0"/>
    {''.join(geoms)}
    <camera name="photo" pos="{_fmt(cam.pose.translation)}" xyaxes="{_fmt(mujoco_camera_xyaxes(cam))}" fovy="{fovy:.6g}"/>
  </worldbody>
</mujoco>"""


def render_scene_preview(scene: Scene) -> np.ndarray:
    """(H, W, 3) uint8 image of the scene from its camera."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    model = mujoco.MjModel.from_xml_string(scene_preview_mjcf(scene))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    renderer = mujoco.Renderer(model, scene.camera.height, scene.camera.width)
    try:
        renderer.update_scene(data, camera="photo")
        return renderer.render().copy()
    finally:
        renderer.close()


def write_scene_preview(scene: Scene, path: str | os.PathLike) -> Path:
    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(render_scene_preview(scene)).save(path)
    logger.info("wrote preview %s", path)
    return path
