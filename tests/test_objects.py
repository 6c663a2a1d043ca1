"""The procedural object library: validity, canonical frame, parts, masses, cavities, variants,
caching, metadata and user meshes."""

from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np
import pytest
import trimesh

from photohoi_bench.core.errors import MeshError, RegistryError, SchemaError
from photohoi_bench.objects import (
    CATEGORIES, FACE_BUDGET, OBJECT_IDS, OBJECTS, ObjectGeometry, build_object, find_object,
    get_object, list_objects, load_user_object, user_object_from_mesh,
)
from photohoi_bench.objects._solid import Profile, revolve

EXPECTED_IDS = {
    "mug", "cup", "bottle", "can", "bowl", "plate", "tray", "cereal_box", "bin", "banana",
    "apple", "orange", "knife", "spoon", "spatula", "jar", "sponge", "remote", "block", "marker",
}

# object -> (mass range in g, longest bounding-box side range in cm) of the default instance,
# with where the real-world figure comes from
PLAUSIBLE = {
    "mug": ((250, 450), (10, 13)),  # 11 oz ceramic mug 300-400 g; 8 cm body + handle
    "cup": ((20, 120), (9, 13)),  # reusable plastic tumbler 30-80 g, 10 cm tall
    "bottle": ((450, 600), (18, 23)),  # 500 ml water bottle, full: ~515 g, 20.5 cm
    "can": ((330, 400), (11.5, 13)),  # 355 ml soda can, full: ~370 g, 12.2 cm
    "bowl": ((250, 500), (14, 18)),  # ceramic cereal bowl ~300-450 g, 15-16 cm
    "plate": ((450, 900), (24, 28)),  # 26-27 cm ceramic dinner plate 0.5-0.8 kg
    "tray": ((300, 1200), (30, 46)),  # plastic serving tray 0.4-0.9 kg
    "cereal_box": ((350, 650), (25, 32)),  # 500 g corn-flakes box ~0.45 kg, 28 cm tall
    "bin": ((250, 800), (25, 35)),  # small plastic storage bin 0.3-0.6 kg
    "banana": ((100, 220), (16, 22)),  # medium banana with peel 120-200 g; YCB 19.6 cm
    "apple": ((120, 250), (6.5, 9)),  # USDA medium apple 182 g, 7-8 cm
    "orange": ((130, 260), (6.5, 9)),  # navel orange 140-200 g (USDA large 184 g)
    "knife": ((40, 150), (18, 30)),  # 22 cm kitchen utility knife 50-100 g
    "spoon": ((30, 80), (15, 21)),  # stainless table spoon 40-60 g, 18-20 cm
    "spatula": ((40, 130), (25, 35)),  # nylon turner 50-110 g, ~30 cm
    "jar": ((350, 800), (9, 14)),  # full jam jar ~0.5-0.65 kg
    "sponge": ((5, 30), (9, 14)),  # dry kitchen sponge 8-20 g, 11 x 7 cm
    "remote": ((70, 200), (14, 22)),  # TV remote with batteries 100-150 g, 17 cm
    "block": ((20, 90), (3, 6)),  # 4 cm beech toy block ~45 g
    "marker": ((8, 30), (11, 15)),  # whiteboard marker 12-20 g, 13.5 cm
}

CONTAINERS = ("mug", "cup", "bowl", "plate", "tray", "bin")



def _assert_valid_solid(geometry: ObjectGeometry) -> None:
    mesh = geometry.mesh
    assert mesh.is_watertight
    assert mesh.is_volume
    assert mesh.volume > 0
    assert mesh.body_count == 1
    assert mesh.bounds[0, 2] == 0.0
    centre_xy = (mesh.bounds[0, :2] + mesh.bounds[1, :2]) / 2
    np.testing.assert_allclose(centre_xy, 0.0, atol=1e-9)
    assert geometry.face_labels.shape == (len(mesh.faces),)
    assert geometry.face_labels.dtype == np.int32
    counts = np.bincount(geometry.face_labels, minlength=len(geometry.part_names))
    assert len(counts) == len(geometry.part_names)
    assert np.all(counts > 0), dict(zip(geometry.part_names, counts))


def _mesh_io_or_skip():
    try:
        return importlib.import_module("photohoi_bench.geometry.mesh_io")
    except ImportError as exc:
        pytest.skip(f"photohoi_bench.geometry.mesh_io is not importable yet ({exc})")


# ----------------------------------------------------------------------------------------------
# registry and API
# ----------------------------------------------------------------------------------------------
def test_registry_lists_exactly_the_twenty():
    assert set(OBJECTS.names()) == EXPECTED_IDS
    assert len(OBJECTS) == 20
    assert set(OBJECT_IDS) == EXPECTED_IDS
    assert list_objects() == list(OBJECT_IDS)
    assert set(PLAUSIBLE) == EXPECTED_IDS


def test_unknown_id_suggests_close_names():
    with pytest.raises(RegistryError, match="did you mean 'mug'"):
        get_object("mugg")
    with pytest.raises(RegistryError, match="cereal_box"):
        build_object("cereal")


def test_list_objects_filters():
    assert set(list_objects(receptacle=True)) == set(CONTAINERS)
    assert list_objects(category="food") == ["banana", "apple", "orange"]


def test_find_object_by_name_and_synonym():
    assert find_object("Coffee  Mug") == "mug"
    assert find_object("cereal box") == "cereal_box"
    assert find_object("basket") == "bin"
    assert find_object("cup") == "cup"
    assert find_object("spaceship") is None


# ----------------------------------------------------------------------------------------------
# every default instance
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("object_id", sorted(EXPECTED_IDS))
def test_default_instance_is_a_valid_canonical_solid(object_id):
    geometry = build_object(object_id)
    _assert_valid_solid(geometry)
    model = get_object(object_id)
    assert geometry.part_names == model.part_names
    assert geometry.object_id == object_id
    assert FACE_BUDGET[0] <= len(geometry.mesh.faces) <= FACE_BUDGET[1]
    assert dict(geometry.params) == model.default_params()


@pytest.mark.parametrize("object_id", sorted(EXPECTED_IDS))
def test_default_mass_and_size_are_realistic(object_id):
    (mass_lo, mass_hi), (size_lo, size_hi) = PLAUSIBLE[object_id]
    geometry = build_object(object_id)
    mass_g = geometry.mass_kg * 1000
    assert mass_lo <= mass_g <= mass_hi, f"{object_id}: {mass_g:.0f} g"
    assert geometry.mass_kg == pytest.approx(geometry.volume_m3 * geometry.density_kg_m3)
    longest_cm = geometry.extents.max() * 100
    assert size_lo <= longest_cm <= size_hi, f"{object_id}: {longest_cm:.1f} cm"


@pytest.mark.parametrize("object_id", CONTAINERS)
def test_containers_are_hollow_with_an_open_top(object_id):
    geometry = build_object(object_id)
    mesh, anchors = geometry.mesh, geometry.anchors
    floor, rim = anchors["cavity_floor"], anchors["rim_top"]
    assert rim[2] > floor[2]
    above_floor = floor + [0, 0, min(0.004, (rim[2] - floor[2]) / 2)]
    in_floor = floor - [0, 0, 0.001]
    inside = mesh.contains(np.array([above_floor, in_floor, anchors["wall_interior"]]))
    assert inside.tolist() == [False, True, True]
    # the cavity point is walled in on every side but open upwards
    directions = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, -1], [0, 0, 1]],
                          dtype=float)
    hits = mesh.ray.intersects_any(np.tile(above_floor, (6, 1)), directions)
    assert hits.tolist() == [True, True, True, True, True, False]


def test_mug_handle_labels_follow_the_boolean():
    geometry = build_object("mug")
    params = geometry.params
    axis = geometry.anchors["axis_base"]
    assert axis[0] < 0  # the handle pushes the body towards -x in the centred footprint
    handle = geometry.mesh.triangles_center[geometry.part_mask("handle")] - axis
    body = geometry.mesh.triangles_center[geometry.part_mask("body")] - axis
    outer_r = params["outer_diameter"] / 2
    # every handle face lies outside the wall's inner face, on the +x side
    assert np.all(handle[:, 0] > outer_r - params["wall_thickness"] - 1e-6)
    assert np.all(np.linalg.norm(body[:, :2], axis=1) < outer_r + 1e-6)
    assert geometry.mesh.bounds[1, 0] - axis[0] > outer_r + 0.02  # the handle sticks out at +x


def test_knife_blade_is_thin_and_at_plus_x():
    geometry = build_object("knife")
    blade = geometry.part_submesh("blade")
    handle = geometry.part_submesh("handle")
    mid_z = geometry.params["handle_thickness"] / 2
    assert np.all(np.abs(blade.vertices[:, 2] - mid_z)
                  <= geometry.params["blade_thickness"] / 2 + 1e-6)
    assert blade.centroid[0] > handle.centroid[0]


def test_long_objects_lie_along_x():
    for object_id in ("banana", "knife", "spoon", "spatula", "marker", "remote", "tray", "bin"):
        extents = build_object(object_id).extents
        assert extents[0] == extents.max(), object_id


# ----------------------------------------------------------------------------------------------
# variants
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("object_id", sorted(EXPECTED_IDS))
def test_twenty_sampled_variants_are_valid(object_id):
    model = get_object(object_id)
    rng = np.random.default_rng(20240601)
    for _ in range(20):
        params = model.sample_params(rng)
        for spec in model.param_space.specs:
            assert spec.low <= params[spec.name] <= spec.high
        geometry = model.build(params)
        _assert_valid_solid(geometry)
        assert FACE_BUDGET[0] <= len(geometry.mesh.faces) <= FACE_BUDGET[1]


@pytest.mark.parametrize("object_id", ["mug", "banana", "bin", "spoon"])
def test_variant_sampling_is_deterministic(object_id):
    model = get_object(object_id)
    first = [model.sample_params(np.random.default_rng(7)) for _ in range(2)]
    assert first[0] == first[1]
    assert model.sample_params(np.random.default_rng(8)) != first[0]
    a, b = model.build(first[0]), model.build(first[1])
    np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)
    np.testing.assert_array_equal(a.face_labels, b.face_labels)


def test_params_are_validated():
    with pytest.raises(SchemaError, match="unknown parameter 'radius'"):
        build_object("mug", {"radius": 0.04})
    with pytest.raises(SchemaError, match="outside"):
        build_object("mug", {"height": 2.0})
    partial = build_object("mug", {"height": 0.11})
    assert partial.extents[2] == pytest.approx(0.11)
    assert partial.params["outer_diameter"] == get_object("mug").default_params()["outer_diameter"]


# ----------------------------------------------------------------------------------------------
# geometry helpers, caching, serialisation
# ----------------------------------------------------------------------------------------------
def test_part_helpers():
    geometry = build_object("bottle")
    masks = [geometry.part_mask(n) for n in geometry.part_names]
    assert np.all(np.sum(masks, axis=0) == 1)
    cap = geometry.part_submesh("cap")
    assert len(cap.faces) == masks[geometry.part_index("cap")].sum()
    assert cap.bounds[1, 2] == pytest.approx(geometry.mesh.bounds[1, 2])
    assert sum(geometry.part_areas().values()) == pytest.approx(geometry.mesh.area)
    vertex_labels = geometry.vertex_labels()
    assert vertex_labels.shape == (len(geometry.mesh.vertices),)
    assert set(np.unique(vertex_labels)) == {0, 1, 2}
    with pytest.raises(SchemaError, match="unknown part"):
        geometry.part_mask("handle")


def test_build_cache_returns_independent_copies():
    first = build_object("can")
    first.mesh.apply_translation((1.0, 0, 0))
    second = build_object("can")
    assert second.mesh.bounds[0, 2] == 0.0
    np.testing.assert_allclose((second.mesh.bounds[0, :2] + second.mesh.bounds[1, :2]) / 2, 0,
                               atol=1e-9)
    with pytest.raises(ValueError):
        second.face_labels[0] = 1  # labels are read-only


def test_arrays_round_trip_through_npz(tmp_path):
    geometry = build_object("mug")
    np.savez(tmp_path / "mug.npz", **geometry.to_arrays())
    with np.load(tmp_path / "mug.npz", allow_pickle=False) as data:
        loaded = ObjectGeometry.from_arrays(dict(data))
    np.testing.assert_array_equal(loaded.mesh.faces, geometry.mesh.faces)
    np.testing.assert_array_equal(loaded.face_labels, geometry.face_labels)
    assert loaded.part_names == geometry.part_names
    assert dict(loaded.params) == dict(geometry.params)
    np.testing.assert_array_equal(loaded.anchors["cavity_floor"], geometry.anchors["cavity_floor"])
    assert loaded.mass_kg == pytest.approx(geometry.mass_kg)


def test_revolve_rejects_a_self_crossing_profile():
    profile = Profile(0.0, 0.0).line_to(0.02, 0.0, 0).line_to(0.01, 0.02, 0)
    profile.line_to(0.02, 0.02, 0).line_to(0.005, -0.01, 0).line_to(0.0, 0.01, 0)
    with pytest.raises(MeshError, match="cross"):
        revolve(profile, sections=16)


# ----------------------------------------------------------------------------------------------
# metadata
# ----------------------------------------------------------------------------------------------
def test_metadata_is_complete_and_consistent():
    upright = {"mug", "cup", "bottle", "can", "bowl", "plate", "tray", "bin", "jar"}
    for object_id in OBJECT_IDS:
        model = get_object(object_id)
        meta = model.metadata()
        assert meta["category"] in CATEGORIES
        assert len(model.color_rgba) == 4 and all(0 <= c <= 1 for c in model.color_rgba)
        assert model.density_kg_m3 > 0 and model.density_note
        assert model.keep_upright == (object_id in upright)
        assert model.receptacle == (object_id in CONTAINERS)
        assert set(model.grasp_parts) <= set(model.part_names) and model.grasp_parts
        for synonym in model.synonyms:  # a synonym never names another library object
            assert synonym not in EXPECTED_IDS - {object_id}
        assert OBJECTS.metadata(object_id)["category"] == model.category
    assert get_object("plate").placement_relations == ("on",)
    assert get_object("bowl").placement_relations == ("in",)


# ----------------------------------------------------------------------------------------------
# user meshes
# ----------------------------------------------------------------------------------------------
def _write_box_obj(path: Path, extents=(0.06, 0.04, 0.02), offset=(0.5, -0.2, 0.3)) -> None:
    box = trimesh.creation.box(extents)
    box.apply_translation(offset)
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in box.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in box.faces]
    path.write_text("\n".join(lines) + "\n")


def test_user_mesh_in_memory_goes_through_the_same_interface():
    box = trimesh.creation.box((0.06, 0.04, 0.02))
    box.apply_translation((0.5, -0.2, 0.3))
    model = user_object_from_mesh(box, object_id="my_box", mass_kg=0.048, up_axis="+y")
    geometry = model.build()
    _assert_valid_solid(geometry)
    assert geometry.part_names == ("body",)
    np.testing.assert_allclose(sorted(geometry.extents), [0.02, 0.04, 0.06], atol=1e-9)
    assert geometry.extents[2] == pytest.approx(0.04)  # +y turned to +z
    assert geometry.mass_kg == pytest.approx(0.048)
    scaled = model.build({"scale": 1.1})
    assert scaled.extents[2] == pytest.approx(0.044)
    assert scaled.mesh.bounds[0, 2] == 0.0
    labels = (box.triangles_center[:, 0] > 0.5).astype(int)
    labelled = user_object_from_mesh(box, object_id="halves", face_labels=labels,
                                     part_names=("left", "right")).build()
    assert labelled.part_names == ("left", "right")
    assert labelled.part_mask("right").sum() == labels.sum()
    open_mesh = trimesh.Trimesh(box.vertices, box.faces[:-1])
    with pytest.raises(MeshError, match="not a closed volume"):
        user_object_from_mesh(open_mesh, object_id="broken")


def test_user_obj_file_loads_through_the_same_interface(tmp_path):
    _mesh_io_or_skip()
    path = tmp_path / "box.obj"
    _write_box_obj(path)
    model = load_user_object(path, density_kg_m3=500.0)
    assert model.object_id == f"mesh:{path}"
    geometry = model.build()
    _assert_valid_solid(geometry)
    np.testing.assert_allclose(geometry.extents, [0.06, 0.04, 0.02], atol=1e-6)
    assert geometry.mass_kg == pytest.approx(0.06 * 0.04 * 0.02 * 500.0, rel=1e-6)
    via_id = build_object(f"mesh:{path}")
    np.testing.assert_allclose(via_id.mesh.bounds, geometry.mesh.bounds)
    raw = trimesh.load(path, force="mesh", process=False)
    labels = (raw.triangles_center[:, 2] > 0.3).astype(int)
    labelled = load_user_object(path, part_labels=labels, part_names=("bottom", "top")).build()
    top = labelled.mesh.triangles_center[labelled.part_mask("top")]
    assert len(top) > 0 and np.all(top[:, 2] > 0.01 - 1e-9)


# PROVENANCE.md of the YCB folder: extents (m) and volume after merging vertices (cm^3)
YCB_TABLE = {
    "YcbBanana.obj": ((0.196, 0.079, 0.038), 171.4),
    "YcbCrackerBox.obj": ((0.072, 0.164, 0.213), 2172.7),
    "YcbFoamBrick.obj": ((0.075, 0.090, 0.054), 184.9),
    "YcbGelatinBox.obj": ((0.072, 0.067, 0.089), 173.0),
    "YcbMasterChefCan.obj": ((0.102, 0.102, 0.140), 1053.9),
    "YcbMustardBottle.obj": ((0.096, 0.058, 0.192), 611.7),
    "YcbPottedMeatCan.obj": ((0.101, 0.090, 0.084), 353.9),
    "YcbPowerDrill.obj": ((0.163, 0.123, 0.187), 580.0),
    "YcbScissors.obj": ((0.204, 0.087, 0.020), 46.6),
    "YcbTomatoSoupCan.obj": ((0.068, 0.068, 0.102), 319.2),
}


def test_ycb_banana_loads_through_the_same_interface(ycb_dir):
    _mesh_io_or_skip()
    model = load_user_object(ycb_dir / "YcbBanana.obj", object_id="ycb_banana", mass_kg=0.066)
    geometry = model.build()
    _assert_valid_solid(geometry)
    assert geometry.part_names == ("body",)
    np.testing.assert_allclose(geometry.extents, [0.196, 0.079, 0.038], atol=0.003)
    assert geometry.volume_m3 * 1e6 == pytest.approx(171.4, rel=0.05)
    assert geometry.mass_kg == pytest.approx(0.066)


@pytest.mark.parametrize("name", sorted(YCB_TABLE))
def test_every_ycb_scan_loads_as_a_canonical_solid(ycb_dir, name):
    if not (ycb_dir / name).is_file():
        pytest.skip(f"{name} not present in {ycb_dir}")
    _mesh_io_or_skip()
    extents, volume_cm3 = YCB_TABLE[name]
    geometry = build_object(f"mesh:{ycb_dir / name}")
    assert geometry.mesh.is_watertight and geometry.mesh.is_volume
    assert geometry.mesh.bounds[0, 2] == 0.0
    np.testing.assert_allclose(geometry.extents, extents, atol=0.003)
    assert geometry.volume_m3 * 1e6 == pytest.approx(volume_cm3, rel=0.02)


def test_user_mesh_may_have_several_bodies():
    first = trimesh.creation.box((0.02, 0.02, 0.02))
    second = trimesh.creation.box((0.02, 0.02, 0.02))
    second.apply_translation((0.05, 0, 0.01))
    pair = trimesh.util.concatenate([first, second])
    geometry = user_object_from_mesh(pair, object_id="pair").build()
    assert geometry.mesh.body_count == 2
    assert geometry.mesh.bounds[0, 2] == 0.0
    assert all(get_object(object_id).single_body for object_id in OBJECT_IDS)
