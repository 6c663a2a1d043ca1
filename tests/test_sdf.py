"""SDF grids: analytic sphere and box, torch twin, gradients, cache, YCB exactness."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh

from photohoi_bench.core.cache import CACHE_ENV_VAR
from photohoi_bench.core.errors import MeshError
from photohoi_bench.geometry import sdf as sdf_mod
from photohoi_bench.geometry.mesh_io import load_mesh
from photohoi_bench.geometry.sdf import (
    SDFGrid,
    build_sdf,
    inside_mesh,
    point_triangle_distance,
    winding_number,
)


R = 0.05
PITCH = 0.005


@pytest.fixture(autouse=True)
def _tmp_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    cache = tmp_path / "cache"
    monkeypatch.setenv(CACHE_ENV_VAR, str(cache))
    return cache


@pytest.fixture(scope="module")
def sphere_grid() -> SDFGrid:
    s = trimesh.creation.icosphere(4, radius=R)
    return build_sdf(trimesh.Trimesh(s.vertices, s.faces, process=False), pitch=PITCH, use_cache=False)


def _inside_box(grid: SDFGrid, pts: np.ndarray) -> np.ndarray:
    lo, hi = grid.bounds
    return np.all((pts >= lo) & (pts <= hi), axis=1)


def test_sphere_matches_analytic(sphere_grid: SDFGrid) -> None:
    g = sphere_grid
    assert g.values.dtype == np.float32 and g.values.ndim == 3 and g.origin.shape == (3,)
    gp = g.grid_points().reshape(-1, 3)
    exact = np.linalg.norm(gp, axis=1) - R
    # grid values: only the polyhedral approximation of the sphere (< 0.1 mm here)
    assert np.abs(g.values.ravel() - exact).max() < 2e-4
    rng = np.random.default_rng(0)
    q = rng.uniform(*g.bounds, size=(5000, 3))
    err = g.query(q) - (np.linalg.norm(q, axis=1) - R)
    assert np.abs(err).max() < PITCH / 2
    assert np.abs(err).mean() < PITCH / 20
    assert np.all(g.query(np.zeros((1, 3))) < 0)


def test_sphere_normals(sphere_grid: SDFGrid) -> None:
    rng = np.random.default_rng(1)
    d = rng.normal(size=(500, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    q = d * rng.uniform(0.6 * R, 1.3 * R, size=(500, 1))  # away from the kink at the centre
    n = sphere_grid.normals(q)
    cos = np.einsum("ij,ij->i", n, d)
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 10
    assert np.median(cos) > np.cos(np.radians(2))


def test_box_matches_analytic() -> None:
    ext = np.array([0.08, 0.05, 0.03])
    box = trimesh.creation.box(ext)
    pitch = 0.004
    g = build_sdf(trimesh.Trimesh(box.vertices, box.faces, process=False), pitch=pitch, use_cache=False)

    def exact(p: np.ndarray) -> np.ndarray:
        q = np.abs(p) - ext / 2
        return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)

    gp = g.grid_points().reshape(-1, 3)
    err = np.abs(g.values.ravel() - exact(gp))
    band = np.abs(exact(gp)) <= 3 * pitch
    assert err[band].max() < 1e-6  # exact distances near the surface
    assert err.max() < pitch / 20  # sample-based far field
    q = np.random.default_rng(2).uniform(*g.bounds, size=(5000, 3))
    assert np.abs(g.query(q) - exact(q)).max() < pitch / 2


def test_outside_grid_is_upper_bound(sphere_grid: SDFGrid) -> None:
    q = np.random.default_rng(3).uniform(-0.3, 0.3, size=(2000, 3))
    far = ~_inside_box(sphere_grid, q)
    assert far.any()
    exact = np.linalg.norm(q, axis=1) - R
    assert np.all(sphere_grid.query(q)[far] >= exact[far] - PITCH / 2)


def test_torch_matches_numpy_and_is_differentiable(sphere_grid: SDFGrid) -> None:
    q = np.random.default_rng(4).uniform(-0.09, 0.09, size=(1000, 3))  # some outside the grid
    qt = torch.tensor(q, requires_grad=True)
    v = sphere_grid.query_torch(qt)
    v.sum().backward()
    np.testing.assert_allclose(v.detach().numpy(), sphere_grid.query(q), atol=1e-9)
    np.testing.assert_allclose(qt.grad.numpy(), sphere_grid.gradient(q), atol=1e-9)
    # float32 and batch shapes
    q32 = torch.tensor(q[:12].reshape(3, 4, 3), dtype=torch.float32)
    assert sphere_grid.query_torch(q32).shape == (3, 4)
    # gradcheck in float64 at points inside cells
    p = torch.tensor(q[:5] * 0.5, requires_grad=True)
    assert torch.autograd.gradcheck(sphere_grid.query_torch, (p,), eps=1e-7, atol=1e-5)


def test_cache_roundtrip(_tmp_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    box = trimesh.creation.box((0.05, 0.04, 0.03))
    mesh = trimesh.Trimesh(box.vertices, box.faces, process=False)
    g1 = build_sdf(mesh, pitch=0.005)
    (entry,) = (_tmp_cache / "sdf").glob("*.npz")

    def boom(*a, **k):
        raise AssertionError("recomputed despite a cache entry")

    monkeypatch.setattr(sdf_mod, "compute_sdf", boom)
    g2 = build_sdf(mesh, pitch=0.005)
    np.testing.assert_array_equal(g1.values, g2.values)
    np.testing.assert_array_equal(g1.origin, g2.origin)
    with pytest.raises(AssertionError, match="recomputed"):
        build_sdf(mesh, pitch=0.006)
    loaded = SDFGrid.load(entry)
    assert loaded.pitch == g1.pitch
    bad = _tmp_cache / "bad.npz"
    bad.write_bytes(b"nope")
    with pytest.raises(MeshError, match="bad.npz"):
        SDFGrid.load(bad)


def test_rejects_open_mesh_and_huge_grid() -> None:
    s = trimesh.creation.icosphere(2, radius=0.05)
    with pytest.raises(MeshError, match="open.obj.*watertight"):
        build_sdf(trimesh.Trimesh(s.vertices, s.faces[:-2], process=False), pitch=0.01, name="open.obj")
    closed = trimesh.Trimesh(s.vertices, s.faces, process=False)
    with pytest.raises(MeshError, match="max_cells"):
        build_sdf(closed, pitch=1e-4, use_cache=False)
    with pytest.raises(ValueError, match="pitch"):
        build_sdf(closed, pitch=0.0)


def test_point_triangle_distance_against_dense_sampling() -> None:
    rng = np.random.default_rng(5)
    tri = rng.normal(size=(3, 3))
    p = rng.normal(size=(200, 3)) * 2
    bary = rng.dirichlet(np.ones(3), size=20000)
    samples = bary @ tri
    brute = np.linalg.norm(p[:, None] - samples[None], axis=2).min(axis=1)
    d = point_triangle_distance(p, *(np.repeat(tri[k][None], len(p), 0) for k in range(3)))
    assert np.all(d <= brute + 1e-12)
    assert np.all(brute - d < 0.05)


def test_winding_number_and_inside() -> None:
    s = trimesh.creation.icosphere(3, radius=1.0)
    pts = np.array([[0.0, 0, 0], [0.5, 0.2, 0.1], [1.5, 0, 0], [0, 0, -2.0]])
    w = winding_number(np.asarray(s.vertices), np.asarray(s.faces), pts)
    np.testing.assert_allclose(w, [1, 1, 0, 0], atol=1e-9)
    mesh = trimesh.Trimesh(s.vertices, s.faces, process=False)
    np.testing.assert_array_equal(inside_mesh(mesh, pts), [True, True, False, False])
    # points on vertices/edges make rays graze; the vote + winding number must still be right
    q = np.vstack([s.vertices * 0.999, s.vertices * 1.001])
    np.testing.assert_array_equal(inside_mesh(mesh, q), np.r_[np.ones(len(s.vertices), bool), np.zeros(len(s.vertices), bool)])


def test_ycb_grid_is_exact_near_surface(ycb_dir: Path) -> None:
    mesh = load_mesh(ycb_dir / "YcbBanana.obj")
    pitch = 0.004
    g = build_sdf(mesh, pitch=pitch, use_cache=False)
    gp = g.grid_points().reshape(-1, 3)
    rng = np.random.default_rng(6)
    idx = rng.choice(len(gp), 200, replace=False)
    tri = mesh.vertices[mesh.faces]
    exact = np.array(
        [point_triangle_distance(np.repeat(gp[i][None], len(tri), 0), tri[:, 0], tri[:, 1], tri[:, 2]).min() for i in idx]
    )
    w = winding_number(np.asarray(mesh.vertices), np.asarray(mesh.faces), gp[idx])
    signed = np.where(w > 0.5, -exact, exact)
    err = g.values.ravel()[idx] - signed
    assert np.abs(err).max() < pitch / 10
    band = np.abs(signed) < 3 * pitch
    assert np.abs(err[band]).max() < 1e-5  # exact (float32) in the band


def test_degenerate_triangles_reduce_to_their_edges() -> None:
    rng = np.random.default_rng(7)
    a, b = rng.normal(size=(2, 3))
    p = rng.normal(size=(300, 3)) * 2
    seg = a + np.linspace(0, 1, 20001)[:, None] * (b - a)
    brute = np.linalg.norm(p[:, None] - seg[None], axis=2).min(axis=1)
    rep = lambda x: np.repeat(x[None], len(p), 0)  # noqa: E731
    for tri in ((a, a, b), (a, b, b), (a, b, a + 2 * (b - a) / 3), (a, a, a)):
        d = point_triangle_distance(p, *(rep(x) for x in tri))
        ref = brute if tri[2] is not a else np.linalg.norm(p - a, axis=1)
        np.testing.assert_allclose(d, ref, atol=1e-4)


def _sliver_cylinder() -> trimesh.Trimesh:
    """A low-poly cylinder: its caps are fans of 96 slivers (the case version 1 was slow on)."""
    c = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=96)
    return trimesh.Trimesh(c.vertices, c.faces, process=False)


def test_low_poly_grid_matches_brute_force_everywhere() -> None:
    mesh = _sliver_cylinder()
    assert mesh.is_watertight
    pitch = 0.004
    g = build_sdf(mesh, pitch=pitch, use_cache=False)
    gp = g.grid_points().reshape(-1, 3)
    idx = np.random.default_rng(8).choice(len(gp), 400, replace=False)
    tri = mesh.vertices[mesh.faces]
    exact = np.array([point_triangle_distance(np.repeat(gp[i][None], len(tri), 0), tri[:, 0], tri[:, 1], tri[:, 2]).min() for i in idx])
    inside = winding_number(np.asarray(mesh.vertices), np.asarray(mesh.faces), gp[idx]) > 0.5
    signed = np.where(inside, -exact, exact)
    err = np.abs(g.values.ravel()[idx] - signed)
    band = np.abs(signed) <= 3 * pitch
    assert band.any() and (~band).any()
    assert err[band].max() < 1e-6  # exact in the band (float32)
    assert err.max() < pitch / 20  # and near-exact beyond it
    # the far values are distances to actual triangles: never below the true distance
    assert np.all(np.abs(g.values.ravel()[idx]) >= exact - 1e-6)


def test_cache_key_names_the_algorithm(_tmp_cache: Path) -> None:
    """A grid cached by another algorithm version is never served: the version is in the key."""
    from photohoi_bench.core.cache import cache_key
    from photohoi_bench.geometry.mesh_io import mesh_digest

    box = trimesh.creation.box((0.05, 0.04, 0.03))
    mesh = trimesh.Trimesh(box.vertices, box.faces, process=False)
    pitch, padding = 0.005, 0.015
    stale = SDFGrid(origin=np.zeros(3), pitch=pitch, values=np.full((3, 3, 3), 7.0, dtype=np.float32))
    for version in (1, sdf_mod.SDF_ALGORITHM_VERSION + 1):
        key = cache_key(mesh_digest(mesh), {"kind": "sdf", "format": 1, "algorithm": version, "pitch": pitch, "padding": padding})
        stale.save(_tmp_cache / "sdf" / f"{key}.npz")
    old_key = cache_key(mesh_digest(mesh), {"kind": "sdf", "format": 1, "pitch": pitch, "padding": padding})  # version 1's key
    stale.save(_tmp_cache / "sdf" / f"{old_key}.npz")
    g = build_sdf(mesh, pitch=pitch, padding=padding)
    assert g.values.max() < 1.0 and g.values.min() < 0
    assert len(list((_tmp_cache / "sdf").glob("*.npz"))) == 4
