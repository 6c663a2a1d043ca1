"""Model backends on tiny randomly initialised transformers models (built from configs, no download)."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from photohoi_bench.core.errors import OptionalDependencyError  # noqa: E402
from photohoi_bench.recover.contract import Photo, PhotoError, get_backend  # noqa: E402

transformers = pytest.importorskip("transformers")
import torch  # noqa: E402

from photohoi_bench.recover.models import (  # noqa: E402
    DepthAnythingEstimator,
    ModelRecovery,
    OwlV2Detector,
    SAM3DRecovery,
    SamSegmenter,
)

RGB = (np.random.default_rng(0).random((60, 80, 3)) * 255).astype(np.uint8)


def _tiny_owl():
    torch.manual_seed(0)
    cfg = transformers.Owlv2Config(
        text_config=dict(vocab_size=99, hidden_size=16, intermediate_size=32, num_hidden_layers=1, num_attention_heads=2, max_position_embeddings=16,
                         bos_token_id=0, eos_token_id=1, pad_token_id=1),
        vision_config=dict(hidden_size=16, intermediate_size=32, num_hidden_layers=1, num_attention_heads=2, image_size=64, patch_size=16),
        projection_dim=16,
    )

    def tokenize(texts):
        ids = torch.tensor([[0] + [2 + (ord(c) % 90) for c in t[:6]] + [1] * (9 - min(len(t), 6)) for t in texts])
        return {"input_ids": ids, "attention_mask": torch.ones_like(ids)}

    return OwlV2Detector(transformers.Owlv2ForObjectDetection(cfg), tokenize, threshold=0.0)


def _tiny_sam():
    torch.manual_seed(0)
    cfg = transformers.SamConfig(
        vision_config=dict(hidden_size=16, intermediate_size=32, num_hidden_layers=2, num_attention_heads=2, image_size=64, patch_size=16,
                           output_channels=16, global_attn_indexes=[1], window_size=2, mlp_dim=32, num_pos_feats=8),
        prompt_encoder_config=dict(hidden_size=16, image_size=64, patch_size=16, mask_input_channels=4),
        mask_decoder_config=dict(hidden_size=16, mlp_dim=32, num_hidden_layers=2, num_attention_heads=2, iou_head_hidden_dim=16),
    )
    return SamSegmenter(transformers.SamModel(cfg))


def _tiny_depth(kind="metric"):
    torch.manual_seed(0)
    backbone = transformers.Dinov2Config(hidden_size=16, num_hidden_layers=4, num_attention_heads=2, intermediate_size=32, image_size=28, patch_size=14,
                                         out_indices=[1, 2, 3, 4], reshape_hidden_states=False)
    cfg = transformers.DepthAnythingConfig(backbone_config=backbone, reassemble_hidden_size=16, neck_hidden_sizes=[8, 16, 16, 16], fusion_hidden_size=16,
                                           head_hidden_size=8, patch_size=14, depth_estimation_type=kind, max_depth=5)
    return transformers.DepthAnythingForDepthEstimation(cfg)


def test_owlv2_detect_shapes():
    dets = _tiny_owl().detect(RGB, ["mug", "banana"])
    assert dets and all(d.label in ("mug", "banana") for d in dets)
    for d in dets:
        x1, y1, x2, y2 = d.box_xyxy
        assert 0 <= x1 < x2 <= 80 and 0 <= y1 < y2 <= 60 and 0 <= d.score <= 1
    assert [d.score for d in dets] == sorted((d.score for d in dets), reverse=True)


def test_sam_segment_shapes():
    masks = _tiny_sam().segment(RGB, np.array([[5, 5, 40, 30], [30, 20, 70, 55]], dtype=float))
    assert masks.shape == (2, 60, 80) and masks.dtype == bool
    assert _tiny_sam().segment(RGB, np.zeros((0, 4))).shape == (0, 60, 80)


def test_depth_anything_shapes_and_relative_refused():
    est = DepthAnythingEstimator(_tiny_depth(), input_size=28)
    d = est.estimate(RGB)
    assert d.shape == (60, 80) and d.dtype == np.float32 and np.all(np.isfinite(d))
    with pytest.raises(PhotoError, match="relative depth"):
        DepthAnythingEstimator(_tiny_depth("relative"))


def test_models_backend_wiring_into_the_scene():
    """A plain RGB photo: boxes -> masks -> depth -> rgbd-v1 -> Scene. The tiny models run for real;
    their (random) outputs are then replaced by the rendered ground truth so that the recovery is checkable."""
    from photohoi_bench.recover.scene_files import load_scene
    from photohoi_bench.recover.synthetic_photos import render_scene_photo

    scene = load_scene("box-22")
    gt = render_scene_photo(scene)
    names = {"apple-1": "apple", "bowl-1": "bowl"}
    idx = [gt.labels.index(k) for k in names]
    calls = {}

    class Det(OwlV2Detector):
        def detect(self, rgb, queries):
            calls["queries"] = list(queries)
            calls["tiny"] = super().detect(rgb, queries)
            from photohoi_bench.recover.models import Detection

            out = []
            for i, k in zip(idx, names):
                rows, cols = np.nonzero(gt.masks[i])
                out.append(Detection(names[k], 0.9, np.array([cols.min(), rows.min(), cols.max() + 1, rows.max() + 1], dtype=float)))
            return out

    class Seg(SamSegmenter):
        def segment(self, rgb, boxes):
            tiny = super().segment(rgb, boxes)
            assert tiny.shape == (len(boxes), *rgb.shape[:2])
            return gt.masks[idx]

    class Depth(DepthAnythingEstimator):
        def estimate(self, rgb):
            assert super().estimate(rgb).shape == rgb.shape[:2]
            return gt.depth

    det, seg = Det(_tiny_owl().model, _tiny_owl().tokenizer, threshold=0.0), Seg(_tiny_sam().model)
    backend = ModelRecovery(detector=det, segmenter=seg, depth_estimator=Depth(_tiny_depth(), input_size=28),
                            rgbd_options={"yaw_hypotheses": 8, "coarse_iterations": 4, "fine_iterations": 8})
    plain = Photo(gt.rgb, intrinsics=gt.intrinsics, camera_pose=gt.camera_pose)
    result = backend.recover_with_report(plain, task_objects=["apple", "bowl"])
    assert calls["queries"] == ["apple", "bowl"] and calls["tiny"]
    rec = result.scene
    assert {o.object_id for o in rec.objects} == {"apple", "bowl"}
    for o in rec.objects:
        truth = scene.object({"apple": "apple-1", "bowl": "bowl-1"}[o.object_id])
        assert np.linalg.norm(o.pose.translation - truth.pose.translation) < 0.01
    assert result.fits["_models"]["depth"] == "estimated" and len(result.fits["_models"]["detections"]) == 2


def test_missing_transformers_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "transformers", None)
    with pytest.raises(OptionalDependencyError, match=r"pip install 'photohoi-bench\[photo\]'"):
        get_backend("models-v1")


def test_sam3d_missing_and_adapter_wiring(monkeypatch):
    monkeypatch.setitem(sys.modules, "inference", None)
    with pytest.raises(OptionalDependencyError, match="SAM 3D Objects"):
        SAM3DRecovery()

    from scipy.spatial.transform import Rotation

    from photohoi_bench.recover.scene_files import load_scene, scene_object_mesh
    from photohoi_bench.recover.synthetic_photos import render_scene_photo

    scene = load_scene("box-22")
    gt = render_scene_photo(scene)
    world_to_cam = gt.camera_pose.inverse()
    q_wxyz = Rotation.from_euler("z", 30, degrees=True).as_quat()[[3, 0, 1, 2]]

    class FakeInference:
        """Returns the object's true surface in SAM 3D's output format (PyTorch3D camera axes)."""

        def __call__(self, rgb, mask, seed=None):
            label = gt.labels[[np.array_equal(mask, m) for m in gt.masks].index(True)]
            cam_cv = world_to_cam.apply(scene_object_mesh(scene.object(label)).sample(1500, seed=0))
            cam_p3d = cam_cv * np.array([-1.0, -1.0, 1.0])
            rot = Rotation.from_quat(q_wxyz[[1, 2, 3, 0]]).as_matrix()
            local = ((cam_p3d - 0.1) @ rot) / 2.0  # so that R (2 x) + 0.1 gives it back
            return {"gaussian": [{"xyz": local}], "rotation": q_wxyz[None], "translation": np.full((1, 3), 0.1), "scale": np.full((1, 3), 2.0)}

    backend = SAM3DRecovery(inference=FakeInference(), rgbd_options={"yaw_hypotheses": 8, "coarse_iterations": 4, "fine_iterations": 8})
    rec = backend.recover(gt, task_objects=["apple-1", "cereal_box-1"])
    for o in rec.objects:
        assert np.linalg.norm(o.pose.translation - scene.object(o.instance_id).pose.translation) < 0.01, o.instance_id
