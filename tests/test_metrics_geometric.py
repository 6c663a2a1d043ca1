"""Geometric measures (IV, ID, CR, SP) on analytic configurations and on the real rig."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from photohoi_bench.core.types import HandSequence, HOISequence, ObjectTrajectory, Phase, TaskSpec
from photohoi_bench.geometry.rotations import axis_angle_to_matrix
from photohoi_bench.hand import default_rig, euler_to_hand_pose, forward, make_params
from photohoi_bench.metrics.geometric import (
    CONTACT_FRAMES_K,
    contact_frames,
    contact_ratio,
    contact_ratio_coupled_percent,
    interpenetration_depth,
    interpenetration_volume,
    measure_frames,
    measure_sequence,
    points_inside_closed_mesh,
    prepare_object,
    self_penetration_mm,
    shell_voxel_points,
)
from photohoi_bench.objects import build_object

HALF = 0.05  # the analytic object: a 10 cm cube centred on the origin


@pytest.fixture(scope="module")
def cube(tmp_path_factory):
    mesh = trimesh.creation.box((2 * HALF,) * 3)
    return prepare_object(mesh, sdf_pitch=0.004, cache_dir=tmp_path_factory.mktemp("cache"), name="cube")


def _hand(mesh: trimesh.Trimesh, offset) -> tuple[np.ndarray, np.ndarray]:
    return (np.asarray(mesh.vertices) + offset)[None], np.asarray(mesh.faces)


def test_inside_test_matches_trimesh():
    sphere = trimesh.creation.icosphere(3, radius=0.03)
    pts = np.random.default_rng(0).uniform(-0.04, 0.04, (4000, 3))
    ours = points_inside_closed_mesh(sphere.vertices, sphere.faces, pts)
    assert np.array_equal(ours, sphere.contains(pts))


def test_half_sunk_sphere_volume(cube):
    r = 0.03
    sphere = trimesh.creation.icosphere(4, radius=r)
    v, f = _hand(sphere, [0.0, 0.0, HALF])  # centre on the top face: half the ball is inside
    true = float(sphere.volume) / 2
    iv5 = interpenetration_volume(v, f, cube)[0]
    iv1 = interpenetration_volume(v, f, cube, method="grid1mm")[0]
    assert iv5 == pytest.approx(true, rel=0.10)
    assert iv1 == pytest.approx(true, rel=0.03)
    assert interpenetration_depth(v, cube)[0] == pytest.approx(r, abs=1e-3)


@pytest.mark.parametrize("depth, filled_layers", [(0.01, 2), (0.03, 6)])
def test_shell_iv_against_filled(cube, depth, filled_layers):
    """GraspTTA's shell (trimesh ``voxelized(5 mm).points``, no ``.fill()``) against our filled
    voxels, on a 4.3 x 4.3 cm box sunk ``depth`` into the cube's top face. Shell points lie on the
    5 mm lattice through the origin on the cube's faces (21^3 - 19^3 of them): the box holds the
    9 x 9 of the top face whatever its depth. Filled centres lie at +-2.5, +-7.5, ... mm: 8 x 8 per
    5 mm layer of depth."""
    side = 0.043
    box = trimesh.creation.box((side, side, side))
    v, f = _hand(box, [0.0, 0.0, HALF - depth + side / 2])
    pitch3_cm3 = 0.005**3 * 1e6
    assert len(shell_voxel_points(cube)) == 21**3 - 19**3
    shell = interpenetration_volume(v, f, cube, method="shell5mm")[0] * 1e6
    filled = interpenetration_volume(v, f, cube, method="voxel5mm")[0] * 1e6
    assert shell == pytest.approx(81 * pitch3_cm3)
    assert filled == pytest.approx(filled_layers * 64 * pitch3_cm3)
    assert filled == pytest.approx(side * side * depth * 1e6, rel=0.15)  # the true overlap


def test_sunk_box_depth_and_volume(cube):
    box = trimesh.creation.box((0.04, 0.04, 0.04))
    v, f = _hand(box, [0.0, 0.0, HALF + 0.02 - 0.01])  # 1 cm below the top face
    assert interpenetration_depth(v, cube)[0] == pytest.approx(0.01, abs=1e-3)
    assert interpenetration_volume(v, f, cube)[0] == pytest.approx(16e-6, rel=0.05)  # 4 x 4 x 1 cm
    assert contact_ratio(v, cube)[0] > 0.2
    # a posed object: the same configuration in a rotated and translated frame
    pose = np.eye(4)
    pose[:3, :3] = axis_angle_to_matrix(np.array([0.3, -0.5, 0.8]))
    pose[:3, 3] = [0.4, -0.2, 0.9]
    vw = v @ pose[:3, :3].T + pose[:3, 3]
    assert interpenetration_depth(vw, cube, pose[None])[0] == pytest.approx(0.01, abs=1e-3)
    assert interpenetration_volume(vw, f, cube, pose[None])[0] == pytest.approx(16e-6, rel=0.15)


def test_contact_far_and_touching(cube):
    box = trimesh.creation.box((0.04, 0.04, 0.04))
    far, f = _hand(box, [0.0, 0.0, HALF + 0.02 + 0.03])
    touch, _ = _hand(box, [0.0, 0.0, HALF + 0.02 + 0.001])  # 1 mm above the top face
    frames = np.concatenate([far, touch])
    m = measure_frames(frames, f, cube)
    assert m.iv_m3[0] == m.id_m[0] == m.contact_share[0] == 0.0
    assert m.contact_share[1] > 0 and m.id_m[1] == 0.0 and m.iv_m3[1] == 0.0
    # DiffH2O's coupled CR ignores contact without penetration; the decoupled one does not
    assert m.cr_percent > 0 and m.cr_coupled_percent == 0.0
    assert contact_ratio_coupled_percent(frames, cube) == 0.0


def test_self_penetration_flat_and_fist():
    rig = default_rig()
    assert self_penetration_mm(rig, make_params()) == 0.0
    e = np.zeros((1, 15, 3))
    e[0, :, 2] = rig.limits[1:, 2, 1]
    assert self_penetration_mm(rig, make_params(euler_to_hand_pose(rig, e))) > 1.0


def _palm_down(rig, depth: float, top: float) -> np.ndarray:
    """World vertices (1, V, 3) of the flat hand, palm down, its lowest point ``depth`` below z=top
    and the palm's lowest region centred on x = y = 0."""
    go = np.array([np.pi / 2, 0.0, 0.0])  # palm (-y) turned to face -z
    v = forward(rig, make_params(global_orient=go)).vertices[0]
    low = v[:, 2] < v[:, 2].min() + 0.003
    centre = v[low].mean(axis=0)
    return (v - [centre[0], centre[1], v[:, 2].min()] + [0, 0, top - depth])[None]


def test_real_rig_on_library_block(tmp_path):
    rig = default_rig()
    block = build_object("block")  # 4 cm cube resting on z = 0
    obj = prepare_object(block.mesh, sdf_pitch=0.004, cache_dir=tmp_path, name="block")
    top = float(block.mesh.bounds[1, 2])
    sunk = measure_frames(_palm_down(rig, 0.01, top), rig.faces, obj)
    assert sunk.iv_cm3 > 1.0 and sunk.id_mm > 5.0 and sunk.cr_percent > 0
    away = measure_frames(_palm_down(rig, -0.03, top), rig.faces, obj)
    assert away.iv_cm3 == away.id_mm == away.cr_percent == 0.0


def _sequence(n: int = 60) -> HOISequence:
    task = TaskSpec("pick_up", "block-1", "lifted", task_objects=("block-1",))
    hand = HandSequence(np.tile([np.pi / 2, 0, 0], (n, 1)), np.zeros((n, 45)), np.tile([0.0, 0.0, 0.3], (n, 1)))
    traj = ObjectTrajectory("block-1", np.zeros((n, 3)), np.tile(np.eye(3), (n, 1, 1)))
    phases = (Phase("approach", 0, 10), Phase("grasp", 10, 20), Phase("manipulation", 20, 50), Phase("release", 50, n))
    return HOISequence("s", "m", task, hand, traj, phases)


def test_contact_frames_and_measure_sequence(tmp_path):
    seq = _sequence()
    frames = contact_frames(seq)
    assert len(frames) == CONTACT_FRAMES_K and frames[0] == 10 and frames[-1] == 49
    assert np.all(np.diff(frames) > 0)
    obj = prepare_object(build_object("block").mesh, sdf_pitch=0.004, cache_dir=tmp_path)
    m = measure_sequence(seq, obj)
    assert np.array_equal(m.frames, frames)
    assert m.iv_cm3 == m.id_mm == m.cr_percent == 0.0 and m.sp_mm == 0.0  # hand 30 cm above
    assert set(m.to_dict()) >= {"iv_cm3", "id_mm", "cr_percent", "cr_coupled_percent", "sp_mm"}


def test_rejects_bad_input(cube):
    with pytest.raises(ValueError):
        interpenetration_depth(np.full((1, 10, 3), np.nan), cube)
    with pytest.raises(ValueError):
        interpenetration_volume(np.zeros((1, 10, 3)), np.zeros((5, 2), dtype=int), cube)
