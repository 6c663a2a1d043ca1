"""Utensils: knife, spoon, spatula, lying flat with the long axis along x, working end at +x.

Each is a union (manifold3d) of convex hulls (handle, blade, neck) and, for the spoon, a hollow
half-ellipsoid bowl. Labels are set per piece and carried through the booleans as face ids, so
each face keeps the label of the piece whose surface it came from.
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.objects._solid import (
    box, convex_hull, difference, ellipsoid, hull_of_sections, intersection, rounded_frustum,
    union,
)
from photohoi_bench.objects.model import ObjectModel, ParamSpace, ParamSpec, RawShape

_STAINLESS = 7900.0  # kg/m^3, 18/8 stainless steel cutlery
_NYLON = 1150.0  # kg/m^3, nylon (PA66) kitchen tools


def _rounded_end_stations(x_end: float, half_w: float, half_t: float, z: float,
                          pieces: int = 5) -> list:
    """Hull stations rounding a flat handle's end into a half disc (in plan) ending at x_end."""
    stations = []
    for beta in np.linspace(0.0, np.pi / 2, pieces + 1)[1:]:
        stations.append(((x_end + half_w * (1 - np.cos(beta)), 0.0, z), half_w * np.sin(beta),
                         half_t))
    return stations


# ----------------------------------------------------------------------------------------------
# knife
# ----------------------------------------------------------------------------------------------
KNIFE_PARTS = ("handle", "blade")


def build_knife(p) -> RawShape:
    """Kitchen utility knife lying on its side: blade in the xy plane, tip at +x, edge
    towards -y, spine in line with the upper side of the handle."""
    handle_l, blade_l = range(2)
    length = p["length"]
    handle_len = length * p["handle_ratio"]
    half_w, half_t = p["handle_width"] / 2, p["handle_thickness"] / 2
    blade_w, blade_t = p["blade_width"], p["blade_thickness"]
    # handle: a plump convex grip, narrower at the butt and towards the bolster
    fractions = np.array([0.0, 0.03, 0.10, 0.30, 0.60, 0.90, 1.0])
    scale = np.array([0.55, 0.80, 0.95, 1.0, 1.0, 0.92, 0.88])
    handle = hull_of_sections([((f * handle_len, 0.0, 0.0), half_w * s, half_t * s)
                               for f, s in zip(fractions, scale)], segments=36, label=handle_l)
    # blade: straight spine, edge sweeping up to the tip (a convex plan), bevelled section
    x0 = handle_len - 0.012  # the tang runs into the handle
    spine_y = 0.35 * p["handle_width"]
    edge_y0 = spine_y - blade_w
    s = np.linspace(0.0, 1.0, 40)
    edge = np.column_stack([x0 + (length - x0) * s, edge_y0 + blade_w * s**3])
    plan = np.vstack([[[x0, spine_y]], edge])
    half_thick = blade_t / 2 * (0.3 + 0.7 * (plan[:, 1] - edge_y0) / blade_w)
    blade = convex_hull(np.vstack([np.column_stack([plan, half_thick]),
                                   np.column_stack([plan, -half_thick])]), label=blade_l)
    return RawShape(union(handle, blade), {"tip": (length, spine_y, 0.0)})


KNIFE = ObjectModel(
    object_id="knife", display_name="knife", category="utensil", part_names=KNIFE_PARTS,
    builder=build_knife,
    param_space=ParamSpace((
        # a kitchen utility knife: about 22 cm overall with a 12 cm blade
        ParamSpec("length", 0.220, 0.180, 0.300, "m", "overall length"),
        ParamSpec("handle_ratio", 0.45, 0.38, 0.52, "1", "handle length / overall length"),
        ParamSpec("blade_width", 0.022, 0.016, 0.035, "m", "blade height at the heel"),
        ParamSpec("blade_thickness", 0.0022, 0.0015, 0.0030, "m", "blade thickness at the spine"),
        ParamSpec("handle_width", 0.022, 0.018, 0.028, "m", "handle height (y, lying flat)"),
        ParamSpec("handle_thickness", 0.014, 0.011, 0.018, "m", "handle thickness (z)"),
    )),
    density_kg_m3=1900.0, density_is_effective=True,
    density_note="effective: steel blade (7.85 g/cm^3) and polymer handle (1.2 g/cm^3) over "
                 "the whole volume; a 22 cm utility knife is about 50-100 g",
    color_rgba=(0.12, 0.12, 0.12, 1.0), synonyms=("kitchen knife", "table knife", "utility knife"),
    grasp_parts=("handle",), part_colors_rgba=(("blade", (0.78, 0.79, 0.80, 1.0)),),
    frame_note="long axis along x, tip at +x, blade flat in the xy plane, edge towards -y",
    description="kitchen knife lying on its side",
)


# ----------------------------------------------------------------------------------------------
# spoon
# ----------------------------------------------------------------------------------------------
SPOON_PARTS = ("handle", "bowl")


def build_spoon(p) -> RawShape:
    """Table spoon, bowl up at +x: a hollow half-ellipsoid bowl and a flat handle sloping from
    the bowl's rim down to the table, so it rests on the bowl and the handle end."""
    handle_l, bowl_l = range(2)
    length, thick = p["length"], p["thickness"]
    a, b, c = p["bowl_length"] / 2, p["bowl_width"] / 2, p["bowl_depth"]
    x_bowl = length - a
    outer = ellipsoid((x_bowl, 0, c), (a, b, c), subdivisions=3, label=bowl_l)
    inner = ellipsoid((x_bowl, 0, c), (a - thick, b - thick, c - thick), subdivisions=3,
                      label=bowl_l)
    lower = intersection(outer, box((-1, -1, -1), (1, 1, c), label=bowl_l))
    half_w, half_t = p["handle_width"] / 2, thick / 2
    neck_x = x_bowl - a + thick
    stations = [((neck_x, 0.0, c - half_t), 0.3 * half_w, half_t),
                ((neck_x - 0.03, 0.0, c - half_t - 0.3 * (c - thick)), 0.42 * half_w, half_t)]
    stations += _rounded_end_stations(0.0, half_w, half_t, half_t)
    handle = hull_of_sections(stations, segments=12, label=handle_l)
    anchors = {"bowl_floor": (x_bowl, 0, thick)}
    return RawShape(difference(union(lower, handle), inner), anchors)


SPOON = ObjectModel(
    object_id="spoon", display_name="spoon", category="utensil", part_names=SPOON_PARTS,
    builder=build_spoon,
    param_space=ParamSpace((
        # a stainless table spoon: about 18.5 cm, bowl 6 x 4.2 cm, 40-60 g
        ParamSpec("length", 0.185, 0.150, 0.210, "m", "overall length"),
        ParamSpec("bowl_length", 0.060, 0.048, 0.070, "m", "bowl length (x)"),
        ParamSpec("bowl_width", 0.042, 0.034, 0.048, "m", "bowl width (y)"),
        ParamSpec("bowl_depth", 0.011, 0.008, 0.014, "m", "bowl depth (outer)"),
        ParamSpec("thickness", 0.0018, 0.0015, 0.0025, "m", "metal thickness"),
        ParamSpec("handle_width", 0.013, 0.010, 0.016, "m", "width at the handle end"),
    )),
    density_kg_m3=_STAINLESS, density_is_effective=False,
    density_note="stainless steel",
    color_rgba=(0.78, 0.79, 0.80, 1.0), synonyms=("tablespoon", "soup spoon", "dessert spoon"),
    grasp_parts=("handle",),
    frame_note="long axis along x, bowl at +x opening up",
    description="stainless steel table spoon",
)


# ----------------------------------------------------------------------------------------------
# spatula (turner)
# ----------------------------------------------------------------------------------------------
SPATULA_PARTS = ("handle", "blade", "neck")


def build_spatula(p) -> RawShape:
    """Kitchen turner: the flat blade lies on the table at +x, a neck rises to the handle, whose
    end comes back down to the table."""
    handle_l, blade_l, neck_l = range(3)
    length, blade_len, blade_w, blade_t = (p["length"], p["blade_length"], p["blade_width"],
                                           p["blade_thickness"])
    lift, half_w, half_t = p["lift"], p["handle_width"] / 2, p["handle_thickness"] / 2
    neck_len = 0.05
    x_blade = length - blade_len
    blade = rounded_frustum((blade_len / 2, blade_w / 2), (blade_len / 2, blade_w / 2), 0.0,
                            blade_t, 0.012, 0.012, corner_segments=12, label=blade_l)
    blade = blade.translated((x_blade + blade_len / 2, 0, 0))
    x_neck = x_blade - neck_len
    neck = hull_of_sections([((x_blade + 0.012, 0, blade_t / 2), 0.011, blade_t / 2),
                             ((x_neck, 0, lift), 0.009, 0.004)], segments=12, label=neck_l)
    stations = [((x_neck + 0.006, 0, lift), 0.8 * half_w, 0.8 * half_t),
                ((x_neck - 0.02, 0, lift - 0.1 * (lift - half_t)), half_w, half_t)]
    stations += _rounded_end_stations(0.0, half_w, half_t, half_t)
    handle = hull_of_sections(stations, segments=20, label=handle_l)
    return RawShape(union(blade, neck, handle), {})


SPATULA = ObjectModel(
    object_id="spatula", display_name="spatula", category="utensil", part_names=SPATULA_PARTS,
    builder=build_spatula,
    param_space=ParamSpace((
        # a nylon kitchen turner: about 30 cm overall, blade 8.5 x 7 cm
        ParamSpec("length", 0.300, 0.260, 0.350, "m", "overall length"),
        ParamSpec("blade_length", 0.085, 0.070, 0.110, "m", "blade length (x)"),
        ParamSpec("blade_width", 0.070, 0.055, 0.090, "m", "blade width (y)"),
        ParamSpec("blade_thickness", 0.003, 0.0025, 0.004, "m", "blade thickness"),
        ParamSpec("lift", 0.030, 0.020, 0.045, "m", "height the neck rises to"),
        ParamSpec("handle_width", 0.024, 0.020, 0.030, "m", "handle width (y)"),
        ParamSpec("handle_thickness", 0.013, 0.010, 0.016, "m", "handle thickness (z)"),
    )),
    density_kg_m3=_NYLON, density_is_effective=False,
    density_note="nylon (PA66); a nylon turner is about 50-110 g",
    color_rgba=(0.10, 0.10, 0.10, 1.0), synonyms=("turner", "kitchen spatula", "flipper"),
    grasp_parts=("handle",),
    frame_note="long axis along x, blade flat on the table at +x",
    description="nylon kitchen turner",
)

MODELS = (KNIFE, SPOON, SPATULA)
