"""Photo inputs: validation of image, depth, intrinsics, masks (clear errors naming the field) and file loading."""

from __future__ import annotations

import json

import numpy as np
import pytest

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.recover.contract import RECOVERY_BACKENDS, Photo, PhotoError, get_backend, label_to_instance_ids

H, W = 24, 32


def _rgb():
    return np.zeros((H, W, 3), dtype=np.uint8)


def _masks():
    m = np.zeros((2, H, W), dtype=bool)
    m[0, 2:6, 2:6] = True
    m[1, 10:14, 10:20] = True
    return m


def test_valid_photo_and_rgba():
    p = Photo(np.zeros((H, W, 4), dtype=np.uint8), depth=np.full((H, W), 1.2), masks=_masks(), labels=("mug", "banana-1"))
    assert p.rgb.shape == (H, W, 3) and p.depth.dtype == np.float32
    assert p.intrinsics_or_default()[0, 2] == W / 2
    assert isinstance(PhotoError("x"), SchemaError)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"rgb": "not an image"}, "rgb: expected an .H, W, 3. uint8 image array"),
        ({"rgb": np.zeros((H, W), dtype=np.uint8)}, "rgb: expected an .H, W, 3. image"),
        ({"rgb": np.zeros((H, W, 3), dtype=np.float32)}, "rgb: expected uint8"),
        ({"depth": np.ones((H + 1, W))}, r"depth: shape \(25, 32\) does not match the image \(24, 32\)"),
        ({"depth": np.full((H, W), 1200.0)}, "looks like millimetres"),
        ({"depth": np.zeros((H, W))}, "no valid"),
        ({"intrinsics": np.eye(2)}, "intrinsics: expected a finite"),
        ({"intrinsics": np.array([[-1.0, 0, 1], [0, 1, 1], [0, 0, 1]])}, "fx, fy > 0"),
        ({"masks": np.zeros((2, H, W + 1), dtype=bool), "labels": ("a", "b")}, r"masks: shape .* does not match the image"),
        ({"masks": _masks(), "labels": ("a",)}, "1 labels for 2 masks"),
        ({"masks": np.zeros((1, H, W), dtype=bool), "labels": ("mug",)}, r"the mask of \['mug'\] is empty"),
        ({"labels": ("mug",)}, "labels: given without masks"),
    ],
)
def test_bad_inputs(kwargs, match):
    args = {"rgb": _rgb(), **kwargs}
    with pytest.raises(PhotoError, match=match):
        Photo(**args)


def test_load_files(tmp_path):
    from PIL import Image

    Image.fromarray(np.full((H, W, 3), 100, dtype=np.uint8)).save(tmp_path / "rgb.png")
    np.save(tmp_path / "d.npy", np.full((H, W), 0.9, dtype=np.float32))
    Image.fromarray(np.full((H, W), 900, dtype=np.uint16)).save(tmp_path / "d.png")
    (tmp_path / "K.json").write_text(json.dumps({"fx": 30, "fy": 30, "cx": 16, "cy": 12, "camera_to_world": np.eye(4).tolist()}))
    np.savez(tmp_path / "m.npz", masks=_masks(), labels=np.array(["mug", "bowl"]))
    p = Photo.load(tmp_path / "rgb.png", depth=tmp_path / "d.npy", intrinsics=tmp_path / "K.json", masks=tmp_path / "m.npz")
    assert p.labels == ("mug", "bowl") and p.camera_pose is not None and p.intrinsics[0, 0] == 30
    p2 = Photo.load(tmp_path / "rgb.png", depth=tmp_path / "d.png")
    assert np.allclose(p2.depth, 0.9)
    (tmp_path / "masks").mkdir()
    Image.fromarray((_masks()[0] * 255).astype(np.uint8)).save(tmp_path / "masks" / "mug-1.png")
    assert Photo.load(tmp_path / "rgb.png", masks=tmp_path / "masks").labels == ("mug-1",)


def test_load_errors(tmp_path):
    (tmp_path / "fake.png").write_text("this is not a PNG")
    with pytest.raises(PhotoError, match="fake.png: not an image"):
        Photo.load(tmp_path / "fake.png")
    with pytest.raises(PhotoError, match="image file not found"):
        Photo.load(tmp_path / "missing.png")
    from PIL import Image

    Image.fromarray(_rgb()).save(tmp_path / "rgb.png")
    np.save(tmp_path / "mm.npy", np.full((H, W), 850.0))
    with pytest.raises(PhotoError, match="millimetres"):
        Photo.load(tmp_path / "rgb.png", depth=tmp_path / "mm.npy")
    np.save(tmp_path / "small.npy", np.ones((H // 2, W // 2)))
    with pytest.raises(PhotoError, match="does not match the image"):
        Photo.load(tmp_path / "rgb.png", depth=tmp_path / "small.npy")
    (tmp_path / "K.json").write_text("{nope")
    with pytest.raises(PhotoError, match="K.json: not JSON"):
        Photo.load(tmp_path / "rgb.png", intrinsics=tmp_path / "K.json")
    np.savez(tmp_path / "m.npz", masks=_masks())
    with pytest.raises(PhotoError, match="expected arrays 'masks'"):
        Photo.load(tmp_path / "rgb.png", masks=tmp_path / "m.npz")


def test_label_to_instance_ids():
    got = label_to_instance_ids(["banana-1", "red mug", "mug", "Cereal Box", "thing", "cereal_box-1"])
    assert got[0] == ("banana-1", "banana")
    assert got[1] == ("mug-1", "mug") and got[2] == ("mug-2", "mug")
    assert got[3][1] == "cereal_box" and got[3][0] != got[5][0]
    assert got[4] == ("thing-1", None)
    assert got[5] == ("cereal_box-1", "cereal_box")


def test_backend_registry():
    assert {"rgbd-v1", "models-v1", "sam3d"} <= set(RECOVERY_BACKENDS.names())
    with pytest.raises(Exception, match="did you mean 'rgbd-v1'"):
        get_backend("rgbd-v2")
