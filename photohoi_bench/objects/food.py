"""Fruit: banana, apple, orange (solid, at the density of the whole fruit).

Apple and orange are revolved profiles labelled by profile segment. The banana is a tube swept
along a circular arc with a ridged (five-sided) section; its labels come from the station the
faces were swept between (tip, body, stem).
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.objects._solid import Profile, revolve, tube
from photohoi_bench.objects.model import ObjectModel, ParamSpace, ParamSpec, RawShape

# ----------------------------------------------------------------------------------------------
# banana
# ----------------------------------------------------------------------------------------------
BANANA_PARTS = ("body", "stem", "tip")


def build_banana(p) -> RawShape:
    """A curved banana lying on its side: the curve in the xy plane, concave towards +y, stem
    end towards +x. Tip = the blossom end (first 7 % of the length); stem = the stalk."""
    body_l, stem_l, tip_l = range(3)
    length, r_max, bend = p["length"], p["diameter"] / 2, p["bend"]
    stem_start = 1.0 - p["stem_length"] / length
    r_stem = 0.28 * r_max
    body_stations, stem_stations, ring = 40, 5, 20
    v = 0.5 * (1.0 - np.cos(np.pi * np.arange(1, body_stations + 1) / body_stations))
    u = np.concatenate([v * stem_start,
                        stem_start + (1 - stem_start) * np.arange(1, stem_stations + 1)
                        / stem_stations])
    # plump middle, rounded blossom end (r ~ sqrt(u) at u -> 0), tapering into the stalk
    radius = r_max * np.sqrt(np.clip(1.0 - np.abs(2.0 * np.minimum(u / stem_start, 1) - 1) ** 4,
                                     0.0, 1.0))
    radius = np.where(u / stem_start > 0.5, np.maximum(radius, r_stem), radius)
    radius[u > stem_start] = r_stem * np.linspace(1.0, 1.15, stem_stations)  # the cut end flares
    centre_radius = length / bend

    def centreline(s: np.ndarray) -> np.ndarray:
        angle = -bend / 2 + bend * s
        return np.column_stack([centre_radius * np.sin(angle),
                                centre_radius * (1 - np.cos(angle)), np.zeros_like(s)])

    angle = -bend / 2 + bend * u
    centres = centreline(u)
    normals = np.column_stack([-np.sin(angle), np.cos(angle), np.zeros_like(u)])
    binormals = np.tile([0.0, 0.0, 1.0], (len(u), 1))
    phi = 2.0 * np.pi * np.arange(ring) / ring
    # five soft ridges, with a flat (a valley) facing down so it lies on a face
    ridges = 1.0 + 0.05 * np.cos(5.0 * (phi - (-np.pi / 2 - np.pi / 5)))
    labels = np.where(u < 0.07, tip_l, np.where(u > stem_start, stem_l, body_l))
    solid = tube(centres, normals, binormals, radius[:, None] * ridges[None, :], labels,
                 centreline(np.array([0.0]))[0], end_cap_label=stem_l)
    return RawShape(solid, {})


BANANA = ObjectModel(
    object_id="banana", display_name="banana", category="food", part_names=BANANA_PARTS,
    builder=build_banana,
    param_space=ParamSpace((
        # a medium banana is 18-20 cm long along its curve and 3.5-4 cm thick (YCB banana:
        # 19.6 x 7.9 x 3.8 cm bounding box)
        ParamSpec("length", 0.190, 0.150, 0.230, "m", "length along the curved centreline"),
        ParamSpec("diameter", 0.038, 0.031, 0.044, "m", "thickness at the middle"),
        ParamSpec("bend", 1.20, 0.60, 1.60, "rad", "angle the centreline turns, tip to stem"),
        ParamSpec("stem_length", 0.025, 0.015, 0.035, "m", "length of the stalk"),
    )),
    density_kg_m3=950.0, density_is_effective=False,
    density_note="whole banana with peel (about 0.95 g/cm^3); a medium banana is 120-200 g",
    color_rgba=(0.95, 0.82, 0.20, 1.0), synonyms=("ripe banana",),
    grasp_parts=("body",), part_colors_rgba=(("stem", (0.45, 0.40, 0.15, 1.0)),
                                              ("tip", (0.30, 0.25, 0.10, 1.0))),
    frame_note="long axis along x, stem end at +x, lying on its side, curve concave to +y",
    description="curved banana with a stalk",
)


# ----------------------------------------------------------------------------------------------
# apple
# ----------------------------------------------------------------------------------------------
APPLE_PARTS = ("body", "stem")


def build_apple(p) -> RawShape:
    """An apple with dimples at both poles and a stem standing up along +z."""
    body_l, stem_l = range(2)
    radius = p["diameter"] / 2
    half_h = radius * p["height_ratio"]
    dimple, stem_r, stem_len = p["dimple_depth"], 0.0018, p["stem_length"]
    t = np.linspace(0.0, np.pi, 36)
    r = radius * np.sin(t) * (1.0 + 0.06 * -np.cos(t))  # a little wider at the shoulders
    z = (-half_h * np.cos(t) + 0.6 * dimple * np.exp(-(t / 0.45) ** 2)
         - dimple * np.exp(-((np.pi - t) / 0.5) ** 2))
    keep = (t < np.pi / 2) | (r > stem_r * 1.6)  # stop the body where the stem cavity begins
    r, z = r[keep], z[keep]
    top_z = half_h - dimple  # floor of the top dimple
    profile = Profile(0.0, z[0]).points_to(np.column_stack([r[1:], z[1:]]), body_l)
    profile.line_to(stem_r, top_z, body_l)
    profile.line_to(stem_r, top_z + stem_len, stem_l, pieces=3)
    profile.line_to(0.0, top_z + stem_len, stem_l)
    return RawShape(revolve(profile, sections=40), {})


APPLE = ObjectModel(
    object_id="apple", display_name="apple", category="food", part_names=APPLE_PARTS,
    builder=build_apple,
    param_space=ParamSpace((
        # a medium apple is 7-8 cm across and about 180 g (USDA: medium apple 182 g)
        ParamSpec("diameter", 0.076, 0.065, 0.090, "m", "widest diameter"),
        ParamSpec("height_ratio", 0.90, 0.80, 1.00, "1", "height / diameter"),
        ParamSpec("dimple_depth", 0.008, 0.005, 0.012, "m", "depth of the stem dimple"),
        ParamSpec("stem_length", 0.020, 0.012, 0.028, "m", "stem length above the dimple floor"),
    )),
    density_kg_m3=820.0, density_is_effective=False,
    density_note="whole apple (0.75-0.85 g/cm^3: apples float)",
    color_rgba=(0.78, 0.10, 0.12, 1.0), synonyms=("red apple", "green apple"),
    grasp_parts=("body",), part_colors_rgba=(("stem", (0.35, 0.22, 0.10, 1.0)),),
    frame_note="axis z, stem up; rotationally symmetric",
    description="apple with a stem",
)


# ----------------------------------------------------------------------------------------------
# orange
# ----------------------------------------------------------------------------------------------
ORANGE_PARTS = ("body", "stem_end")


def build_orange(p) -> RawShape:
    """A slightly oblate orange with a small flattened spot underneath (so it stands, as a real
    one settles on its peel); stem_end = the cap within about 9 degrees of the top."""
    body_l, stem_l = range(2)
    radius = p["diameter"] / 2
    half_h = radius * p["oblateness"]
    flat_r = p["flat_radius"]
    t0 = np.arcsin(flat_r / radius)
    t = np.linspace(t0, np.pi, 34)
    profile = Profile(0.0, -half_h * np.cos(t0))
    profile.line_to(flat_r, -half_h * np.cos(t0), body_l, pieces=2)
    for ti in t[1:]:
        profile.points_to([(radius * np.sin(ti), -half_h * np.cos(ti))],
                          stem_l if ti > np.pi - 0.16 else body_l)
    return RawShape(revolve(profile, sections=44), {})


ORANGE = ObjectModel(
    object_id="orange", display_name="orange", category="food", part_names=ORANGE_PARTS,
    builder=build_orange,
    param_space=ParamSpace((
        # a navel orange is 7-8 cm across and 140-200 g (USDA: large orange 184 g)
        ParamSpec("diameter", 0.075, 0.065, 0.090, "m", "diameter"),
        ParamSpec("oblateness", 0.95, 0.88, 1.00, "1", "height / diameter"),
        ParamSpec("flat_radius", 0.008, 0.004, 0.012, "m", "radius of the flat resting spot"),
    )),
    density_kg_m3=870.0, density_is_effective=False,
    density_note="whole orange with peel (about 0.85-0.9 g/cm^3: oranges float)",
    color_rgba=(0.95, 0.55, 0.10, 1.0), synonyms=("navel orange",),
    grasp_parts=("body",), part_colors_rgba=(("stem_end", (0.40, 0.50, 0.15, 1.0)),),
    frame_note="axis z, stem end up; rotationally symmetric",
    description="orange",
)

MODELS = (BANANA, APPLE, ORANGE)
