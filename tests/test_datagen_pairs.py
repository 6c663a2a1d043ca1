"""The data engine's antipodal-pair candidates (datagen.pairs, synthesis.optimise_pair_groups)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from photohoi_bench.datagen.energy import contact_distance_energy
from photohoi_bench.datagen.labels import sample_surface
from photohoi_bench.datagen.pairs import PAIR_ANCHORS, PairConfig, antipodal_pairs, pair_initial
from photohoi_bench.datagen.synthesis import ANCHOR_NAMES, PAIR_TEMPLATES, GraspProblem, OptConfig, optimise_pair_groups
from photohoi_bench.datagen.wraps import _lowest_point, lowest_points
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import default_rig, euler_to_hand_pose, forward, make_params


def _box(extents, n=1024, seed=0):
    """A box standing on z = 0, its surface samples (points, normals)."""
    mesh = trimesh.creation.box(extents=extents)
    mesh.apply_translation([0.0, 0.0, extents[2] / 2])
    pts, nrm, _ = sample_surface(mesh, np.zeros(len(mesh.faces), dtype=np.int64), n, np.random.default_rng(seed))
    return mesh, pts, nrm


@pytest.fixture(scope="module")
def rig():
    return default_rig()


def test_pairs_oppose_within_the_cone_and_the_hand_span():
    _, pts, nrm = _box((0.05, 0.07, 0.06))
    cfg = PairConfig()
    everywhere = np.ones(len(pts), dtype=bool)
    i1, i2, missing = antipodal_pairs(pts, nrm, everywhere, everywhere, 40, np.random.default_rng(0), cfg)
    assert len(i1) == 40 and missing == 0
    width = np.linalg.norm(pts[i2] - pts[i1], axis=1)
    assert np.all((width >= cfg.min_width) & (width <= cfg.max_width + cfg.axis_tolerance))
    assert np.all(np.einsum("ij,ij->i", nrm[i1], nrm[i2]) <= -np.cos(cfg.max_normal_angle))
    assert np.all(pts[i1, 2] >= cfg.min_height) and np.all(pts[i2, 2] >= cfg.min_height)
    # a box's faces are flat: the partner is on the opposite face, across the box's 5 or 7 cm (never the 6 cm top-bottom)
    assert np.all(nrm[i1, 2] < 0.5)
    across = np.einsum("ij,ij->i", pts[i2] - pts[i1], -nrm[i1])
    assert set(np.round(across, 3)) <= {0.05, 0.07}
    # deterministic for the generator
    j1, j2, _ = antipodal_pairs(pts, nrm, everywhere, everywhere, 40, np.random.default_rng(0), cfg)
    assert np.array_equal(i1, j1) and np.array_equal(i2, j2)


def test_pairs_respect_the_masks_and_report_what_they_cannot_find():
    _, pts, nrm = _box((0.05, 0.07, 0.06))
    thumb = nrm[:, 0] > 0.9  # the +x face only
    finger = ~(nrm[:, 0] < -0.9)  # the -x face excluded: no partner for a +x thumb point
    i1, _, missing = antipodal_pairs(pts, nrm, thumb, finger, 5, np.random.default_rng(0))
    assert len(i1) == 0 and missing == 5
    i1, i2, missing = antipodal_pairs(pts, nrm, thumb, np.ones(len(pts), bool), 5, np.random.default_rng(0))
    assert missing == 0 and np.all(thumb[i1]) and np.all(nrm[i2, 0] < -0.9)
    # a plate wider than the hand's span in every horizontal direction has no pair (its top-bottom one is under the support)
    _, pts, nrm = _box((0.22, 0.22, 0.02))
    everywhere = np.ones(len(pts), dtype=bool)
    i1, _, missing = antipodal_pairs(pts, nrm, everywhere, everywhere, 8, np.random.default_rng(0))
    assert len(i1) == 0 and missing == 8


def test_lowest_points_match_the_single_hand_version(rig):
    rng = np.random.default_rng(0)
    euler = rng.uniform(-0.2, 0.6, size=(4, 15, 3))
    rots = np.stack([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(4)])
    rots *= np.sign(np.linalg.det(rots))[:, None, None]
    tr = rng.normal(scale=0.05, size=(4, 3))
    batched = lowest_points(rig, euler, rots, tr)
    assert batched == pytest.approx([_lowest_point(rig, euler[i], rots[i], tr[i]) for i in range(4)], abs=1e-12)


def test_placement_puts_the_tips_across_the_pair(rig):
    _, pts, nrm = _box((0.05, 0.07, 0.06))
    everywhere = np.ones(len(pts), dtype=bool)
    rng = np.random.default_rng(1)
    i1, i2, _ = antipodal_pairs(pts, nrm, everywhere, everywhere, 12, rng)
    euler = np.zeros((12, 15, 3))
    euler[:, :, 2] = 0.5
    euler[:, 12] = [-0.3, -0.6, 0.3]  # an opposed thumb
    cfg = PairConfig()
    e, go, tr, placed = pair_initial(rig, pts[i1], pts[i2], euler, rng, cfg)
    assert placed.sum() >= 10
    ids = [int(rig.anchors[a][0]) for a in PAIR_ANCHORS]
    tips = forward(rig, make_params(euler_to_hand_pose(rig, e), go, tr)).vertices[:, ids]  # (n, 2, 3)
    mid = 0.5 * (pts[i1] + pts[i2])
    np.testing.assert_allclose(tips.mean(axis=1)[placed], mid[placed], atol=1e-6)
    axis = tips[:, 1] - tips[:, 0]
    u = pts[i2] - pts[i1]
    cos = np.einsum("ij,ij->i", axis, u) / np.linalg.norm(axis, axis=1) / np.linalg.norm(u, axis=1)
    assert np.all(cos[placed] > 1 - 1e-6)  # thumb at p1, index at p2
    width = np.linalg.norm(u, axis=1)
    assert np.all(np.linalg.norm(axis, axis=1)[placed] >= width[placed] + cfg.aperture_margin - 1e-9)  # open wider
    rots = rot.axis_angle_to_matrix(go)
    assert np.all(-rots[placed, 2, 1] <= cfg.max_palm_up)  # the palm normal (hand -y) does not face up
    assert np.all(lowest_points(rig, e, rots, tr)[placed] >= 0.0)


def test_assigned_targets_replace_the_nearest_surface_term():
    sdf = torch.tensor([[0.01, -0.02, 0.0]])
    part = torch.tensor([[0.0, 0.05, 0.0]])
    active = torch.tensor([[True, True, False]])
    plain = contact_distance_energy(sdf, part, active, 0.01)
    assert plain.item() == pytest.approx((0.01 + (0.02 + 0.04)) / 2)
    dist = torch.tensor([[0.003, 0.5, 0.7]], requires_grad=True)
    assigned = torch.tensor([[True, False, True]])
    e = contact_distance_energy(sdf, part, active, 0.01, dist, assigned)
    assert e.item() == pytest.approx((0.003 + 0.06) / 2)  # anchor 0 by its target, anchor 1 as before, 2 inactive
    e.backward()
    assert dist.grad.tolist() == [[0.5, 0.0, 0.0]]


def test_pair_optimisation_brings_the_tips_to_their_points(rig):
    from photohoi_bench.datagen.closing import hull_set
    from photohoi_bench.geometry.sdf import build_sdf

    mesh, pts, nrm = _box((0.05, 0.07, 0.06))
    sdf = build_sdf(mesh, pitch=0.003, use_cache=False)
    sphere = mesh.bounding_sphere.primitive
    problem = GraspProblem(sdf, pts, nrm, np.asarray(sphere.center), float(sphere.radius), float(np.sqrt(mesh.area / len(pts))))
    hulls = hull_set([np.asarray(mesh.vertices)], [np.asarray(mesh.faces)])
    everywhere, nowhere = np.ones(len(pts), dtype=bool), np.zeros(len(pts), dtype=bool)
    groups = [(everywhere, nowhere, 6, False), (everywhere, nowhere, 4, True)]  # push groups get no pairs
    cols = [ANCHOR_NAMES.index(a) for a in PAIR_ANCHORS]
    ids = [int(rig.anchors[a][0]) for a in PAIR_ANCHORS]

    def run(steps):
        res, made, dropped = optimise_pair_groups(rig, problem, groups, np.random.default_rng(0), OptConfig(),
                                                  PairConfig(steps=steps), hulls=hulls)
        tips = forward(rig, res.params).vertices[:, ids]
        return res, made, dropped, np.linalg.norm(tips - res.targets[:, cols], axis=-1)  # (6, 2) thumb, index

    res, made, dropped, err = run(60)
    assert [m[2] for m in made] == [6, 0] and dropped["no_pair"] == 0  # one count per group, push groups 0
    assert res.history.shape == (61, 6) and set(res.templates) <= set(PAIR_TEMPLATES)
    assert np.all(res.history[-1] < res.history[0])
    assert not np.isnan(res.targets[:, cols]).any() and np.isnan(np.delete(res.targets, cols, axis=1)).all()
    np.testing.assert_array_equal(res.targets[:, cols[0]], problem.points[np.argmin(
        np.linalg.norm(problem.points[None] - res.targets[:, cols[0], None], axis=-1), axis=1)])  # targets are the samples
    *_, err0 = run(1)
    # the tips get closer to their points (measured: 14.6 -> 11.2 mm on average), the index tip within
    # 1 cm; the thumb stays 1.3-2 cm off (its capsules touch the box first): the closing onto the hulls
    # makes the contact, and physics decides
    assert err.mean() < 0.85 * err0.mean()
    assert err[:, 1].mean() < 0.01
