"""The fast paths give the values of the plain computations they replace.

Each speed-up of the trial loop (culled hull distances and their probe planes, the judge's
bounding-sphere frame filter, strided skinning, posing from rotation matrices, the optimiser's
nearest-vertex distance) and of the data engine (the energy's hull
distance and its gradient, per-group nearest targets, the closing's culled hull distance) is
checked here against the direct computation, so that a faster run never means a different result.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from photohoi_bench.hand import default_rig, euler_to_hand_pose_torch, forward_torch, make_params
from photohoi_bench.hand.grasping import _PROBE_MIN_PLANES, hull_bounds, hull_planes, hull_sdf
from photohoi_bench.hand.kinematics import forward_rotations_torch
from photohoi_bench.hand.params import HandParams, euler_to_local_rotations_torch, local_rotations_torch


def _random_hulls(rng, n: int, points: tuple[int, ...] = (24,)) -> tuple[list[np.ndarray], list[np.ndarray]]:
    verts, faces = [], []
    for i in range(n):
        centre = rng.uniform(-0.3, 0.3, 3)
        hull = trimesh.convex.convex_hull(centre + rng.normal(0.0, rng.uniform(0.005, 0.05), (points[i % len(points)], 3)))
        verts.append(np.asarray(hull.vertices))
        faces.append(np.asarray(hull.faces))
    return verts, faces


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_culled_hull_distance_equals_the_plain_one(seed):
    rng = np.random.default_rng(seed)
    verts, faces = _random_hulls(rng, 12, points=(24, 200))  # small hulls and hulls with many faces
    planes = hull_planes(verts, faces) + [(np.array([[0.0, 0.0, 1.0]]), np.array([-0.2]))]  # an unbounded slab
    bounds = hull_bounds(planes, [v.mean(axis=0) for v in verts] + [None])
    assert np.all(bounds.kappa[:-1] > 0) and bounds.kappa[-1] == 0 and np.isinf(bounds.radii[-1])
    assert max(len(n) for n, _ in planes) > _PROBE_MIN_PLANES  # the probe-plane cull is exercised too
    pts = rng.uniform(-0.5, 0.5, (3000, 3))
    plain = hull_sdf(pts, planes)
    culled = hull_sdf(pts, planes, bounds)
    assert np.allclose(culled, plain, rtol=0, atol=1e-12)
    assert (plain < 0).any()  # some points are inside a hull: the comparison covers both signs


def test_nearest_distance_has_the_values_and_gradients_of_cdist_min():
    from photohoi_bench.methods.photohoi.optimize import nearest_distance

    rng = np.random.default_rng(4)
    pts = torch.as_tensor(rng.normal(0.0, 0.05, (256, 3)), dtype=torch.float32)
    verts = torch.as_tensor(rng.normal(0.0, 0.05, (6, 195, 3)), dtype=torch.float32)
    weights = torch.as_tensor(rng.uniform(0.0, 1.0, (6, 256)), dtype=torch.float32)
    v1 = verts.clone().requires_grad_(True)
    plain = torch.cdist(pts[None].expand(6, -1, -1), v1).min(dim=-1).values
    (plain * weights).sum().backward()
    v2 = verts.clone().requires_grad_(True)
    fast = nearest_distance(pts, v2)
    (fast * weights).sum().backward()
    assert torch.equal(fast.detach(), plain.detach())
    assert torch.allclose(v2.grad, v1.grad, rtol=1e-4, atol=1e-5)
    assert (v1.grad.abs().sum(-1) > 0).sum() > 100  # many vertices are some point's nearest


def test_hull_bound_is_a_lower_bound():
    rng = np.random.default_rng(3)
    verts, faces = _random_hulls(rng, 6)
    planes = hull_planes(verts, faces)
    b = hull_bounds(planes, [v.mean(axis=0) for v in verts])
    pts = rng.uniform(-1.0, 1.0, (2000, 3))
    for h, (n, off) in enumerate(planes):
        exact = (pts @ n.T - off).max(axis=1)
        lower = b.kappa[h] * np.linalg.norm(pts - b.centres[h], axis=1) - b.radii[h]
        assert np.all(lower <= exact + 1e-12)


def test_strided_skinning_equals_the_full_pass():
    rig = default_rig("right")
    rng = np.random.default_rng(0)
    params = make_params(hand_pose=rng.normal(0, 0.3, (4, 45)), global_orient=rng.normal(0, 1, (4, 3)),
                         transl=rng.normal(0, 0.1, (4, 3))).to_torch()
    full = forward_torch(rig, params).vertices
    strided = forward_torch(rig, params, vertex_stride=4).vertices
    assert strided.shape == full[:, ::4].shape
    assert torch.allclose(strided, full[:, ::4], atol=1e-6)


def test_posing_from_rotation_matrices_equals_posing_from_axis_angle():
    rig = default_rig("right")
    g = torch.Generator().manual_seed(0)
    euler = 0.4 * torch.randn(3, 15, 3, generator=g, dtype=torch.float64)
    params = make_params(hand_pose=euler_to_hand_pose_torch(rig, euler).numpy(),
                         global_orient=np.array([[0.3, -0.2, 1.0]] * 3), transl=np.zeros((3, 3))).to_torch()
    via_axis_angle = forward_torch(rig, params).vertices
    local = torch.cat([local_rotations_torch(params)[:, :1], euler_to_local_rotations_torch(rig, euler)], 1)
    direct = forward_rotations_torch(rig, local, params.transl, params.scale).vertices
    assert torch.allclose(direct, via_axis_angle, atol=1e-9)
    assert isinstance(params, HandParams)


def _blocks_scene_and_sequence():
    """Three blocks in a row and a sequence that slides block-1 through block-3 onto block-2."""
    from photohoi_bench.core.types import (
        Camera, HandSequence, HOISequence, ObjectTrajectory, Phase, Scene, SceneObject, SimilarityTransform,
        SupportSurface, TaskSpec,
    )

    top, n = 0.75, 90
    objects = tuple(SceneObject(f"block-{i}", "block", SimilarityTransform(np.eye(3), np.array([x, 0.0, top])))
                    for i, x in ((1, 0.0), (2, 0.25), (3, 0.12)))
    scene = Scene("synthetic", SupportSurface(top_height=top), objects, Camera.look_at([0.0, -0.9, 1.35], [0.0, 0.0, top]))
    task = TaskSpec("place", "block-1", "on", "block-2", ("block-1", "block-2"))
    s = np.clip((np.arange(n) - 30) / 39.0, 0, 1)
    pos = np.array([0.0, 0.0, top]) + np.array([0.25, 0.0, 0.04]) * s[:, None]
    # the hand low over the blocks for the second half, so that capsules are checked too
    transl = np.tile([0.0, -0.06, top + 0.05], (n, 1))
    transl[n // 2:, 0] = np.linspace(0.0, 0.3, n - n // 2)
    hand = HandSequence(np.zeros((n, 3)), np.zeros((n, 45)), transl)
    traj = ObjectTrajectory("block-1", pos, np.tile(np.eye(3), (n, 1, 1)), 30.0)
    phases = (Phase("approach", 0, 20), Phase("grasp", 20, 30), Phase("manipulation", 30, 70),
              Phase("release", 70, 80), Phase("retreat", 80, 90))
    return scene, HOISequence("synthetic", "test", task, hand, traj, phases)


def test_judge_frame_filter_keeps_every_collision(monkeypatch):
    """kinematic_collisions with the bounding-sphere frame filter equals checking every frame."""
    from photohoi_bench.metrics import task as task_mod

    scene, seq = _blocks_scene_and_sequence()
    geo = task_mod.SceneGeometry(scene, hull_fn=task_mod.convex_hull_only)
    filtered = task_mod.kinematic_collisions(scene, seq, geo)
    near = task_mod._frames_near_others(  # noqa: SLF001 - the filter under test
        {"object": geo.convex_set("block-1")}, np.zeros((seq.num_frames, 0, 4, 4)), seq.object_trajectory,
        [(geo.convex_set("block-3"), geo.scene_pose("block-3"))])
    assert 0 < near.sum() < seq.num_frames  # the filter does skip frames here
    monkeypatch.setattr(task_mod, "_frames_near_others", lambda sets, poses, traj, others: np.ones(len(poses), bool))
    every_frame = task_mod.kinematic_collisions(scene, seq, geo)
    assert filtered and filtered == every_frame
    assert {h[2] for h in filtered} == {"block-3"}


# ---- the data engine's fast paths -----------------------------------------------------------
def _plain_hull_sdf_torch(points: torch.Tensor, planes: torch.Tensor) -> torch.Tensor:
    d = torch.einsum("nj,hkj->nhk", points, planes[..., :3]) - planes[None, ..., 3]
    return d.max(dim=-1).values.min(dim=-1).values


def test_hull_energy_distance_has_the_values_and_gradients_of_autograd_through_max_and_min():
    from photohoi_bench.datagen.closing import hull_set
    from photohoi_bench.datagen.synthesis import _padded_planes, hull_sdf_torch

    rng = np.random.default_rng(5)
    verts, faces = _random_hulls(rng, 8)
    planes = _padded_planes(hull_set(verts, faces), torch.float64)
    pts = torch.as_tensor(rng.uniform(-0.4, 0.4, (500, 3))).requires_grad_(True)
    ref = _plain_hull_sdf_torch(pts, planes)
    (g_ref,) = torch.autograd.grad(torch.relu(0.15 - ref).sum(), pts)
    fast = hull_sdf_torch(pts, planes)
    (g_fast,) = torch.autograd.grad(torch.relu(0.15 - fast).sum(), pts)
    assert torch.equal(fast.detach(), ref.detach()) and torch.equal(g_fast, g_ref)
    assert (g_ref.abs().sum(dim=1) > 0).sum() > 50  # the comparison covers points with a gradient


def test_grouped_nearest_equals_the_masked_nearest_over_every_group():
    from photohoi_bench.datagen.synthesis import _group_bounds, _grouped_nearest

    rng = np.random.default_rng(6)
    targets = [torch.as_tensor(rng.normal(size=(n, 3))) for n in (40, 0, 25)]
    group_of = np.repeat([0, 1, 2], [3, 2, 4])
    pts = torch.as_tensor(rng.normal(size=(len(group_of), 7, 3)))
    got = _grouped_nearest(pts, targets, _group_bounds(group_of, 3))
    for b, g in enumerate(group_of):
        want = torch.cdist(pts[b], targets[g]).min(dim=1).values if len(targets[g]) else torch.full((7,), float("inf"), dtype=torch.float64)
        assert torch.allclose(got[b], want, rtol=0, atol=1e-12)
    with pytest.raises(ValueError):
        _group_bounds(np.array([0, 1, 0]), 2)  # candidates must come group by group


def test_closing_hull_distance_with_bounds_equals_the_packed_one():
    import dataclasses

    from photohoi_bench.datagen.closing import _hull_sdf, hull_set

    rng = np.random.default_rng(7)
    verts, faces = _random_hulls(rng, 10)
    hulls = hull_set(verts, faces)
    assert hulls.bounds is not None and hulls.bounds.kappa[-1] == 0  # the support is never culled
    pts = rng.uniform(-0.4, 0.4, (4000, 3))
    culled = _hull_sdf(pts, hulls)
    packed = _hull_sdf(pts, dataclasses.replace(hulls, bounds=None))
    assert np.allclose(culled, packed, rtol=0, atol=1e-12) and (packed < 0).any()


def test_the_chunked_closing_scan_equals_the_whole_scan(monkeypatch):
    """close_fingers stops its scan at the first chunk with a contact: the same closure, bit for
    bit, as one batch of every candidate (SCAN_CHUNK the whole scan)."""
    from photohoi_bench.hand import grasping
    from photohoi_bench.methods.motion import canonical_hulls
    from photohoi_bench.methods.photohoi.method import object_inputs, power_placements

    rig = default_rig("right")
    support = (np.array([0.0, 0.0, 1.0]), 0.0)
    for obj in ("can", "mug"):
        _, _, planes = object_inputs(obj, (), 1.0)
        verts, _ = canonical_hulls(obj, ())
        r, t = power_placements(rig, np.vstack(verts), support)
        assert len(r)
        for margin in (0.0, 0.005):
            chunked = grasping.close_fingers(rig, r[0], t[0], planes, margin)
            monkeypatch.setattr(grasping, "SCAN_CHUNK", grasping.SCAN_STEPS)
            whole = grasping.close_fingers(rig, r[0], t[0], planes, margin)
            monkeypatch.undo()
            assert np.array_equal(chunked, whole)
            assert (chunked[:, 2] > 0).sum() >= 5  # the digits did close onto the object
