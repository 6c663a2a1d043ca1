"""Synthetic photographs of protocol scenes: RGB, depth (metres) and instance masks from the scene camera.

The scene's meshes (:func:`~photohoi_bench.recover.scene_files.scene_object_mesh`, world frame)
and its table box become a static MuJoCo model; MuJoCo's offscreen renderer (EGL when
``MUJOCO_GL=egl``) draws the colour image, the z-depth along the optical axis and a geom
segmentation, from the scene's :class:`~photohoi_bench.core.types.Camera` (OpenCV axes; MuJoCo
cameras look along -z with y up, so the camera's y and z axes are negated). Recovery is measured
against these photos because their ground truth (the scene) is exact.

The mask of an object is its visible part; an object hidden entirely is left out (logged).
Pixels that see nothing (beyond the table) have depth 0 (no measurement).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from photohoi_bench.core.colors import NAMED_COLORS
from photohoi_bench.core.types import Scene
from photohoi_bench.recover.contract import Photo, PhotoError

logger = logging.getLogger(__name__)

__all__ = ["scene_mjcf", "render_scene_photo", "save_photo", "add_depth_noise"]

_ZNEAR_M = 0.01
_ZFAR_M = 20.0
_TABLE_RGBA = (0.62, 0.52, 0.40, 1.0)


def _fmt(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(values))


def _rgba(obj) -> tuple[float, ...]:
    from photohoi_bench.objects import object_default_rgba

    return NAMED_COLORS.get(obj.color, object_default_rgba(obj.object_id))


def scene_mjcf(scene: Scene) -> str:
    """The MJCF of a static scene: the table box, every object's world mesh, the photo camera."""
    from photohoi_bench.recover.scene_files import scene_object_mesh

    cam = scene.camera
    if abs(cam.fx - cam.fy) > 1e-6 * cam.fx or abs(cam.cx - cam.width / 2) > 1e-6 or abs(cam.cy - cam.height / 2) > 1e-6:
        raise PhotoError(f"Scene[{scene.scene_id}].camera: MuJoCo renders square pixels with a centred principal point (fx = fy, cx = W/2, cy = H/2)")
    fovy = np.degrees(2 * np.arctan(0.5 * cam.height / cam.fy))
    r = cam.pose.rotation_matrix
    assets, geoms = [], []
    for i, o in enumerate(scene.objects):
        mesh = scene_object_mesh(o)
        assets.append(f'<mesh name="m{i}" vertex="{_fmt(mesh.vertices)}" face="{" ".join(map(str, np.ravel(mesh.faces)))}" inertia="shell"/>')
        geoms.append(f'<geom name="obj{i}" type="mesh" mesh="m{i}" rgba="{_fmt(_rgba(o))}"/>')
    s = scene.support
    half = [s.size[0] / 2, s.size[1] / 2, s.thickness / 2]
    centre = s.plane_point - s.thickness / 2 * np.asarray(s.normal)
    from photohoi_bench.recover.support import _rotation_from_z

    rs = _rotation_from_z(np.asarray(s.normal, dtype=float))
    table = f'<geom name="table" type="box" size="{_fmt(half)}" pos="{_fmt(centre)}" xyaxes="{_fmt(rs[:, 0])} {_fmt(rs[:, 1])}" rgba="{_fmt(_TABLE_RGBA)}"/>'
    camera = f'<camera name="photo" pos="{_fmt(cam.pose.translation)}" xyaxes="{_fmt(r[:, 0])} {_fmt(-r[:, 1])}" fovy="{fovy:.9g}"/>'
    return f"""<mujoco model="photo-{scene.scene_id}">
  <compiler angle="radian"/>
  <statistic extent="1" center="0 0 0"/>
  <visual>
    <global offwidth="{cam.width}" offheight="{cam.height}"/>
    <map znear="{_ZNEAR_M}" zfar="{_ZFAR_M}"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.05 0.05 0.05"/>
  </visual>
  <asset>
    {chr(10).join(assets)}
  </asset>
  <worldbody>
    <light name="key" directional="true" pos="0.5 -0.5 3" dir="-0.2 0.3 -1" diffuse="0.5 0.5 0.5" castshadow="false"/>
    {table}
    {chr(10).join(geoms)}
    {camera}
  </worldbody>
</mujoco>"""


def render_scene_photo(scene: Scene, *, min_mask_px: int = 20) -> Photo:
    """Render ``scene`` from its camera: a :class:`Photo` with rgb, depth, intrinsics, masks
    labelled by instance id, and the camera pose (ground truth)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    model = mujoco.MjModel.from_xml_string(scene_mjcf(scene))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = scene.camera
    renderer = mujoco.Renderer(model, height=cam.height, width=cam.width)
    try:
        renderer.update_scene(data, camera="photo")
        rgb = renderer.render().copy()
        renderer.enable_depth_rendering()
        renderer.update_scene(data, camera="photo")
        depth = renderer.render().astype(np.float32).copy()
        renderer.disable_depth_rendering()
        renderer.enable_segmentation_rendering()
        renderer.update_scene(data, camera="photo")
        seg = renderer.render().copy()
        renderer.disable_segmentation_rendering()
    finally:
        renderer.close()
    depth[depth >= 0.99 * _ZFAR_M] = 0.0
    geom_ids = seg[..., 0]
    is_geom = seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
    depth[~is_geom] = 0.0
    masks, labels = [], []
    for i, o in enumerate(scene.objects):
        gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"obj{i}")
        m = is_geom & (geom_ids == gid)
        if m.sum() < min_mask_px:
            logger.info("synthetic photo of %s: %s is hidden (%d px), left out", scene.scene_id, o.instance_id, int(m.sum()))
            continue
        masks.append(m)
        labels.append(o.instance_id)
    return Photo(
        rgb=rgb,
        depth=depth,
        intrinsics=cam.intrinsics,
        masks=np.stack(masks) if masks else None,
        labels=tuple(labels),
        camera_pose=cam.pose,
        source=f"synthetic:{scene.scene_id}",
    )


def add_depth_noise(photo: Photo, sigma_m: float, seed: int = 0) -> Photo:
    """The photo with zero-mean Gaussian depth noise of ``sigma_m`` metres per pixel (seeded)."""
    if sigma_m <= 0 or photo.depth is None:
        return photo
    rng = np.random.default_rng(seed)
    d = photo.depth
    noisy = np.where(d > 0, d + rng.normal(0.0, sigma_m, d.shape), 0.0).astype(np.float32)
    return photo.replace(depth=np.maximum(noisy, 0.0))


def save_photo(photo: Photo, out_dir: str | os.PathLike) -> dict[str, str]:
    """Write rgb.png, depth.npy (metres), masks.npz (+ masks/LABEL.png), intrinsics.json; returns the paths."""
    import json

    from PIL import Image

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"rgb": str(out / "rgb.png")}
    Image.fromarray(photo.rgb).save(paths["rgb"])
    if photo.depth is not None:
        paths["depth"] = str(out / "depth.npy")
        np.save(paths["depth"], photo.depth)
    if photo.masks is not None:
        paths["masks"] = str(out / "masks.npz")
        np.savez_compressed(paths["masks"], masks=photo.masks, labels=np.array(photo.labels))
        mdir = out / "masks"
        mdir.mkdir(exist_ok=True)
        for m, label in zip(photo.masks, photo.labels):
            Image.fromarray((m * 255).astype(np.uint8)).save(mdir / f"{label}.png")
        paths["mask_pngs"] = str(mdir)
    k = photo.intrinsics_or_default()
    doc = {"K": k.tolist(), "fx": k[0, 0], "fy": k[1, 1], "cx": k[0, 2], "cy": k[1, 2], "width": photo.width, "height": photo.height,
           "camera_to_world": photo.camera_pose.matrix.tolist() if photo.camera_pose is not None else None,
           "convention": "OpenCV (x right, y down, z forward); pixel (row i, col j) centre at (j + 0.5, i + 0.5); depth = z in metres"}
    paths["intrinsics"] = str(out / "intrinsics.json")
    Path(paths["intrinsics"]).write_text(json.dumps(doc, indent=2) + "\n")
    return paths
