"""photohoi-v4's fast path (issue 19, synthesis time) gives the very numbers of the reference path
it replaced: batched finger pressing, closures and depths over all candidates, the vectorised
wrench construction, the nearest-vertex search and the frozen priors. Every comparison is exact
(``array_equal``, ``==``): a 2,000-trial run made before the change must stay valid after it."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from photohoi_bench.hand import default_rig
from photohoi_bench.hand.grasping import _radii, hull_sdf, posed_capsules
from photohoi_bench.methods.photohoi import closure as closure_mod
from photohoi_bench.methods.photohoi.closure import CONE_EDGES, FRICTION, TORQUE_SCALE_M, Closure, closures
from photohoi_bench.methods.photohoi.method import V4_MAX_PRESS
from photohoi_bench.methods.photohoi.optimize import complete_contact, complete_contact_batch, nearest_distance

UP = (np.array([[0.0, 0.0, 1.0]]), np.array([0.0]))


def _box(half, centre=(0.0, 0.0, 0.0)):
    h = np.broadcast_to(np.asarray(half, dtype=np.float64), (3,))
    n = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)
    return (n, np.repeat(h, 2) + n @ np.asarray(centre, dtype=np.float64))


def _grasps_over_a_box(k: int, seed: int = 0):
    """K hands with the palm (-y) just above a box's +y face, fingers over it, jittered."""
    rng = np.random.default_rng(seed)
    euler = rng.uniform(0.0, 0.4, size=(k, 15, 3)) * np.array([0.1, 0.1, 1.0])
    angles = rng.normal(scale=0.15, size=(k, 3))
    from photohoi_bench.geometry.rotations import axis_angle_to_matrix

    wrist_r = axis_angle_to_matrix(angles)
    wrist_t = np.array([-0.045, 0.02 + 0.012 + 0.004, 0.0]) + rng.normal(scale=0.006, size=(k, 3))
    planes = [_box([0.06, 0.02, 0.04], (0.04, 0.0, 0.0)), _box([0.015, 0.03, 0.015], (0.09, 0.0, 0.03))]
    return euler, wrist_r, wrist_t, planes


def _wrench_epsilon_loop(points, normals, friction=FRICTION):
    """The per-contact, per-edge loop that ``closure.contact_wrenches`` replaced (reference)."""
    from scipy.spatial import ConvexHull, QhullError

    if len(points) < 2:
        return -1.0
    centre = points.mean(0)
    w = []
    for p, n in zip(points, normals):
        a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(n, a)
        for phi in np.linspace(0.0, 2 * np.pi, CONE_EDGES, endpoint=False):
            f = n + friction * (np.cos(phi) * a + np.sin(phi) * b)
            f /= np.linalg.norm(f)
            w.append(np.concatenate([f, np.cross(p - centre, f) / TORQUE_SCALE_M]))
    try:
        hull = ConvexHull(np.asarray(w), qhull_options="QJ")
    except (QhullError, ValueError):
        return -1.0
    return float((-hull.equations[:, -1]).min())


def _closure_reference(rig, euler, wrist_r, wrist_t, planes, tolerance=closure_mod.CONTACT_TOLERANCE_M) -> Closure:
    """One grasp's closure as the per-candidate code computed it (reference)."""
    pts = posed_capsules(rig, np.asarray(euler)[None])[0] @ np.asarray(wrist_r).T + wrist_t
    c, s, _ = pts.shape
    d = hull_sdf(pts.reshape(-1, 3), planes).reshape(c, s) - _radii(rig)[:, None]
    best = d.argmin(1)
    near = d[np.arange(c), best]
    touching = np.flatnonzero(near <= tolerance)
    if len(touching) == 0:
        return Closure(np.zeros((0, 3)), np.zeros((0, 3)), (), epsilon_value=-1.0)
    axis = pts[touching, best[touching]]
    grad = closure_mod._gradient(axis, planes)
    surface = axis - grad * (near[touching] + _radii(rig)[touching])[:, None]
    names = closure_mod._digit_of(rig)
    return Closure(surface, -grad, tuple(sorted({names[i] for i in touching})), epsilon_value=_wrench_epsilon_loop(surface, -grad))


def _same_closure(a: Closure, b: Closure) -> bool:
    return (a.epsilon == b.epsilon and a.digits == b.digits and np.array_equal(a.points, b.points)
            and np.array_equal(a.normals, b.normals))


def _nearest_distance_reference(points, vertices):
    with torch.no_grad():
        dist, idx = torch.cdist(points[None].expand(vertices.shape[0], -1, -1), vertices).min(dim=-1)
    near = torch.gather(vertices, 1, idx[..., None].expand(-1, -1, 3))
    direct = (points[None] - near).norm(dim=-1)
    return dist + (direct - direct.detach())


def test_batched_pressing_equals_one_grasp_at_a_time():
    rig = default_rig()
    euler, wr, wt, planes = _grasps_over_a_box(9)
    hulls = planes + [UP]
    fast = complete_contact_batch(rig, euler, wr, wt, hulls, max_press=V4_MAX_PRESS)
    ref = np.stack([complete_contact(rig, euler[i], wr[i], wt[i], hulls, max_press=V4_MAX_PRESS) for i in range(9)])
    assert np.array_equal(fast, ref)
    assert (fast != euler).any(axis=(1, 2)).sum() >= 3  # fingers were pressed: the test is not vacuous


def test_batched_closures_equal_the_per_grasp_reference():
    rig = default_rig()
    euler, wr, wt, planes = _grasps_over_a_box(9, seed=1)
    euler = complete_contact_batch(rig, euler, wr, wt, planes + [UP], max_press=V4_MAX_PRESS)
    fast = closures(rig, euler, wr, wt, planes)
    ref = [_closure_reference(rig, euler[i], wr[i], wt[i], planes) for i in range(9)]
    assert all(_same_closure(a, b) for a, b in zip(fast, ref))
    assert sum(len(c.digits) >= 2 for c in fast) >= 3
    assert _same_closure(closure_mod.closure(rig, euler[0], wr[0], wt[0], planes), ref[0])


def test_vectorised_wrenches_equal_the_loop():
    rng = np.random.default_rng(3)
    for n in (2, 3, 7, 20):
        pts = rng.normal(scale=0.03, size=(n, 3))
        nrm = rng.normal(size=(n, 3))
        nrm[0] = [0.95, 0.1, 0.0]  # both helper axes of the tangent basis are used
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        assert closure_mod.wrench_epsilon(pts, nrm) == _wrench_epsilon_loop(pts, nrm)


def test_batched_depths_equal_one_grasp_at_a_time():
    from photohoi_bench.methods.motion import hand_clearance

    rig = default_rig()
    euler, wr, wt, planes = _grasps_over_a_box(7, seed=2)
    batched = hand_clearance(rig, euler, wr, wt, planes)
    single = [hand_clearance(rig, euler[i][None], wr[i][None], wt[i][None], planes)[0] for i in range(7)]
    assert np.array_equal(batched, np.array(single))


def test_an_approach_poses_its_hand_once():
    """plan_approach poses the pre-shape's capsules once and moves them along every candidate
    path: the clearances equal posing the same hand at every frame, bit for bit."""
    from photohoi_bench.hand.grasping import posed_capsules
    from photohoi_bench.methods.motion import capsule_clearance, hand_clearance

    rig = default_rig()
    euler, wr, wt, planes = _grasps_over_a_box(7, seed=3)
    held = np.repeat(euler[:1], 7, 0)  # one hand pose along a 7-frame path
    once = capsule_clearance(rig, np.repeat(posed_capsules(rig, euler[:1]), 7, 0), wr, wt, planes)
    assert np.array_equal(once, hand_clearance(rig, held, wr, wt, planes))
    assert np.isfinite(once).all() and once.min() < 0.05  # the path passes near the box


def test_nearest_distance_values_and_gradients_equal_the_indexed_min():
    torch.manual_seed(0)
    pts = torch.randn(300, 3) * 0.05
    verts = torch.randn(6, 200, 3) * 0.05
    verts[:, 7] = verts[:, 3]  # ties: the first nearest vertex takes the gradient, as min(dim) does
    v1, v2 = verts.clone().requires_grad_(True), verts.clone().requires_grad_(True)
    w = torch.rand(6, 300)
    a, b = nearest_distance(pts, v1), _nearest_distance_reference(pts, v2)
    (w * a).sum().backward()
    (w * b).sum().backward()
    assert torch.equal(a, b) and torch.equal(v1.grad, v2.grad)


def test_loaded_priors_are_frozen():
    from photohoi_bench.methods.photohoi.method import V3_WEIGHTS, _load

    if not V3_WEIGHTS.exists():
        pytest.skip("photohoi-v3 weights absent")
    contact, grasp, _ = _load(str(V3_WEIGHTS))
    assert not any(p.requires_grad for p in list(contact.parameters()) + list(grasp.parameters()))


def test_photohoi_v4_sequence_equals_the_reference_path(monkeypatch):
    """End to end on one protocol scene: the fast path's sequence is bit-identical to the one
    with every replaced part put back (per-candidate pressing, closures with the loop wrenches,
    the indexed min, trainable priors)."""
    from photohoi_bench.methods.contract import get_method
    from photohoi_bench.methods.photohoi import method as method_mod
    from photohoi_bench.methods.photohoi import optimize as optimize_mod
    from photohoi_bench.parse import parse_instruction
    from photohoi_bench.plan.planner import plan_task
    from photohoi_bench.recover.scene_files import load_scene

    m = get_method("photohoi-v4")
    if not method_mod.Path(m.weights).exists():
        pytest.skip("photohoi-v4 weights absent")
    scene = load_scene("kitchen-01")
    task = parse_instruction(scene.instructions[0].text, scene)
    traj = plan_task(scene, task).trajectory
    fast = m.synthesize(scene, task, traj, seed=5)

    contact, grasp, _ = method_mod._load(m.weights)
    with monkeypatch.context() as mp:
        mp.setattr(method_mod, "complete_contact_batch", lambda rig, e, r, t, planes, max_press: np.stack(
            [complete_contact(rig, e[i], r[i], t[i], planes, max_press=max_press) for i in range(len(e))]))
        mp.setattr(closure_mod, "closures", lambda rig, e, r, t, planes: [
            _closure_reference(rig, e[i], r[i], t[i], planes) for i in range(len(e))])
        mp.setattr(optimize_mod, "nearest_distance", _nearest_distance_reference)
        grasp.requires_grad_(True)
        try:
            ref = m.synthesize(scene, task, traj, seed=5)
        finally:
            grasp.requires_grad_(False)
    for a, b in ((fast.hand.hand_pose, ref.hand.hand_pose), (fast.hand.transl, ref.hand.transl),
                 (fast.hand.global_orient, ref.hand.global_orient)):
        assert np.array_equal(a, b)
    timing = lambda meta: {k: v for k, v in meta.items() if not k.endswith("_seconds")}
    assert timing(fast.metadata) == timing(ref.metadata)



def test_batched_distance_blocks_never_hold_a_lone_point():
    from photohoi_bench.methods.photohoi.optimize import BATCH_SDF_POINTS, _blocks, _hull_sdf_gemm

    for n in (2, BATCH_SDF_POINTS, BATCH_SDF_POINTS + 1, 3 * BATCH_SDF_POINTS + 1, 5 * BATCH_SDF_POINTS + 7):
        blocks = _blocks(n)
        assert sum(b.stop - b.start for b in blocks) == n and min(b.stop - b.start for b in blocks) >= 2
    planes = _grasps_over_a_box(1)[3]
    pts = np.random.default_rng(6).normal(scale=0.05, size=(2 * BATCH_SDF_POINTS + 1, 3))
    assert np.array_equal(_hull_sdf_gemm(pts, planes), hull_sdf(pts, planes))
