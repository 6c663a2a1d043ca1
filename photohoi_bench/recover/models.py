"""Model backends: a plain RGB photo -> masks and depth -> ``rgbd-v1``; and SAM 3D Objects.

``models-v1`` (:class:`ModelRecovery`) fills in what a photo lacks with ``transformers`` models
(the paper's Grounded-SAM stage, Eq. object_segmentation, with open substitutes):

- open-vocabulary boxes: OWLv2 (:class:`OwlV2Detector`, default ``google/owlv2-base-patch16-ensemble``),
  queried with O_task (or every library object name);
- instance masks: SAM prompted with those boxes (:class:`SamSegmenter`, ``facebook/sam-vit-base``);
- metric depth: Depth Anything (:class:`DepthAnythingEstimator`,
  ``depth-anything/Depth-Anything-V2-Metric-Indoor-Small-hf``; a relative-depth checkpoint is refused);
- intrinsics: a centred pinhole with a 55 degree vertical field of view when the photo has none.

Then the RGB-D backend recovers the scene. ``sam3d`` (:class:`SAM3DRecovery`) adapts SAM 3D
Objects' Python API (Eq. sam3d_recovery) where a user has it installed: each masked object's
reconstruction, placed in the camera frame by its layout output, is fitted by the library object
(or hulled) in the support frame of ``rgbd-v1``.

Nothing here is imported until used; without ``transformers`` the models fail with an
:class:`~photohoi_bench.core.errors.OptionalDependencyError` naming ``pip install
'photohoi-bench[photo]'``. Each model wrapper takes a loaded model (tests build tiny random ones
from a config) and does its own pre- and post-processing (resize, normalise, box and mask
scaling), documented per class; ``from_pretrained`` loads checkpoint and tokenizer.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from photohoi_bench.core.errors import OptionalDependencyError
from photohoi_bench.recover.contract import Photo, PhotoError, SceneRecovery

logger = logging.getLogger(__name__)

__all__ = ["Detection", "OwlV2Detector", "SamSegmenter", "DepthAnythingEstimator", "ModelRecovery", "SAM3DRecovery", "require_transformers"]

PHOTO_EXTRA_HINT = "pip install 'photohoi-bench[photo]'"
CLIP_MEAN = (0.48145466, 0.4578275, 0.40821073)
CLIP_STD = (0.26862954, 0.26130258, 0.27577711)
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def require_transformers():
    """Import ``transformers`` (and torch), or raise OptionalDependencyError naming the extra."""
    try:
        import transformers
    except ImportError as exc:
        raise OptionalDependencyError(f"the model backends need transformers, which is not installed: {PHOTO_EXTRA_HINT} ({exc})") from None
    return transformers


def _to_tensor(rgb: np.ndarray):
    """(H, W, 3) uint8 -> (1, 3, H, W) float32 in [0, 1]."""
    import torch

    return torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1)[None].float() / 255.0


def _normalise(x, mean, std):
    import torch

    return (x - torch.tensor(mean).view(1, 3, 1, 1)) / torch.tensor(std).view(1, 3, 1, 1)


@dataclass(frozen=True)
class Detection:
    """An open-vocabulary box: ``label`` (the query), ``score`` in [0, 1], ``box_xyxy`` (4,) pixels."""

    label: str
    score: float
    box_xyxy: np.ndarray


def _nms(boxes: np.ndarray, scores: np.ndarray, iou: float) -> list[int]:
    order = list(np.argsort(-scores))
    keep = []
    while order:
        i = order.pop(0)
        keep.append(i)
        rest = []
        for j in order:
            x1, y1 = np.maximum(boxes[i, :2], boxes[j, :2])
            x2, y2 = np.minimum(boxes[i, 2:], boxes[j, 2:])
            inter = max(0.0, x2 - x1) * max(0.0, y2 - y1)
            area = lambda b: max(0.0, b[2] - b[0]) * max(0.0, b[3] - b[1])  # noqa: E731
            if inter / max(area(boxes[i]) + area(boxes[j]) - inter, 1e-9) <= iou:
                rest.append(j)
        order = rest
    return keep


class OwlV2Detector:
    """OWLv2 open-vocabulary detection.

    Pre-processing (as OWLv2's image processor): the image in [0, 1] padded at the bottom/right
    to a square of side S = max(H, W) with grey 0.5, resized to the model's ``image_size``,
    normalised with CLIP's mean/std. ``pred_boxes`` (centre x, centre y, w, h relative to the
    padded square) are scaled by S. Each patch votes for its best query; boxes above
    ``threshold`` go through per-label NMS.

    Args:
        model: an ``Owlv2ForObjectDetection``.
        tokenizer: ``f(list[str]) -> {"input_ids", "attention_mask"}`` tensors (the checkpoint's
            CLIP tokenizer with ``padding="max_length"``).
    """

    def __init__(self, model, tokenizer: Callable, *, threshold: float = 0.1, nms_iou: float = 0.5, max_detections: int = 30) -> None:
        self.model = model.eval()
        self.tokenizer = tokenizer
        self.threshold, self.nms_iou, self.max_detections = threshold, nms_iou, max_detections

    @classmethod
    def from_pretrained(cls, name: str = "google/owlv2-base-patch16-ensemble", **kwargs) -> OwlV2Detector:
        tf = require_transformers()
        processor = tf.AutoProcessor.from_pretrained(name)
        tok = processor.tokenizer

        def tokenize(texts):
            return tok(texts, padding="max_length", truncation=True, max_length=16, return_tensors="pt")

        return cls(tf.Owlv2ForObjectDetection.from_pretrained(name), tokenize, **kwargs)

    def preprocess(self, rgb: np.ndarray):
        import torch
        import torch.nn.functional as F

        x = _to_tensor(rgb)
        h, w = x.shape[-2:]
        side = max(h, w)
        padded = torch.full((1, 3, side, side), 0.5)
        padded[..., :h, :w] = x
        size = int(self.model.config.vision_config.image_size)
        return _normalise(F.interpolate(padded, size=(size, size), mode="bilinear", align_corners=False), CLIP_MEAN, CLIP_STD), side

    def detect(self, rgb: np.ndarray, queries: Sequence[str]) -> list[Detection]:
        """Boxes of ``queries`` in ``rgb`` (H, W, 3) uint8, best first."""
        import torch

        if not queries:
            raise PhotoError("detect: no text queries")
        pixels, side = self.preprocess(rgb)
        tokens = self.tokenizer(list(queries))
        with torch.no_grad():
            out = self.model(input_ids=tokens["input_ids"], attention_mask=tokens["attention_mask"], pixel_values=pixels)
        probs = torch.sigmoid(out.logits[0])  # (P, Q)
        score, which = probs.max(dim=-1)
        cxcywh = out.pred_boxes[0].numpy() * side
        boxes = np.stack([cxcywh[:, 0] - cxcywh[:, 2] / 2, cxcywh[:, 1] - cxcywh[:, 3] / 2, cxcywh[:, 0] + cxcywh[:, 2] / 2, cxcywh[:, 1] + cxcywh[:, 3] / 2], 1)
        h, w = rgb.shape[:2]
        boxes = np.clip(boxes, 0, [w, h, w, h])
        score, which = score.numpy(), which.numpy()
        dets = []
        for q in range(len(queries)):
            idx = np.flatnonzero((which == q) & (score >= self.threshold))
            for k in _nms(boxes[idx], score[idx], self.nms_iou) if len(idx) else []:
                i = idx[k]
                if boxes[i, 2] - boxes[i, 0] >= 2 and boxes[i, 3] - boxes[i, 1] >= 2:
                    dets.append(Detection(str(queries[q]), float(score[i]), boxes[i].astype(np.float64)))
        dets.sort(key=lambda d: -d.score)
        return dets[: self.max_detections]


class SamSegmenter:
    """SAM masks from box prompts.

    Pre-processing (as SAM's image processor): the longest side resized to the model's
    ``image_size`` (1024), ImageNet normalisation, zero padding at the bottom/right to a square;
    boxes scaled by the same factor. The low-resolution mask logits are upsampled to the padded
    square, cropped to the resized image, resized to (H, W) and thresholded at ``mask_threshold``.
    """

    def __init__(self, model, *, mask_threshold: float = 0.0) -> None:
        self.model = model.eval()
        self.mask_threshold = mask_threshold

    @classmethod
    def from_pretrained(cls, name: str = "facebook/sam-vit-base", **kwargs) -> SamSegmenter:
        tf = require_transformers()
        return cls(tf.SamModel.from_pretrained(name), **kwargs)

    def segment(self, rgb: np.ndarray, boxes_xyxy: np.ndarray) -> np.ndarray:
        """(N, 4) pixel boxes -> (N, H, W) bool masks."""
        import torch
        import torch.nn.functional as F

        boxes = np.asarray(boxes_xyxy, dtype=np.float32).reshape(-1, 4)
        h, w = rgb.shape[:2]
        if not len(boxes):
            return np.zeros((0, h, w), dtype=bool)
        size = int(self.model.config.vision_config.image_size)
        f = size / max(h, w)
        nh, nw = max(1, round(h * f)), max(1, round(w * f))
        x = _normalise(F.interpolate(_to_tensor(rgb), size=(nh, nw), mode="bilinear", align_corners=False), IMAGENET_MEAN, IMAGENET_STD)
        pixels = torch.zeros((1, 3, size, size))
        pixels[..., :nh, :nw] = x
        with torch.no_grad():
            out = self.model(pixel_values=pixels, input_boxes=torch.from_numpy(boxes * f)[None], multimask_output=False)
        logits = out.pred_masks[0, :, 0]  # (N, m, m)
        up = F.interpolate(logits[:, None], size=(size, size), mode="bilinear", align_corners=False)[:, :, :nh, :nw]
        full = F.interpolate(up, size=(h, w), mode="bilinear", align_corners=False)[:, 0]
        return (full > self.mask_threshold).numpy()


class DepthAnythingEstimator:
    """Metric monocular depth with Depth Anything.

    Pre-processing (as its DPT image processor): resized, aspect kept, so that the shorter side is
    about ``input_size`` and both sides are multiples of the patch size (14); ImageNet
    normalisation. ``predicted_depth`` is resized to (H, W); it is metres for a metric checkpoint
    (``depth_estimation_type == "metric"``); a relative (disparity) checkpoint is refused.
    """

    def __init__(self, model, *, input_size: int = 518) -> None:
        kind = getattr(model.config, "depth_estimation_type", "relative")
        if kind != "metric":
            raise PhotoError(f"depth model: depth_estimation_type {kind!r} gives relative depth; use a metric checkpoint (e.g. *-Metric-Indoor-*)")
        self.model = model.eval()
        self.input_size = input_size

    @classmethod
    def from_pretrained(cls, name: str = "depth-anything/Depth-Anything-V2-Metric-Indoor-Small-hf", **kwargs) -> DepthAnythingEstimator:
        tf = require_transformers()
        return cls(tf.DepthAnythingForDepthEstimation.from_pretrained(name), **kwargs)

    def estimate(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 -> (H, W) float32 metres."""
        import torch
        import torch.nn.functional as F

        h, w = rgb.shape[:2]
        patch = int(getattr(self.model.config, "patch_size", 14))
        f = self.input_size / min(h, w)
        nh, nw = (max(patch, int(np.ceil(d * f / patch)) * patch) for d in (h, w))
        x = _normalise(F.interpolate(_to_tensor(rgb), size=(nh, nw), mode="bicubic", align_corners=False).clamp(0, 1), IMAGENET_MEAN, IMAGENET_STD)
        with torch.no_grad():
            pred = self.model(pixel_values=x).predicted_depth  # (1, h', w')
        return F.interpolate(pred[:, None], size=(h, w), mode="bilinear", align_corners=False)[0, 0].numpy().astype(np.float32)


def _default_queries() -> list[str]:
    from photohoi_bench.objects import OBJECT_IDS, get_object

    return [get_object(o).display_name.lower() for o in OBJECT_IDS]


class ModelRecovery(SceneRecovery):
    """``models-v1``: detection + SAM masks + monocular depth where the photo lacks them, then ``rgbd-v1``.

    Args:
        detector, segmenter, depth_estimator: loaded wrappers (else loaded from the named
            checkpoints when first needed).
        queries: detection queries when no ``task_objects`` are given (default: every library name).
        rgbd_options: keyword arguments of :class:`~photohoi_bench.recover.rgbd.RGBDRecovery`.
    """

    name = "models-v1"

    def __init__(
        self,
        *,
        detector: OwlV2Detector | None = None,
        segmenter: SamSegmenter | None = None,
        depth_estimator: DepthAnythingEstimator | None = None,
        queries: Sequence[str] | None = None,
        detector_model: str = "google/owlv2-base-patch16-ensemble",
        sam_model: str = "facebook/sam-vit-base",
        depth_model: str = "depth-anything/Depth-Anything-V2-Metric-Indoor-Small-hf",
        rgbd_options: dict | None = None,
        refine_support: bool = True,
    ) -> None:
        require_transformers()
        self.detector, self.segmenter, self.depth_estimator = detector, segmenter, depth_estimator
        self.queries = list(queries) if queries else None
        self.detector_model, self.sam_model, self.depth_model = detector_model, sam_model, depth_model
        self.rgbd_options = dict(rgbd_options or {})
        self.refine_support = refine_support

    def complete_photo(self, photo: Photo, task_objects: Sequence[str] | None = None) -> tuple[Photo, dict]:
        """The photo with masks (Eq. object_segmentation), depth and intrinsics filled in."""
        info: dict = {}
        masks, labels = photo.masks, photo.labels
        if masks is None:
            queries = list(task_objects) if task_objects else (self.queries or _default_queries())
            self.detector = self.detector or OwlV2Detector.from_pretrained(self.detector_model)
            dets = self.detector.detect(photo.rgb, queries)
            if not dets:
                raise PhotoError(f"{photo.source}: no object found for the queries {queries[:8]}{'...' if len(queries) > 8 else ''}")
            self.segmenter = self.segmenter or SamSegmenter.from_pretrained(self.sam_model)
            m = self.segmenter.segment(photo.rgb, np.stack([d.box_xyxy for d in dets]))
            keep = [i for i in range(len(dets)) if m[i].any()]
            if not keep:
                raise PhotoError(f"{photo.source}: the segmentation gave only empty masks")
            masks, labels = m[keep], tuple(dets[i].label for i in keep)
            info["detections"] = [{"label": dets[i].label, "score": dets[i].score, "box_xyxy": dets[i].box_xyxy.tolist()} for i in keep]
        depth = photo.depth
        if depth is None:
            self.depth_estimator = self.depth_estimator or DepthAnythingEstimator.from_pretrained(self.depth_model)
            depth = self.depth_estimator.estimate(photo.rgb)
            info["depth"] = "estimated"
        completed = Photo(rgb=photo.rgb, depth=depth, intrinsics=photo.intrinsics_or_default(), masks=masks, labels=tuple(labels),
                          camera_pose=photo.camera_pose, source=photo.source)
        return completed, info

    def recover_initial(self, photo: Photo, task_objects: Sequence[str] | None = None):
        from photohoi_bench.recover.rgbd import RGBDRecovery

        had_masks = photo.masks is not None
        completed, info = self.complete_photo(photo, task_objects)
        scene, plane, fits = RGBDRecovery(**self.rgbd_options).recover_initial(completed, task_objects if had_masks else None)
        fits = {k: {**v, "backend": self.name} for k, v in fits.items()}
        if info:
            fits["_models"] = info
        return scene, plane, fits


class SAM3DRecovery(SceneRecovery):
    """``sam3d``: SAM 3D Objects' reconstructions fitted into the ``rgbd-v1`` scene.

    SAM 3D Objects (github.com/facebookresearch/sam-3d-objects) exposes ``Inference(config_file)``
    in its ``notebook/inference.py``; ``inference(rgb, mask, seed=...)`` returns a dict whose
    ``gaussian[0].get_xyz`` are the object's points in its local frame and ``rotation`` (1, 4)
    (w, x, y, z), ``translation`` (1, 3), ``scale`` (1, 3) its layout in the camera frame
    (PyTorch3D axes: x left, y up, z forward), applied as x_cam = R (s x) + t. Those points, in
    OpenCV axes, replace the depth-derived partial cloud of each object (the full shape, so the
    fit matches against every model point rather than the visible side); the photo's depth (or
    ``depth_estimator``'s) still gives the support plane.

    Args:
        inference: a loaded ``Inference`` (or anything with that call signature).
        config_file: SAM 3D's ``pipeline.yaml``, to build ``Inference`` (its module must be importable).
        depth_estimator: used when the photo has no depth (a :class:`DepthAnythingEstimator`).
    """

    name = "sam3d"
    _P3D_TO_CV = np.diag([-1.0, -1.0, 1.0])

    def __init__(self, *, inference=None, config_file: str | None = None, seed: int = 0, depth_estimator=None,
                 rgbd_options: dict | None = None, refine_support: bool = True) -> None:
        if inference is None:
            try:
                from inference import Inference  # SAM 3D Objects' notebook/inference.py
            except ImportError as exc:
                raise OptionalDependencyError(
                    "the sam3d backend needs SAM 3D Objects (github.com/facebookresearch/sam-3d-objects): install it, put its "
                    f"notebook/ folder on PYTHONPATH and pass config_file=.../checkpoints/hf/pipeline.yaml ({exc})"
                ) from None
            if not config_file:
                raise PhotoError("sam3d: config_file (SAM 3D's pipeline.yaml) is required to load the model")
            inference = Inference(config_file, compile=False)
        self.inference, self.seed, self.depth_estimator = inference, seed, depth_estimator
        self.rgbd_options = dict(rgbd_options or {})
        self.refine_support = refine_support

    def object_points_cam(self, photo: Photo, mask: np.ndarray) -> np.ndarray:
        """One object's reconstructed points (N, 3) in the OpenCV camera frame."""
        from scipy.spatial.transform import Rotation

        out = self.inference(photo.rgb, mask, seed=self.seed)
        try:
            g = out["gaussian"][0]
            pts = g.get_xyz if hasattr(g, "get_xyz") else g["xyz"]
            pts = np.asarray(pts.detach().cpu().numpy() if hasattr(pts, "detach") else pts, dtype=np.float64).reshape(-1, 3)
            q = np.asarray(_np(out["rotation"]), dtype=np.float64).reshape(4)
            t = np.asarray(_np(out["translation"]), dtype=np.float64).reshape(3)
            s = np.asarray(_np(out["scale"]), dtype=np.float64).reshape(-1)
        except (KeyError, IndexError, TypeError, AttributeError) as exc:
            raise PhotoError(f"sam3d: unexpected output of the inference call ({exc}); expected gaussian, rotation, translation, scale") from None
        rot = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
        cam_p3d = (s[0] * pts) @ rot.T + t
        return cam_p3d @ self._P3D_TO_CV.T

    def recover_initial(self, photo: Photo, task_objects: Sequence[str] | None = None):
        from photohoi_bench.recover.rgbd import RGBDRecovery

        if photo.masks is None:
            raise PhotoError(f"{photo.source}: sam3d needs instance masks (give --masks, or get them from models-v1)")
        if photo.depth is None:
            if self.depth_estimator is None:
                raise PhotoError(f"{photo.source}: sam3d needs a depth map or a depth_estimator for the support plane")
            photo = photo.replace(depth=self.depth_estimator.estimate(photo.rgb))
        clouds = {i: self.object_points_cam(photo, photo.masks[i]) for i in range(len(photo.masks))}
        scene, plane, fits = RGBDRecovery(**self.rgbd_options).recover_initial(photo, task_objects, clouds_cam=clouds)
        return scene, plane, {k: {**v, "backend": self.name} for k, v in fits.items()}


def _np(x):
    return x.detach().cpu().numpy() if hasattr(x, "detach") else np.asarray(x)
