"""The recovery contract: photo (+ depth, intrinsics, masks) + task objects -> Scene.

Paper Sec. "Scene Recovery": open-vocabulary segmentation (Eq. object_segmentation) gives the
instance masks, object-wise 3D recovery (Eq. sam3d_recovery) the geometry ``G_i`` and initial
similarity transforms ``T_i^(0)``, and the support-aware optimisation (Eq. support_plane,
Eq. support_optimization, :mod:`photohoi_bench.recover.support`) removes floating and sinking.
A backend implements :meth:`SceneRecovery.recover_initial` (the first two steps); the contract
runs the third.

Backends are registered in :data:`RECOVERY_BACKENDS` (lazy ``"module:attr"`` entries):

- ``rgbd-v1``: the offline RGB-D backend (:mod:`photohoi_bench.recover.rgbd`): needs depth,
  intrinsics and instance masks;
- ``models-v1``: OWLv2 boxes + SAM masks + Depth Anything depth through ``transformers``
  (:mod:`photohoi_bench.recover.models`), then ``rgbd-v1``: a plain RGB photo works;
- ``sam3d``: an adapter of SAM 3D Objects' Python API, where a user has it installed.

Pixel convention: pixel (row i, column j) has its centre at (u, v) = (j + 0.5, i + 0.5), as
:meth:`~photohoi_bench.core.types.Camera.project` and ``Camera.look_at`` (cx = W / 2) use.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import re
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.core.registry import Registry
from photohoi_bench.core.types import RigidPose, Scene

logger = logging.getLogger(__name__)

__all__ = [
    "Photo",
    "PhotoError",
    "RecoveryResult",
    "SceneRecovery",
    "RECOVERY_BACKENDS",
    "DEFAULT_BACKEND",
    "get_backend",
    "MAX_DEPTH_M",
    "DEFAULT_FOV_Y_DEG",
]

#: a depth map whose median valid value exceeds this is taken to be in millimetres (an error)
MAX_DEPTH_M = 10.0
#: vertical field of view assumed for a photo without intrinsics (the protocol scenes' value)
DEFAULT_FOV_Y_DEG = 55.0
#: instance labels become instance ids of this form (the scene-file id pattern)
_ID_RE = re.compile(r"^[a-z0-9][a-z0-9_-]*$")


class PhotoError(SchemaError):
    """A photo input (image, depth, intrinsics, masks) is malformed; the message names the field."""


@dataclass(frozen=True)
class Photo:
    """One photograph and what is known about it.

    rgb: (H, W, 3) uint8. depth: optional (H, W) float metres along the optical axis (z-depth);
    0, negative or NaN marks no measurement. intrinsics: optional (3, 3) K (OpenCV: x right,
    y down, z forward). masks: optional (N, H, W) bool instance masks with ``labels`` (N,)
    (a library id or name, optionally numbered: "mug", "banana-1", "red mug"). camera_pose:
    optional camera-to-world RigidPose (OpenCV axes); without it the backend makes the world
    frame from the support plane. source: where it came from (for error messages).
    """

    rgb: np.ndarray
    depth: np.ndarray | None = None
    intrinsics: np.ndarray | None = None
    masks: np.ndarray | None = None
    labels: tuple[str, ...] = ()
    camera_pose: RigidPose | None = None
    source: str = "<photo>"

    def __post_init__(self) -> None:
        src = self.source
        rgb = self.rgb
        if not isinstance(rgb, np.ndarray):
            raise PhotoError(f"{src}: rgb: expected an (H, W, 3) uint8 image array, got {type(rgb).__name__}")
        if rgb.ndim == 3 and rgb.shape[2] == 4:
            rgb = rgb[..., :3]
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[0] < 8 or rgb.shape[1] < 8:
            raise PhotoError(f"{src}: rgb: expected an (H, W, 3) image, got shape {rgb.shape}")
        if rgb.dtype != np.uint8:
            raise PhotoError(f"{src}: rgb: expected uint8 values 0..255, got {rgb.dtype}")
        object.__setattr__(self, "rgb", np.ascontiguousarray(rgb))
        h, w = rgb.shape[:2]
        if self.depth is not None:
            d = np.asarray(self.depth)
            if d.ndim == 3 and d.shape[2] == 1:
                d = d[..., 0]
            if d.shape != (h, w):
                raise PhotoError(f"{src}: depth: shape {d.shape} does not match the image ({h}, {w})")
            if not np.issubdtype(d.dtype, np.number):
                raise PhotoError(f"{src}: depth: expected numbers (metres), got {d.dtype}")
            d = d.astype(np.float32)
            valid = np.isfinite(d) & (d > 0)
            if not valid.any():
                raise PhotoError(f"{src}: depth: no valid (positive, finite) value")
            med = float(np.median(d[valid]))
            if med > MAX_DEPTH_M:
                raise PhotoError(
                    f"{src}: depth: median {med:.4g} is more than {MAX_DEPTH_M:g} m away; the map looks like millimetres "
                    "(depth must be in metres: divide by 1000)"
                )
            d = np.where(valid, d, 0.0).astype(np.float32)
            object.__setattr__(self, "depth", d)
        if self.intrinsics is not None:
            k = np.asarray(self.intrinsics, dtype=np.float64)
            if k.shape != (3, 3) or not np.all(np.isfinite(k)):
                raise PhotoError(f"{src}: intrinsics: expected a finite (3, 3) matrix K, got shape {k.shape}")
            if k[0, 0] <= 0 or k[1, 1] <= 0 or abs(k[2, 2] - 1) > 1e-9 or np.any(k[2, :2] != 0):
                raise PhotoError(f"{src}: intrinsics: expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0")
            object.__setattr__(self, "intrinsics", k)
        labels = tuple(str(x) for x in self.labels)
        if self.masks is not None:
            m = np.asarray(self.masks)
            if m.ndim == 2:
                m = m[None]
            if m.ndim != 3 or m.shape[1:] != (h, w):
                raise PhotoError(f"{src}: masks: shape {m.shape} does not match the image; expected (N, {h}, {w})")
            m = m.astype(bool)
            if len(labels) != len(m):
                raise PhotoError(f"{src}: labels: {len(labels)} labels for {len(m)} masks")
            empty = [labels[i] for i in range(len(m)) if not m[i].any()]
            if empty:
                raise PhotoError(f"{src}: masks: the mask of {empty} is empty")
            object.__setattr__(self, "masks", m)
        elif labels:
            raise PhotoError(f"{src}: labels: given without masks")
        object.__setattr__(self, "labels", labels)

    @property
    def height(self) -> int:
        return int(self.rgb.shape[0])

    @property
    def width(self) -> int:
        return int(self.rgb.shape[1])

    def intrinsics_or_default(self, fov_y_deg: float = DEFAULT_FOV_Y_DEG) -> np.ndarray:
        """(3, 3) K: the photo's own, else a centred pinhole with ``fov_y_deg`` (square pixels)."""
        if self.intrinsics is not None:
            return self.intrinsics
        f = 0.5 * self.height / np.tan(np.radians(fov_y_deg) / 2)
        return np.array([[f, 0, self.width / 2], [0, f, self.height / 2], [0, 0, 1.0]])

    def replace(self, **changes) -> Photo:
        return dataclasses.replace(self, **changes)

    # -- files ----------------------------------------------------------------------------
    @classmethod
    def load(
        cls,
        image: str | os.PathLike,
        *,
        depth: str | os.PathLike | None = None,
        intrinsics: str | os.PathLike | None = None,
        masks: str | os.PathLike | None = None,
        depth_png_scale: float = 1e-3,
    ) -> Photo:
        """Read a photo from files (see :func:`load_rgb`, :func:`load_depth`, :func:`load_intrinsics`, :func:`load_masks`)."""
        rgb = load_rgb(image)
        k, pose = load_intrinsics(intrinsics) if intrinsics is not None else (None, None)
        d = load_depth(depth, png_scale=depth_png_scale) if depth is not None else None
        m, labels = load_masks(masks) if masks is not None else (None, ())
        src = f"{image}" + (f" + {depth}" if depth else "")
        return cls(rgb=rgb, depth=d, intrinsics=k, masks=m, labels=tuple(labels), camera_pose=pose, source=src)


def load_rgb(path: str | os.PathLike) -> np.ndarray:
    """An image file (PNG, JPEG, ...) -> (H, W, 3) uint8; PhotoError if it is not an image."""
    from PIL import Image, UnidentifiedImageError

    p = Path(path)
    if not p.is_file():
        raise PhotoError(f"{p}: image file not found")
    try:
        with Image.open(p) as img:
            img.load()
            arr = np.asarray(img.convert("RGB"))
    except (UnidentifiedImageError, OSError, SyntaxError) as exc:
        raise PhotoError(f"{p}: not an image PIL can read ({exc})") from None
    return arr


def load_depth(path: str | os.PathLike, *, png_scale: float = 1e-3) -> np.ndarray:
    """A depth file -> (H, W) float32 metres.

    ``.npy`` / ``.npz`` (first array) hold metres; a 16-bit ``.png`` holds integers times
    ``png_scale`` metres (default 1e-3: millimetres, the RealSense / Azure Kinect convention).
    """
    from PIL import Image, UnidentifiedImageError

    p = Path(path)
    if not p.is_file():
        raise PhotoError(f"{p}: depth file not found")
    suffix = p.suffix.lower()
    try:
        if suffix == ".npy":
            return np.load(p, allow_pickle=False)
        if suffix == ".npz":
            with np.load(p, allow_pickle=False) as z:
                return z[z.files[0]]
        with Image.open(p) as img:
            arr = np.asarray(img)
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise PhotoError(f"{p}: cannot read the depth map ({exc})") from None
    if arr.ndim != 2:
        raise PhotoError(f"{p}: a depth PNG must be single-channel (16-bit), got shape {arr.shape}")
    return arr.astype(np.float32) * float(png_scale)


def load_intrinsics(path: str | os.PathLike) -> tuple[np.ndarray, RigidPose | None]:
    """A JSON file -> (K (3, 3), camera-to-world pose or None).

    Keys: ``K`` (3 x 3) or ``fx, fy, cx, cy``; optional ``camera_to_world`` (4 x 4, OpenCV axes).
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise PhotoError(f"{p}: intrinsics file not found") from None
    except json.JSONDecodeError as exc:
        raise PhotoError(f"{p}: not JSON ({exc})") from None
    if not isinstance(data, dict):
        raise PhotoError(f"{p}: expected a JSON object with K or fx, fy, cx, cy")
    if "K" in data:
        k = np.asarray(data["K"], dtype=np.float64)
    elif all(x in data for x in ("fx", "fy", "cx", "cy")):
        k = np.array([[data["fx"], 0, data["cx"]], [0, data["fy"], data["cy"]], [0, 0, 1.0]], dtype=np.float64)
    else:
        raise PhotoError(f"{p}: expected K or fx, fy, cx, cy")
    pose = None
    if data.get("camera_to_world") is not None:
        m = np.asarray(data["camera_to_world"], dtype=np.float64)
        if m.shape != (4, 4):
            raise PhotoError(f"{p}: camera_to_world: expected 4 x 4, got {m.shape}")
        try:
            pose = RigidPose.from_matrix(m)
        except SchemaError as exc:
            raise PhotoError(f"{p}: camera_to_world: {exc}") from None
    return k, pose


def load_masks(path: str | os.PathLike) -> tuple[np.ndarray, list[str]]:
    """Instance masks -> ((N, H, W) bool, N labels).

    ``.npz`` with ``masks`` (N, H, W) and ``labels`` (N,) strings; or a folder of ``LABEL.png``
    files (non-zero = inside), labels from the file names in sorted order.
    """
    from PIL import Image, UnidentifiedImageError

    p = Path(path)
    if p.is_dir():
        files = sorted(p.glob("*.png"))
        if not files:
            raise PhotoError(f"{p}: no LABEL.png mask files in the folder")
        masks, labels = [], []
        for f in files:
            try:
                with Image.open(f) as img:
                    arr = np.asarray(img.convert("L"))
            except (UnidentifiedImageError, OSError) as exc:
                raise PhotoError(f"{f}: not an image ({exc})") from None
            masks.append(arr > 0)
            labels.append(f.stem)
        shapes = {m.shape for m in masks}
        if len(shapes) != 1:
            raise PhotoError(f"{p}: the mask files have different sizes {sorted(shapes)}")
        return np.stack(masks), labels
    if not p.is_file():
        raise PhotoError(f"{p}: masks file or folder not found")
    try:
        with np.load(p, allow_pickle=False) as z:
            if "masks" not in z.files or "labels" not in z.files:
                raise PhotoError(f"{p}: expected arrays 'masks' (N, H, W) and 'labels' (N,), found {z.files}")
            return np.asarray(z["masks"]).astype(bool), [str(x) for x in z["labels"]]
    except (OSError, ValueError) as exc:
        raise PhotoError(f"{p}: cannot read the masks ({exc})") from None


def label_to_instance_ids(labels: Sequence[str]) -> list[tuple[str, str | None]]:
    """Instance labels -> [(instance id, library object id or None)], ids unique and file-safe.

    A label already of the id form ("banana-1") is kept when unique; otherwise the id is the
    recognised library id (or the label's slug) numbered from 1 ("mug-1", "mug-2").
    """
    from photohoi_bench.objects import find_object

    out: list[tuple[str, str | None]] = []
    base_ids = []
    for label in labels:
        text = " ".join(str(label).strip().lower().replace("_", " ").split())
        stem = re.sub(r"[\s-]*\d+$", "", text)
        obj = find_object(stem) or find_object(stem.replace(" ", "_"))
        words = stem.split()
        for k in range(len(words)):  # "red mug" -> "mug", "coffee mug" -> "mug"
            if obj is None:
                obj = find_object(" ".join(words[k:]))
        raw = str(label).strip().lower()
        slug = raw if _ID_RE.match(raw) else (re.sub(r"[^a-z0-9_-]+", "-", text).strip("-_") or "object")
        base_ids.append((slug, obj))
    counts: dict[str, int] = {}
    for slug, _ in base_ids:
        counts[slug] = counts.get(slug, 0) + 1
    # Labels that are already instance ids ("banana-1") keep their id; the others are numbered after.
    keep = [counts[slug] == 1 and bool(_ID_RE.match(slug)) and bool(re.search(r"\d$", slug)) for slug, _ in base_ids]
    used: set[str] = {slug for (slug, _), k in zip(base_ids, keep) if k}
    numbered: dict[str, int] = {}
    for (slug, obj), k in zip(base_ids, keep):
        if k:
            out.append((slug, obj))
            continue
        stem = obj or re.sub(r"[-_]*\d+$", "", slug) or "object"
        n = numbered.get(stem, 0)
        while True:
            n += 1
            iid = f"{stem}-{n}"
            if iid not in used:
                break
        numbered[stem] = n
        used.add(iid)
        out.append((iid, obj))
    return out


# ---------------------------------------------------------------------------------------------
# The contract
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RecoveryResult:
    """What a recovery produced: the refined scene, the scene before the support optimisation,
    its report, and per object how it was recovered (``fits[instance_id]``: method, residual)."""

    scene: Scene
    initial_scene: Scene
    support_report: object | None
    fits: dict[str, dict] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)


class SceneRecovery(ABC):
    """Photo + task objects -> Scene (paper Eq. object_segmentation, Eq. sam3d_recovery, then
    Eq. support_plane / Eq. support_optimization).

    Subclasses implement :meth:`recover_initial`; :meth:`recover` adds the support-aware
    optimisation unless ``refine_support`` is False.
    """

    #: registry id
    name: str = "recovery"
    #: run the support-aware optimisation after the object-wise recovery
    refine_support: bool = True

    @abstractmethod
    def recover_initial(self, photo: Photo, task_objects: Sequence[str] | None = None):
        """Object-wise recovery S^(0) = {(G_i, T_i^(0))}.

        Args:
            photo: the photograph and what is known about it.
            task_objects: O_task (labels or instance ids) to restrict recovery to; None = all.

        Returns:
            (scene, plane, fits): the assembled scene, the fitted
            :class:`~photohoi_bench.recover.support.SupportPlane` (or None to fit it from the
            scene's support) and per-instance fit information.
        """

    def recover_with_report(self, photo: Photo, task_objects: Sequence[str] | None = None) -> RecoveryResult:
        import time

        from photohoi_bench.recover.support import optimize_support_contact

        t0 = time.perf_counter()
        scene, plane, fits = self.recover_initial(photo, task_objects)
        t1 = time.perf_counter()
        report = None
        refined = scene
        if self.refine_support and scene.objects:
            refined, report = optimize_support_contact(scene, plane=plane)
        t2 = time.perf_counter()
        return RecoveryResult(refined, scene, report, dict(fits), {"objects_s": t1 - t0, "support_s": t2 - t1})

    def recover(self, photo: Photo, task_objects: Sequence[str] | None = None) -> Scene:
        """The recovered, support-refined scene."""
        return self.recover_with_report(photo, task_objects).scene


#: backend id -> SceneRecovery subclass (lazy entries; models import transformers only when used)
RECOVERY_BACKENDS: Registry[type[SceneRecovery]] = Registry("recovery backend")
RECOVERY_BACKENDS.register("rgbd-v1", "photohoi_bench.recover.rgbd:RGBDRecovery", needs="rgb, depth, intrinsics, masks")
RECOVERY_BACKENDS.register("models-v1", "photohoi_bench.recover.models:ModelRecovery", needs="rgb (transformers: OWLv2, SAM, Depth Anything)")
RECOVERY_BACKENDS.register("sam3d", "photohoi_bench.recover.models:SAM3DRecovery", needs="rgb + masks (SAM 3D Objects installed)")

DEFAULT_BACKEND = "rgbd-v1"


def get_backend(name: str = DEFAULT_BACKEND, **kwargs) -> SceneRecovery:
    """Instantiate the registered recovery backend ``name`` (did-you-mean error if unknown)."""
    return RECOVERY_BACKENDS.get(name)(**kwargs)
