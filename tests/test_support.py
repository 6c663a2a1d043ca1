"""Support-aware scene optimisation (paper Eq. support_plane, Eq. support_optimization)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from photohoi_bench.core.types import SupportSurface
from photohoi_bench.recover.scene_files import load_scene, scene_paths, scene_object_mesh
from photohoi_bench.recover.support import fit_support_plane, optimize_support_contact, support_gaps, support_surface_points

CONTACT_TOL_M = 1e-3


def test_plane_fit_from_table_top_and_robust_to_outliers():
    sup = SupportSurface(top_height=0.72)
    pts, normals = support_surface_points(sup)
    plane = fit_support_plane(pts, normals)
    assert np.allclose(plane.normal, [0, 0, 1], atol=1e-9) and abs(plane.offset + 0.72) < 1e-9
    rng = np.random.default_rng(0)
    top = pts[normals[:, 2] > 0.9]
    noisy = np.vstack([top + rng.normal(0, 2e-4, top.shape), rng.uniform(-0.5, 1.5, (40, 3))])  # 40 outliers
    plane = fit_support_plane(noisy)
    assert abs(plane.signed_distance(np.array([[0.1, 0.2, 0.72]]))[0]) < 5e-4
    assert np.degrees(np.arccos(plane.normal[2])) < 0.5


@pytest.mark.parametrize("seed", [0, 1])
def test_perturbed_scenes_come_back_to_contact_without_new_penetration(seed):
    rng = np.random.default_rng(seed)
    worst = 0.0
    for sid in scene_paths():
        scene = load_scene(sid)
        moved = tuple(
            dataclasses.replace(o, pose=o.pose.with_translation(o.pose.translation + [0, 0, rng.uniform(-0.02, 0.02)])) for o in scene.objects
        )
        refined, report = optimize_support_contact(dataclasses.replace(scene, objects=moved))
        gaps = support_gaps(refined)
        worst = max(worst, max(abs(g) for g in gaps.values()))
        assert report.max_abs_gap_after < CONTACT_TOL_M
        # rotation and scale fixed; xy untouched; back to the authored (resting) height
        for a, b in zip(refined.objects, scene.objects):
            assert np.array_equal(a.pose.rotation_matrix, b.pose.rotation_matrix) and a.pose.scale == b.pose.scale
            assert np.allclose(a.pose.translation[:2], b.pose.translation[:2])
            assert abs(a.pose.translation[2] - b.pose.translation[2]) < CONTACT_TOL_M
    assert worst < CONTACT_TOL_M


def test_no_new_interpenetration_between_objects():
    import trimesh

    rng = np.random.default_rng(3)
    for sid in list(scene_paths())[:10]:
        scene = load_scene(sid)
        moved = tuple(dataclasses.replace(o, pose=o.pose.with_translation(o.pose.translation + [0, 0, rng.uniform(-0.005, 0.005)])) for o in scene.objects)
        refined, _ = optimize_support_contact(dataclasses.replace(scene, objects=moved))
        meshes = [scene_object_mesh(o) for o in refined.objects]
        for i in range(len(meshes)):
            for j in range(i + 1, len(meshes)):
                a, b = meshes[i], meshes[j]
                if np.any(a.bounds[0] > b.bounds[1]) or np.any(b.bounds[0] > a.bounds[1]):
                    continue
                inter = trimesh.boolean.intersection([a, b], engine="manifold")
                assert inter is None or len(inter.faces) == 0 or inter.volume < 1e-9, (sid, i, j)
