"""CoACD convex decomposition: convexity, coverage, determinism, cache."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from photohoi_bench.core.cache import CACHE_ENV_VAR
from photohoi_bench.core.errors import MeshError
from photohoi_bench.geometry import convex as convex_mod
from photohoi_bench.geometry.convex import (
    convex_decomposition,
    decomposition_stats,
    load_hulls_npz,
    points_in_hulls,
)
from photohoi_bench.geometry.mesh_io import load_mesh



FAST = dict(resolution=300, max_convex_hull=8, mcts_iterations=40, mcts_nodes=10, preprocess_mode="off")


@pytest.fixture(autouse=True)
def _tmp_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    cache = tmp_path / "cache"
    monkeypatch.setenv(CACHE_ENV_VAR, str(cache))
    return cache


def _l_shape() -> trimesh.Trimesh:
    a = trimesh.creation.box((0.1, 0.02, 0.02), transform=trimesh.transformations.translation_matrix([0.05, 0.01, 0.01]))
    b = trimesh.creation.box((0.02, 0.1, 0.02), transform=trimesh.transformations.translation_matrix([0.01, 0.05, 0.01]))
    u = trimesh.boolean.union([a, b], engine="manifold")
    return trimesh.Trimesh(u.vertices, u.faces, process=False)


def _assert_convex(h: trimesh.Trimesh) -> None:
    assert h.is_watertight and h.volume > 0
    n = h.face_normals
    d = np.einsum("ij,ij->i", n, h.vertices[h.faces[:, 0]])
    assert np.all(h.vertices @ n.T - d <= 1e-9 * np.linalg.norm(h.extents))


def test_l_shape_needs_two_hulls_and_is_covered(_tmp_cache: Path) -> None:
    mesh = _l_shape()
    hulls = convex_decomposition(mesh, threshold=0.02, **FAST)
    assert 2 <= len(hulls) <= 8
    for h in hulls:
        _assert_convex(h)
    stats = decomposition_stats(mesh, hulls, n_samples=20000)
    assert stats.coverage > 0.97
    assert 0.95 < stats.volume_ratio < 1.3
    assert stats.excess < 0.1
    assert len(list((_tmp_cache / "coacd").glob("*.npz"))) == 1


def test_ycb_banana_decomposition_cached_and_deterministic(ycb_dir: Path, _tmp_cache: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture
) -> None:
    mesh = load_mesh(ycb_dir / "YcbBanana.obj")
    capfd.readouterr()
    a = convex_decomposition(mesh, use_cache=False, **FAST)
    b = convex_decomposition(mesh, use_cache=False, **FAST)
    out, _ = capfd.readouterr()
    assert out == ""  # CoACD's logger must not reach stdout
    assert len(a) == len(b) and 1 <= len(a) <= 8
    for ha, hb in zip(a, b):
        np.testing.assert_array_equal(ha.vertices, hb.vertices)
        _assert_convex(ha)
    stats = decomposition_stats(mesh, a, n_samples=20000)
    assert stats.coverage > 0.9 and 0.85 < stats.volume_ratio < 1.3

    c = convex_decomposition(mesh, **FAST)  # fills the cache
    files = list((_tmp_cache / "coacd").glob("*.npz"))
    assert len(files) == 1
    assert len(load_hulls_npz(files[0])) == len(c)

    def boom(*args, **kwargs):
        raise AssertionError("CoACD ran despite a cache entry")

    monkeypatch.setattr(convex_mod, "_run_coacd", boom)
    d = convex_decomposition(mesh, **FAST)
    for hc, hd in zip(c, d):
        np.testing.assert_allclose(hc.vertices, hd.vertices)
        np.testing.assert_array_equal(hc.faces, hd.faces)
    # a different parameter is a different key: it must run (and here, fail loudly)
    with pytest.raises(AssertionError, match="CoACD ran"):
        convex_decomposition(mesh, **{**FAST, "resolution": 301})


def test_corrupt_cache_entry_is_recomputed(_tmp_cache: Path) -> None:
    mesh = _l_shape()
    convex_decomposition(mesh, threshold=0.02, **FAST)
    (entry,) = (_tmp_cache / "coacd").glob("*.npz")
    entry.write_bytes(b"garbage")
    hulls = convex_decomposition(mesh, threshold=0.02, **FAST)
    assert len(hulls) >= 2


def test_explicit_cache_dir(tmp_path: Path) -> None:
    mesh = trimesh.creation.box((0.05, 0.05, 0.05))
    mesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    hulls = convex_decomposition(mesh, cache_dir=tmp_path / "mine", **FAST)
    assert len(hulls) == 1 and hulls[0].volume == pytest.approx(0.05**3, rel=0.02)
    assert list((tmp_path / "mine" / "coacd").glob("*.npz"))


def test_rejects_open_mesh_and_bad_params() -> None:
    s = trimesh.creation.icosphere(2)
    open_mesh = trimesh.Trimesh(s.vertices, s.faces[:-3], process=False)
    with pytest.raises(MeshError, match="watertight"):
        convex_decomposition(open_mesh, name="open.obj")
    closed = trimesh.Trimesh(s.vertices, s.faces, process=False)
    with pytest.raises(ValueError, match="threshold"):
        convex_decomposition(closed, threshold=0.0)
    with pytest.raises(ValueError, match="preprocess_mode"):
        convex_decomposition(closed, preprocess_mode="maybe")  # type: ignore[arg-type]


def test_points_in_hulls() -> None:
    box = trimesh.creation.box((1.0, 1.0, 1.0))
    pts = np.array([[0.0, 0.0, 0.0], [0.49, 0.49, 0.49], [0.51, 0.0, 0.0]])
    np.testing.assert_array_equal(points_in_hulls(pts, [box]), [True, True, False])


def _box_mesh() -> trimesh.Trimesh:
    b = trimesh.creation.box((0.04, 0.03, 0.02))
    return trimesh.Trimesh(b.vertices, b.faces, process=False)


def test_shipped_hulls_are_used_only_for_their_own_mesh_and_parameters(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, _tmp_cache: Path) -> None:
    shipped = tmp_path / "shipped"
    monkeypatch.setattr(convex_mod, "SHIPPED_HULLS_DIR", shipped)
    mesh = _box_mesh()
    ref = convex_decomposition(mesh, **FAST)  # CoACD once, into the user cache
    (entry,) = (_tmp_cache / "coacd").glob("*.npz")
    shipped.mkdir()
    (shipped / entry.name).write_bytes(entry.read_bytes())
    entry.unlink()
    calls = []
    real = convex_mod._run_coacd
    monkeypatch.setattr(convex_mod, "_run_coacd", lambda *a, **k: calls.append(1) or real(*a, **k))
    got = convex_decomposition(mesh, **FAST)  # the shipped file, no CoACD, nothing written
    assert calls == [] and len(got) == len(ref) and not list((_tmp_cache / "coacd").glob("*.npz"))
    np.testing.assert_allclose(got[0].vertices, ref[0].vertices)
    # a shipped file whose record names another mesh (e.g. renamed or stale) is ignored and rebuilt
    other = trimesh.creation.box((0.05, 0.03, 0.02))
    meta = convex_mod.load_hulls_meta(shipped / entry.name)
    meta["mesh_digest"] = "0" * 64
    convex_mod.save_hulls_npz(shipped / entry.name, [other], meta)
    again = convex_decomposition(mesh, **FAST)
    assert calls == [1] and len(again) == len(ref)
    assert list((_tmp_cache / "coacd").glob("*.npz"))  # rebuilt into the user cache
    # and one made with other parameters (here another seed) is never found for this request
    convex_decomposition(mesh, **{**FAST, "seed": 1})
    assert calls == [1, 1]
