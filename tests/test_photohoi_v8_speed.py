"""photohoi-v8's faster synthesis (issue 19: median <= 1 s) gives the very numbers of the code it
replaced: the capsule posing, the kinematic chain by tree level, the closing scan posed once,
the bounded hull distance's lower bound and probe planes, the SDF's eight-corner gather, the
lazily computed closure epsilon and the starts optimised with the head's candidates. Every
comparison is exact (``array_equal``, ``==``): runs stored before the change stay valid."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from photohoi_bench.geometry.rotations import axis_angle_to_matrix
from photohoi_bench.hand import default_rig
from photohoi_bench.hand import grasping as grasping_mod
from photohoi_bench.hand.constants import PARENTS
from photohoi_bench.hand.grasping import (
    _bounded_sdf, _capsules_from_local, _joint_local_matrices, _local_matrices, hull_bounds, posed_capsules,
)
from photohoi_bench.hand.kinematics import forward_kinematics
from photohoi_bench.hand.params import euler_to_hand_pose, local_rotations, make_params
from photohoi_bench.methods.photohoi import closure as closure_mod
from photohoi_bench.methods.photohoi.closure import Closure, wrench_epsilon

UP = (np.array([0.0, 0.0, 1.0]), 0.0)


def _euler(rng, b):
    return rng.uniform(-1.5, 1.5, (b, 15, 3)) * rng.uniform(0.0, 1.0)


def _forward_kinematics_reference(rotations, rest_joints, parents=PARENTS):
    """One joint at a time (the loop the tree levels replaced)."""
    bsz, nj = rotations.shape[:2]
    world_r, world_p = np.empty_like(rotations), np.empty((bsz, nj, 3))
    world_r[:, 0], world_p[:, 0] = rotations[:, 0], rest_joints[0]
    for j in range(1, nj):
        p = parents[j]
        world_r[:, j] = world_r[:, p] @ rotations[:, j]
        world_p[:, j] = world_p[:, p] + np.einsum("bij,j->bi", world_r[:, p], rest_joints[j] - rest_joints[p])
    return world_r, world_p


def _posed_capsules_reference(rig, euler):
    """One capsule at a time, its axis samples built on every call (the replaced loop)."""
    params = make_params(euler_to_hand_pose(rig, euler))
    world_r, world_p = _forward_kinematics_reference(local_rotations(params), rig.joints)
    s = np.linspace(0.0, 1.0, grasping_mod.CAPSULE_SAMPLES)
    out = []
    for cap in rig.capsules:
        j = cap.joint
        seg = cap.start[None] * (1 - s[:, None]) + cap.end[None] * s[:, None] - rig.joints[j]
        out.append(world_p[:, j, None, :] + np.einsum("bik,sk->bsi", world_r[:, j], seg))
    return np.stack(out, 1)


def test_kinematics_by_tree_level_equal_one_joint_at_a_time():
    rig, rng = default_rig(), np.random.default_rng(0)
    for b in (1, 2, 16, 121):
        rot = axis_angle_to_matrix(rng.normal(size=(b, 16, 3)))
        for got, ref in zip(forward_kinematics(rot, rig.joints), _forward_kinematics_reference(rot, rig.joints)):
            assert np.array_equal(got, ref)


def test_a_parent_after_its_child_is_refused():
    rot = np.repeat(np.eye(3)[None, None], 3, 1)
    with pytest.raises(ValueError, match="parent"):
        forward_kinematics(rot, np.zeros((3, 3)), parents=(-1, 2, 0))


def test_posed_capsules_equal_one_capsule_at_a_time():
    rig, rng = default_rig(), np.random.default_rng(1)
    for b in (1, 3, 16, 121):
        e = _euler(rng, b)
        assert np.array_equal(posed_capsules(rig, e), _posed_capsules_reference(rig, e))


def test_one_joint_converted_alone_equals_the_whole_hand():
    """The closing scan converts the rest of the hand once and the scanned joint per candidate."""
    rig, rng = default_rig(), np.random.default_rng(2)
    for jid in range(1, 16):
        base = _euler(rng, 1)[0]
        batch = np.repeat(base[None], 121, 0)
        batch[:, jid - 1, 2] = np.linspace(0.0, rng.uniform(0.3, 1.6), 121)
        local = np.repeat(_local_matrices(rig, base[None]), 121, 0)
        local[:, jid] = _joint_local_matrices(rig, jid, batch[:, jid - 1])
        assert np.array_equal(local, _local_matrices(rig, batch))
        assert np.array_equal(_capsules_from_local(rig, local), posed_capsules(rig, batch))
        # and a candidate's capsules do not depend on the batch it is posed in
        assert np.array_equal(posed_capsules(rig, batch)[16:32], posed_capsules(rig, batch[16:32]))


def _planes_and_bounds(rng, hulls=12, faces=40):
    """Random convex hulls (halfspaces) round the origin and their bounds."""
    from scipy.spatial import ConvexHull

    planes, centres = [], []
    for _ in range(hulls):
        c = rng.normal(scale=0.05, size=3)
        hull = ConvexHull(c + rng.normal(scale=0.02, size=(faces, 3)))
        planes.append((hull.equations[:, :3].copy(), -hull.equations[:, 3].copy()))
        centres.append(c)
    return planes, hull_bounds(planes, centres)


def test_bounded_sdf_equals_the_unbounded_distance_cold_and_warm():
    rng = np.random.default_rng(3)
    planes, bounds = _planes_and_bounds(rng)
    assert any(len(n) > grasping_mod._PROBE_MIN_PLANES for n, _ in planes)  # the probes are used
    pts = rng.normal(scale=0.08, size=(700, 3))
    exact = grasping_mod.hull_sdf(pts, planes)
    grasping_mod._PROBE_CACHE.clear()
    cold = _bounded_sdf(pts, np.ascontiguousarray(pts.T), planes, bounds)
    warm = _bounded_sdf(pts, np.ascontiguousarray(pts.T), planes, bounds)
    assert np.array_equal(cold, exact) and np.array_equal(warm, exact)
    # the lower bound is linalg.norm's, value for value
    d = np.linalg.norm(pts[:, None, :] - bounds.centres[None], axis=2)
    dx, dy, dz = (pts[:, a][:, None] - bounds.centres[None, :, a] for a in range(3))
    assert np.array_equal(np.sqrt(dx * dx + dy * dy + dz * dz), d)


def test_probe_cache_never_serves_another_array():
    rng = np.random.default_rng(4)
    n = rng.normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    first = grasping_mod._probe_planes(n)
    other = -n  # a different array (and other probes), even if it were to get a reused id
    assert np.array_equal(first, np.unique(np.argmax(n @ grasping_mod._PROBE_DIRECTIONS.T, axis=0)))
    assert np.array_equal(grasping_mod._probe_planes(other),
                          np.unique(np.argmax(other @ grasping_mod._PROBE_DIRECTIONS.T, axis=0)))


def _sdf_query_reference(values, origin, pitch, points):
    """Eight separate corner gathers (the replaced lookup)."""
    shape = points.shape[:-1]
    p = points.reshape(-1, 3)
    n = torch.tensor(values.shape)
    hi = (n - 1).to(p.dtype)
    u = (p - origin) / pitch
    uc = torch.minimum(torch.maximum(u, torch.zeros_like(u)), hi)
    i0 = torch.minimum(torch.floor(uc.detach()).long(), n - 2)
    t = uc - i0.to(p.dtype)
    _, ny, nz = values.shape
    flat = values.reshape(-1)
    ix, iy, iz = i0[:, 0], i0[:, 1], i0[:, 2]
    at = lambda a, b, d: flat[((ix + a) * ny + (iy + b)) * nz + (iz + d)]
    tx, ty, tz = t[:, 0], t[:, 1], t[:, 2]
    c00 = at(0, 0, 0) * (1 - tx) + at(1, 0, 0) * tx
    c01 = at(0, 0, 1) * (1 - tx) + at(1, 0, 1) * tx
    c10 = at(0, 1, 0) * (1 - tx) + at(1, 1, 0) * tx
    c11 = at(0, 1, 1) * (1 - tx) + at(1, 1, 1) * tx
    val = (c00 * (1 - ty) + c10 * ty) * (1 - tz) + (c01 * (1 - ty) + c11 * ty) * tz
    off = (u - uc) * pitch
    d2 = (off * off).sum(dim=1)
    dist = torch.where(d2 > 0, torch.sqrt(torch.clamp(d2, min=torch.finfo(p.dtype).tiny)), torch.zeros_like(d2))
    return (val + dist).reshape(shape)


def test_sdf_corner_gather_values_and_gradients_equal_eight_lookups():
    from photohoi_bench.geometry.sdf import sdf_query_torch

    g = torch.Generator().manual_seed(0)
    values = torch.randn(17, 13, 11, generator=g)
    origin, pitch = torch.tensor([-0.05, -0.04, -0.03]), 0.006
    out = []
    for fn in (sdf_query_torch, _sdf_query_reference):
        pts = (torch.rand(5, 60, 3, generator=torch.Generator().manual_seed(1)) * 0.14 - 0.07).requires_grad_(True)
        val = fn(values, origin, pitch, pts)
        (grad,) = torch.autograd.grad((val * torch.linspace(-1, 2, val.numel()).reshape(val.shape)).sum(), pts)
        out.append((val.detach(), grad))
    assert torch.equal(out[0][0], out[1][0]) and torch.equal(out[0][1], out[1][1])


def test_closure_epsilon_is_computed_when_read_and_equals_the_wrench_hull():
    rng = np.random.default_rng(5)
    pts, nrm = rng.normal(scale=0.03, size=(5, 3)), rng.normal(size=(5, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    c = Closure(pts, nrm, ("index", "thumb"))
    assert "epsilon" not in c.__dict__
    assert c.epsilon == wrench_epsilon(pts, nrm) and "epsilon" in c.__dict__
    assert Closure(np.zeros((0, 3)), np.zeros((0, 3)), (), epsilon_value=-1.0).epsilon == -1.0


def _select_reference(c, feasible, prefer_wraps=False):
    """One lexicographic max over all keys, every epsilon computed (the replaced selection)."""
    from photohoi_bench.methods.photohoi.method import PENETRATION_BUCKET_M, V4_MAX_PENETRATION_M

    cl = c["closures"]
    excess = np.floor(np.maximum(c["depth"] - V4_MAX_PENETRATION_M, 0.0) / PENETRATION_BUCKET_M)
    wrap = (c["kind"] == "wrap") if prefer_wraps else np.zeros(len(excess), bool)
    energy = np.where(np.isfinite(c["energies"]), c["energies"], np.inf)
    keys = [(bool(feasible[i]), -float(excess[i]), bool(wrap[i]), cl[i].opposed, cl[i].epsilon > 0, cl[i].epsilon,
             -float(energy[i])) for i in range(len(excess))]
    return max(range(len(keys)), key=lambda i: keys[i])


def test_staged_selection_equals_one_max_and_reads_only_the_best_tier(monkeypatch):
    from photohoi_bench.methods.photohoi.method import select_candidate

    rng = np.random.default_rng(6)
    digits = [("thumb", "index"), ("index",), ("palm", "middle"), ("thumb",), ()]
    for trial in range(300):
        k = int(rng.integers(1, 12))
        closures = [Closure(np.zeros((0, 3)), np.zeros((0, 3)), digits[int(rng.integers(len(digits)))],
                            epsilon_value=float(rng.choice([-1.0, 0.0, rng.uniform(-0.2, 0.5)]))) for _ in range(k)]
        c = {"closures": closures, "depth": rng.choice([0.0, 0.003, 0.007, 0.011], k),
             "kind": rng.choice(["head", "power", "wrap", "start"], k),
             "energies": np.where(rng.random(k) < 0.2, np.nan, rng.normal(size=k))}
        feasible = rng.random(k) < 0.7
        for prefer in (False, True):
            assert select_candidate(c, feasible, prefer_wraps=prefer) == _select_reference(c, feasible, prefer)
    # the epsilon of a candidate outside the best tier of the cheap keys is never computed
    reads = []
    monkeypatch.setattr(closure_mod, "wrench_epsilon", lambda p, n, friction=closure_mod.FRICTION: reads.append(len(p)) or 0.1)
    pts = np.zeros((2, 3))
    cl = [Closure(pts, pts, ("thumb", "index")), Closure(pts[:1], pts[:1], ("index",)), Closure(pts, pts, ("thumb", "index"))]
    c = {"closures": cl, "depth": np.zeros(3), "kind": np.array(["head"] * 3), "energies": np.array([1.0, 0.0, 2.0])}
    assert select_candidate(c, np.array([True, True, True])) == 0 and reads == [2, 2]


def test_starts_optimised_with_the_heads_rows_equal_the_two_runs_apart(monkeypatch):
    """photohoi-v7/v8 on a tray optimise the head's rows and the starts in one batch; v7 ran them
    apart. Each candidate's optimisation is its own: the same candidates, value for value."""
    from photohoi_bench.methods.photohoi import method as method_mod
    from photohoi_bench.methods.photohoi.method import V7_MULTISTARTS, PhotoHOIV8

    m = PhotoHOIV8()
    if not method_mod.Path(m.weights).exists():
        pytest.skip("photohoi-v8 weights absent")
    args = ("tray", {}, 1.0, "place", UP, 4)
    with method_mod.torch_threads(method_mod.SYNTHESIS_THREADS):  # as synthesize runs it (intra-op threads split sums)
        merged = m.candidates_in_object_frame(*args)
    real = method_mod.optimise_grasp
    batch_sizes = []

    def apart(rig, points, contact, sdf, support, theta0, r0, t0, *, y=None, init_z=None, palm=None, **kw):
        k, s = len(t0), V7_MULTISTARTS
        batch_sizes.append(k)
        cut = lambda a, sl: None if a is None else a[sl]
        parts = [real(rig, points, contact[sl], sdf, support, theta0[sl], r0[sl], t0[sl], y=cut(y, sl),
                      init_z=cut(init_z, sl), palm=cut(palm, sl), **kw) for sl in (slice(0, k - s), slice(k - s, k))]
        cat = lambda name: np.concatenate([getattr(p, name) for p in parts])
        return dataclasses.replace(parts[0], all_euler=cat("all_euler"), all_r=cat("all_r"), all_t=cat("all_t"),
                                   energies=cat("energies"),
                                   all_terms={n: np.concatenate([p.all_terms[n] for p in parts]) for n in parts[0].all_terms})

    monkeypatch.setattr(method_mod, "optimise_grasp", apart)
    with method_mod.torch_threads(method_mod.SYNTHESIS_THREADS):
        ref = m.candidates_in_object_frame(*args)
    assert batch_sizes == [len(merged["euler"])] and list(merged["kind"][-V7_MULTISTARTS:]) == ["start"] * V7_MULTISTARTS
    for key in ("euler", "wrist_r", "wrist_t", "energies", "depth"):
        assert np.array_equal(merged[key], ref[key]), key
    assert all(np.array_equal(merged["terms"][n], ref["terms"][n]) for n in ref["terms"])
