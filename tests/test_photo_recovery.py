"""Synthetic photos (MuJoCo, EGL), the rgbd-v1 backend, the scene writer, the pipeline and the CLI."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from photohoi_bench.core.types import TaskSpec  # noqa: E402
from photohoi_bench.recover.benchmark import format_table, object_errors, rotation_error_deg  # noqa: E402
from photohoi_bench.recover.contract import Photo, PhotoError  # noqa: E402
from photohoi_bench.recover.rgbd import RGBDRecovery, backproject, rotational_symmetry  # noqa: E402
from photohoi_bench.recover.scene_files import load_scene, load_scene_file, scene_object_mesh  # noqa: E402
from photohoi_bench.recover.synthetic_photos import add_depth_noise, render_scene_photo  # noqa: E402

FAST = {"yaw_hypotheses": 12, "coarse_iterations": 5, "fine_iterations": 10}


@pytest.fixture(scope="module")
def kitchen():
    scene = load_scene("kitchen-01")
    return scene, render_scene_photo(scene)


def test_render_shapes_and_masks(kitchen):
    scene, photo = kitchen
    cam = scene.camera
    assert photo.rgb.shape == (cam.height, cam.width, 3) and photo.rgb.dtype == np.uint8
    assert photo.depth.shape == (cam.height, cam.width) and photo.depth.max() < 3.0
    assert set(photo.labels) == {o.instance_id for o in scene.objects}
    assert not np.any(photo.masks.sum(0) > 1)  # one object per pixel
    np.testing.assert_allclose(photo.intrinsics, cam.intrinsics)
    # each mask lies where its object projects: the projected mesh centre falls in the mask's box
    for m, label in zip(photo.masks, photo.labels):
        uv = cam.project(scene_object_mesh(scene.object(label)).bounding_box.centroid[None])[0]
        rows, cols = np.nonzero(m)
        assert cols.min() - 3 <= uv[0] <= cols.max() + 3 and rows.min() - 3 <= uv[1] <= rows.max() + 3


def test_depth_backprojects_onto_the_meshes(kitchen):
    import trimesh

    scene, photo = kitchen
    for m, label in zip(photo.masks, photo.labels):
        pc, _ = backproject(photo.depth, photo.intrinsics, m)
        world = photo.camera_pose.apply(pc[::7])
        own = trimesh.proximity.closest_point(scene_object_mesh(scene.object(label)), world)[1]
        assert np.median(own) < 1e-3 and np.quantile(own, 0.99) < 3e-3, label
    # table pixels lie on the table top
    table, _ = backproject(photo.depth, photo.intrinsics, ~photo.masks.any(0))
    z = photo.camera_pose.apply(table[::50])[:, 2]
    assert np.median(np.abs(z - scene.support.top_height)) < 1e-3


def test_rgbd_recovery_close_to_ground_truth(kitchen):
    scene, photo = kitchen
    result = RGBDRecovery(**FAST).recover_with_report(photo)
    rec = result.scene
    assert {o.instance_id for o in rec.objects} == {o.instance_id for o in scene.objects}
    assert abs(rec.support.top_height - scene.support.top_height) < 2e-3
    for o in rec.objects:
        err = object_errors(o, scene.object(o.instance_id))
        assert err["translation_mm"] < 10 and err["scale_pct"] < 5 and err["chamfer_mm"] < 3, (o.instance_id, err)
        assert result.fits[o.instance_id]["method"] == "library-fit"
    assert rec.object("banana-1").color == "yellow" and rec.object("mug-1").color == "red"
    assert result.support_report is not None and result.support_report.max_abs_gap_after < 1e-3


def test_rgbd_recovery_with_noise_and_no_camera_pose(kitchen):
    scene, photo = kitchen
    noisy = add_depth_noise(photo, 0.003, seed=1).replace(camera_pose=None)
    rec = RGBDRecovery(**FAST).recover(noisy, task_objects=["banana-1", "plate-1"])
    assert [o.instance_id for o in rec.objects] == ["banana-1", "plate-1"]
    assert abs(rec.support.top_height - 0.75) < 1e-6 and abs(rec.support.normal[2] - 1) < 1e-6
    # the world frame is the plane's: distances between objects are kept
    d_rec = np.linalg.norm(rec.object("banana-1").pose.translation - rec.object("plate-1").pose.translation)
    d_gt = np.linalg.norm(scene.object("banana-1").pose.translation - scene.object("plate-1").pose.translation)
    assert abs(d_rec - d_gt) < 0.015


def test_unknown_category_gets_a_hull(kitchen, tmp_path):
    _, photo = kitchen
    labels = tuple("gadget" if lab == "apple-1" else lab for lab in photo.labels)
    keep = [i for i, lab in enumerate(labels) if lab in ("gadget", "plate-1")]
    p = photo.replace(masks=photo.masks[keep], labels=tuple(labels[i] for i in keep))
    result = RGBDRecovery(mesh_dir=str(tmp_path), **FAST).recover_with_report(p)
    gadget = result.scene.object("gadget-1")
    assert gadget.object_id.startswith("mesh:") and result.fits["gadget-1"]["method"] == "symmetric-hull"
    mesh = scene_object_mesh(gadget)
    assert mesh.is_watertight
    assert 20 < 1e6 * mesh.volume < 800  # the apple is ~200 cm^3; a hull of its visible half, mirrored
    apple_c = kitchen[0].object("apple-1").pose.translation
    assert np.linalg.norm(mesh.centroid[:2] - apple_c[:2]) < 0.03


def test_rgbd_needs_depth_and_masks(kitchen):
    _, photo = kitchen
    with pytest.raises(PhotoError, match="rgbd-v1 needs depth"):
        RGBDRecovery().recover(Photo(photo.rgb))


def test_symmetry_and_rotation_error():
    assert rotational_symmetry("cup") == 0 and rotational_symmetry("mug") == 1 and rotational_symmetry("block") == 4
    rz = lambda a: np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])  # noqa: E731
    assert rotation_error_deg(rz(1.0), np.eye(3), 0) < 1e-6
    assert abs(rotation_error_deg(rz(np.pi), np.eye(3), 2)) < 1e-6
    assert abs(rotation_error_deg(rz(np.pi), np.eye(3), 1) - 180) < 1e-6
    table = format_table([{"scene": "s", "noise_mm": 0.0, "instance": "a", "object": "cup", "category": "tableware", "recover_s": 1.0,
                           "translation_mm": 1.0, "rotation_deg": 0.0, "scale_pct": 0.5, "chamfer_mm": 0.3}])
    assert "| cup (tableware) | 1 | 1.0 / 1.0 |" in table and "**all**" in table


def test_scene_writer_round_trip(kitchen, tmp_path):
    from photohoi_bench.recover.pipeline import recover_from_photo
    from photohoi_bench.recover.scene_writer import write_scene_file

    _, photo = kitchen
    scene, task = recover_from_photo(photo, "I am hungry, put the banana on the plate", backend_options=FAST)
    assert isinstance(task, TaskSpec) and (task.interaction_object, task.goal_object, task.relation) == ("banana-1", "plate-1", "on")
    path = write_scene_file(scene, tmp_path / f"{scene.scene_id}.yaml")
    back = load_scene_file(path)
    assert back.instructions[0].task == task
    for o in scene.objects:
        b = back.object(o.instance_id)
        assert np.allclose(b.pose.translation, o.pose.translation, atol=1e-4) and abs(b.pose.scale - o.pose.scale) < 1e-4
        assert np.allclose(b.pose.rotation_matrix, o.pose.rotation_matrix, atol=1e-3)
    np.testing.assert_allclose(back.camera.pose.translation, scene.camera.pose.translation, atol=1e-4)


def test_cli_render_and_recover(tmp_path, capsys):
    from photohoi_bench.cli.main import main

    assert main(["photo", "render", "--scene", "box-22", "--out", str(tmp_path / "ph"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["scene_id"] == "box-22" and os.path.isfile(doc["depth"]) and os.path.isfile(doc["masks"])
    k = json.loads((tmp_path / "ph" / "intrinsics.json").read_text())
    assert len(k["camera_to_world"]) == 4
    rc = main(["recover", "--image", doc["rgb"], "--depth", doc["depth"], "--intrinsics", doc["intrinsics"], "--masks", doc["masks"],
               "--instruction", "put the apple in the bowl", "--out", str(tmp_path / "rec"), "--scene-id", "box-22-rec", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["task_spec"]["interaction_object"] == "apple-1" and out["task_spec"]["goal_object"] == "bowl-1"
    scene = load_scene_file(tmp_path / "rec" / "box-22-rec.yaml")
    assert {o.instance_id for o in scene.objects} >= {"apple-1", "bowl-1"}
    assert json.loads((tmp_path / "rec" / "task.json").read_text())["relation"] == "in"
    # bad input: exit code 2 with the field named
    np.save(tmp_path / "mm.npy", np.load(doc["depth"]) * 1000)
    rc = main(["recover", "--image", doc["rgb"], "--depth", str(tmp_path / "mm.npy"), "--masks", doc["masks"], "--instruction", "x", "--out", str(tmp_path / "bad")])
    assert rc == 2 and "millimetres" in capsys.readouterr().err
