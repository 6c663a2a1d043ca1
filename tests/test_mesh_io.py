"""Mesh loading and repair: real YCB scans, synthetic defects, bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from photohoi_bench.core.errors import MeshError
from photohoi_bench.geometry.mesh_io import (
    is_watertight,
    load_mesh,
    load_mesh_with_report,
    mesh_digest,
    repair_mesh,
    save_mesh,
)



# volume after merging seam vertices, from PROVENANCE.md (cm^3)
YCB_VOLUMES_CM3 = {
    "YcbBanana": 171.4,
    "YcbCrackerBox": 2172.7,
    "YcbFoamBrick": 184.9,
    "YcbGelatinBox": 173.0,
    "YcbMasterChefCan": 1053.9,
    "YcbMustardBottle": 611.7,
    "YcbPottedMeatCan": 353.9,
    "YcbPowerDrill": 580.0,
    "YcbScissors": 46.6,
    "YcbTomatoSoupCan": 319.2,
}


def _plain(vertices, faces) -> trimesh.Trimesh:
    return trimesh.Trimesh(vertices=np.asarray(vertices), faces=np.asarray(faces), process=False)


def _sphere(sub: int = 3, r: float = 0.05) -> trimesh.Trimesh:
    s = trimesh.creation.icosphere(sub, radius=r)
    return _plain(s.vertices, s.faces)


@pytest.mark.parametrize("stem", sorted(YCB_VOLUMES_CM3))
def test_ycb_loads_watertight_with_correct_volume(ycb_dir: Path, stem: str) -> None:
    mesh, report = load_mesh_with_report(ycb_dir / f"{stem}.obj")
    assert not report.watertight_before  # seam-split as stored
    assert report.merged_vertices > 0
    assert report.watertight and is_watertight(mesh.faces) and mesh.is_watertight
    assert report.volume > 0
    assert report.volume == pytest.approx(mesh.volume, rel=1e-9)
    # the table of PROVENANCE.md
    assert report.volume * 1e6 == pytest.approx(YCB_VOLUMES_CM3[stem], rel=2e-3)
    # independent estimates: convex hull is an upper bound; ray-parity Monte Carlo agrees
    assert report.volume <= mesh.convex_hull.volume * (1 + 1e-9)
    rng = np.random.default_rng(0)
    lo, hi = mesh.bounds
    n = 60000
    pts = rng.uniform(lo, hi, size=(n, 3))
    frac = mesh.contains(pts).mean()
    mc_volume = frac * np.prod(hi - lo)
    sigma = np.sqrt(frac * (1 - frac) / n) * np.prod(hi - lo)
    assert abs(mc_volume - report.volume) < 4 * sigma + 1e-3 * report.volume


def test_merges_seam_split_vertices() -> None:
    s = _sphere()
    tri = s.vertices[s.faces].reshape(-1, 3)  # every face with its own three vertices
    split = _plain(tri, np.arange(len(tri)).reshape(-1, 3))
    out, rep = repair_mesh(split)
    assert not rep.watertight_before and rep.watertight
    assert rep.merged_vertices == len(tri) - len(s.vertices)
    assert out.volume == pytest.approx(s.volume, rel=1e-9)


def test_fixes_flipped_faces_and_inverted_mesh() -> None:
    s = _sphere()
    faces = s.faces.copy()
    faces[::7] = faces[::7, ::-1]
    out, rep = repair_mesh(_plain(s.vertices, faces))
    assert rep.flipped_faces == len(faces[::7])
    assert rep.watertight and out.volume == pytest.approx(s.volume, rel=1e-9)

    out, rep = repair_mesh(_plain(s.vertices, s.faces[:, ::-1]))
    assert rep.watertight_before  # closed but inside-out
    assert rep.inverted_components == 1 and rep.flipped_faces == len(s.faces)
    assert out.volume == pytest.approx(s.volume, rel=1e-9)


def test_removes_duplicate_and_degenerate_faces() -> None:
    s = _sphere()
    dup = np.vstack([s.faces, s.faces[:10], s.faces[:5, ::-1]])
    degenerate = np.array([[0, 0, 1], [2, 3, 3]])
    out, rep = repair_mesh(_plain(s.vertices, np.vstack([dup, degenerate])))
    assert rep.removed_duplicate_faces == 15
    assert rep.removed_degenerate_faces == 2
    assert rep.watertight and len(out.faces) == len(s.faces)


def test_removes_unreferenced_vertices() -> None:
    s = _sphere()
    v = np.vstack([s.vertices, [[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]]])
    out, rep = repair_mesh(_plain(v, s.faces))
    assert rep.removed_unreferenced_vertices == 2 and len(out.vertices) == len(s.vertices)


def test_fills_small_holes() -> None:
    s = _sphere()
    keep = np.ones(len(s.faces), dtype=bool)
    keep[[0, 1, 2, 50, 51, 300]] = False
    out, rep = repair_mesh(_plain(s.vertices, s.faces[keep]), require_watertight=True)
    assert rep.holes_filled >= 2 and rep.unfilled_holes == 0 and rep.watertight
    assert out.volume == pytest.approx(s.volume, rel=5e-3)


def test_large_hole_raises_or_fills_when_allowed() -> None:
    s = _sphere(4)
    cap_removed = s.faces[s.triangles_center[:, 2] < 0.035]  # loop of > 64 edges
    mesh = _plain(s.vertices, cap_removed)
    with pytest.raises(MeshError, match="cannot be made watertight.*boundary loop"):
        repair_mesh(mesh, name="cap.obj", require_watertight=True)
    _, rep = repair_mesh(mesh)
    assert not rep.watertight and rep.unfilled_holes == 1 and rep.largest_unfilled_hole_edges > 64
    out, rep = repair_mesh(mesh, max_hole_edges=1000, require_watertight=True)
    assert rep.watertight and rep.holes_filled == 1
    assert 0 < out.volume <= _plain(s.vertices, cap_removed).convex_hull.volume * (1 + 1e-6)


def test_components_all_or_largest() -> None:
    big = _sphere(2, 0.05)
    small = _sphere(2, 0.01)
    v = np.vstack([big.vertices, small.vertices + [0.2, 0, 0]])
    f = np.vstack([big.faces, small.faces + len(big.vertices)])
    out, rep = repair_mesh(_plain(v, f))
    assert rep.components == 2 and out.volume == pytest.approx(big.volume + small.volume, rel=1e-9)
    out, rep = repair_mesh(_plain(v, f), keep="largest")
    assert rep.removed_components == 1 and out.volume == pytest.approx(big.volume, rel=1e-9)


def test_repair_does_not_modify_input() -> None:
    s = _sphere()
    faces = s.faces[:, ::-1].copy()
    m = _plain(s.vertices, faces)
    before = mesh_digest(m)
    repair_mesh(m)
    assert mesh_digest(m) == before


def test_mesh_digest_is_content_hash() -> None:
    a, b = _sphere(), _sphere()
    assert mesh_digest(a) == mesh_digest(b)
    c = _plain(a.vertices + 1e-9, a.faces)
    assert mesh_digest(c) != mesh_digest(a)


@pytest.mark.parametrize("ext", [".obj", ".ply", ".stl", ".glb"])
def test_save_load_roundtrip(tmp_path: Path, ext: str) -> None:
    box = trimesh.creation.box((0.1, 0.2, 0.3))
    path = save_mesh(box, tmp_path / "sub" / f"box{ext}")
    out, rep = load_mesh_with_report(path)
    assert rep.watertight and out.volume == pytest.approx(0.006, rel=1e-5)


def test_scene_file_is_concatenated_with_transforms(tmp_path: Path) -> None:
    scene = trimesh.Scene()
    scene.add_geometry(trimesh.creation.box((0.1, 0.1, 0.1)), transform=trimesh.transformations.translation_matrix([1.0, 0, 0]))
    scene.add_geometry(trimesh.creation.box((0.2, 0.2, 0.2)))
    path = tmp_path / "scene.glb"
    scene.export(path)
    mesh, rep = load_mesh_with_report(path)
    assert rep.components == 2
    assert mesh.volume == pytest.approx(0.001 + 0.008, rel=1e-5)
    assert mesh.bounds[1, 0] == pytest.approx(1.05, abs=1e-6)


def test_repair_false_returns_as_stored(tmp_path: Path) -> None:
    path = save_mesh(trimesh.creation.box((0.1, 0.1, 0.1)), tmp_path / "b.ply")
    m = load_mesh(path, repair=False)
    assert len(m.faces) == 12


def test_repair_false_rejects_unrepaired_scan(ycb_dir: Path) -> None:
    with pytest.raises(MeshError, match="YcbBanana.obj.*not watertight"):
        load_mesh(ycb_dir / "YcbBanana.obj", repair=False)


# --- bad input --------------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(MeshError, match="nope.obj.*not found"):
        load_mesh(tmp_path / "nope.obj")


def test_unknown_extension(tmp_path: Path) -> None:
    p = tmp_path / "thing.xyz"
    p.write_text("1 2 3\n")
    with pytest.raises(MeshError, match=r"thing.xyz.*unsupported mesh extension"):
        load_mesh(p)
    with pytest.raises(MeshError, match="unsupported"):
        save_mesh(trimesh.creation.box(), tmp_path / "x.abc")


@pytest.mark.parametrize("ext", [".obj", ".stl", ".ply", ".glb"])
def test_text_file_renamed_as_mesh(tmp_path: Path, ext: str) -> None:
    p = tmp_path / f"notes{ext}"
    p.write_text("this is a shopping list, not a mesh\neggs\nmilk\n")
    with pytest.raises(MeshError, match=f"notes{ext}"):
        load_mesh(p)


@pytest.mark.parametrize("ext", [".obj", ".stl", ".ply"])
def test_random_bytes(tmp_path: Path, ext: str) -> None:
    p = tmp_path / f"noise{ext}"
    p.write_bytes(np.random.default_rng(0).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    with pytest.raises(MeshError, match=f"noise{ext}"):
        load_mesh(p)


def test_nan_vertices(tmp_path: Path) -> None:
    p = tmp_path / "nan.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n")
    with pytest.raises(MeshError, match="nan.obj.*NaN/inf"):
        load_mesh(p)
    with pytest.raises(MeshError, match="NaN/inf"):
        load_mesh(p, repair=False, require_watertight=False)


@pytest.mark.parametrize("content", ["", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"])
def test_empty_mesh(tmp_path: Path, content: str) -> None:
    p = tmp_path / "empty.obj"
    p.write_text(content)
    with pytest.raises(MeshError, match="empty.obj.*no triangles"):
        load_mesh(p)


def test_flat_mesh(tmp_path: Path) -> None:
    p = tmp_path / "flat.obj"
    p.write_text("v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 4\n")
    with pytest.raises(MeshError, match="flat.obj.*zero-volume"):
        load_mesh(p)
    # a closed but flat (double-sided) sheet too
    p2 = tmp_path / "sheet.obj"
    p2.write_text("v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 4\nf 1 3 2\nf 1 4 3\n")
    with pytest.raises(MeshError, match="sheet.obj.*zero-volume"):
        load_mesh(p2)
    # without the watertight requirement a flat mesh loads (it is a valid surface)
    assert len(load_mesh(p, require_watertight=False).faces) >= 2


def test_large_hole_file(tmp_path: Path) -> None:
    s = trimesh.creation.icosphere(4, radius=0.05)
    open_mesh = _plain(s.vertices, s.faces[s.triangles_center[:, 2] < 0.035])
    p = save_mesh(open_mesh, tmp_path / "bowl.ply")
    with pytest.raises(MeshError, match="bowl.ply.*cannot be made watertight"):
        load_mesh(p)
    assert load_mesh(p, max_hole_edges=500).is_watertight
