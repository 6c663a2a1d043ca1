"""Open containers and tableware: mug, cup, bowl, plate, tray, bin.

All are hollow with real walls: an open top and a cavity (a point just above the inner floor is
outside the solid). Round ones are one revolved wall cross-section (watertight by
construction); labels come from the profile segment each face was swept from. Rectangular ones
are convex hulls combined with manifold3d booleans; their labels are set on each piece by a
face-normal rule and carried through the boolean as face ids.
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.objects._solid import (
    Profile, box, difference, intersection, offset_polyline, revolve, rotation_about,
    rounded_frustum, union,
)
from photohoi_bench.objects.model import ObjectModel, ParamSpace, ParamSpec, RawShape

_CERAMIC = 2300.0  # kg/m^3, glazed stoneware / porcelain tableware (about 2.2-2.4 g/cm^3)
_POLYPROPYLENE = 905.0  # kg/m^3, PP (0.90-0.91 g/cm^3), the usual plastic of tumblers and bins


def _rim_arc(profile: Profile, r_inner: float, r_outer: float, z_center: float, label: int,
             pieces: int = 8) -> None:
    """Round the top of a wall: a half circle from the inner to the outer wall face."""
    radius = (r_outer - r_inner) / 2.0
    profile.arc((r_inner + radius, z_center), radius, 180.0, 0.0, label, pieces)


# ----------------------------------------------------------------------------------------------
# mug
# ----------------------------------------------------------------------------------------------
MUG_PARTS = ("body", "handle", "rim")


def build_mug(p) -> RawShape:
    """Ceramic mug, handle along +x. Rim = the rounded lip and the top 5 mm of both wall faces."""
    body_l, handle_l, rim_l = range(3)
    radius, height = p["outer_diameter"] / 2.0, p["height"]
    wall, base = p["wall_thickness"], p["base_thickness"]
    fillet_out, fillet_in, band = min(0.004, 0.1 * radius), 0.003, 0.005
    lip_z = height - wall / 2.0
    profile = Profile(0.0, base)
    profile.line_to(radius - wall - fillet_in, base, body_l, pieces=2)
    profile.arc((radius - wall - fillet_in, base + fillet_in), fillet_in, -90.0, 0.0, body_l, 3)
    profile.line_to(radius - wall, lip_z - band, body_l, pieces=5)
    profile.line_to(radius - wall, lip_z, rim_l)
    _rim_arc(profile, radius - wall, radius, lip_z, rim_l)
    profile.line_to(radius, lip_z - band, rim_l)
    profile.line_to(radius, fillet_out, body_l, pieces=5)
    profile.arc((radius - fillet_out, fillet_out), fillet_out, 0.0, -90.0, body_l, 3)
    profile.line_to(0.0, 0.0, body_l, pieces=2)
    cup = revolve(profile, sections=48)

    # handle: a torus of elliptical section in the xz plane, clipped at mid-wall so that it is
    # fused into the wall and never reaches into the cavity
    thick, width = p["handle_thickness"], p["handle_width"]
    span = min(p["handle_span"], height - 0.02)
    centre_radius = (span - thick) / 2.0
    phi = np.linspace(0.0, 2.0 * np.pi, 20, endpoint=False)
    section = Profile(centre_radius + thick / 2.0, 0.0).points_to(
        np.column_stack([centre_radius + thick / 2.0 * np.cos(phi[1:]),
                         width / 2.0 * np.sin(phi[1:])]), handle_l)
    torus = revolve(section, sections=36, closed_loop=True, loop_label=handle_l)
    x_centre = radius + p["handle_reach"] - centre_radius - thick / 2.0
    z_centre = height - 0.01 - span / 2.0
    torus = torus.transformed(rotation_about("x", np.pi / 2.0)).translated((x_centre, 0, z_centre))
    handle = intersection(torus, box((radius - wall / 2.0, -1, -1), (1, 1, 1), handle_l))
    # the handle shifts the xy bounding-box centre, so the body axis is an anchor of its own
    anchors = {"cavity_floor": (0, 0, base), "rim_top": (0, 0, height),
               "wall_interior": (-(radius - wall / 2.0), 0, height / 2.0),
               "axis_base": (0, 0, 0)}
    return RawShape(union(cup, handle), anchors)


MUG = ObjectModel(
    object_id="mug", display_name="mug", category="container", part_names=MUG_PARTS,
    builder=build_mug,
    param_space=ParamSpace((
        # an 11 oz (325 ml) ceramic coffee mug is about 8-8.5 cm across and 9.5 cm tall
        ParamSpec("outer_diameter", 0.082, 0.070, 0.095, "m", "outer diameter of the body"),
        ParamSpec("height", 0.095, 0.080, 0.115, "m", "overall height"),
        ParamSpec("wall_thickness", 0.0045, 0.0035, 0.006, "m", "side wall thickness"),
        ParamSpec("base_thickness", 0.008, 0.006, 0.011, "m", "bottom thickness"),
        ParamSpec("handle_span", 0.060, 0.045, 0.070, "m", "vertical outer extent of the handle"),
        ParamSpec("handle_reach", 0.030, 0.024, 0.036, "m", "how far the handle sticks out"),
        ParamSpec("handle_thickness", 0.011, 0.009, 0.013, "m", "handle section, radial"),
        ParamSpec("handle_width", 0.014, 0.011, 0.018, "m", "handle section, along y"),
    )),
    density_kg_m3=_CERAMIC, density_is_effective=False,
    density_note="ceramic (stoneware) walls; empty mug about 0.3-0.4 kg",
    color_rgba=(0.93, 0.93, 0.90, 1.0), synonyms=("coffee mug", "tea mug", "ceramic mug"),
    receptacle=True, placement_relations=("in",), keep_upright=True,
    grasp_parts=("handle", "body"),
    frame_note="body axis vertical through anchors['axis_base'] (the handle shifts it to -x "
               "of the centred footprint); handle along +x; open top at z = height",
    description="ceramic mug with a D-shaped handle",
)


# ----------------------------------------------------------------------------------------------
# cup (plastic tumbler, no handle)
# ----------------------------------------------------------------------------------------------
CUP_PARTS = ("body", "rim")


def build_cup(p) -> RawShape:
    """Tapered plastic tumbler. Rim = the rounded lip and the top 4 mm of both wall faces."""
    body_l, rim_l = range(2)
    r_top, r_bottom, height = p["top_diameter"] / 2, p["bottom_diameter"] / 2, p["height"]
    slope = (r_top - r_bottom) / height
    wall = p["wall_thickness"] * np.sqrt(1.0 + slope**2)  # horizontal thickness for a normal one
    base, band, fillet = p["base_thickness"], 0.004, 0.002
    lip_z = height - wall / 2.0

    def r_out(z: float) -> float:
        return r_bottom + slope * z

    profile = Profile(0.0, base)
    profile.line_to(r_out(base) - wall, base, body_l, pieces=3)
    profile.line_to(r_out(lip_z - band) - wall, lip_z - band, body_l, pieces=6)
    profile.line_to(r_out(lip_z) - wall, lip_z, rim_l)
    _rim_arc(profile, r_out(lip_z) - wall, r_out(lip_z), lip_z, rim_l, pieces=6)
    profile.line_to(r_out(lip_z - band), lip_z - band, rim_l)
    profile.line_to(r_out(fillet), fillet, body_l, pieces=6)
    profile.arc((r_out(fillet) - fillet, fillet), fillet, 0.0, -90.0, body_l, 3)
    profile.line_to(0.0, 0.0, body_l, pieces=3)
    anchors = {"cavity_floor": (0, 0, base), "rim_top": (0, 0, height),
               "wall_interior": (-(r_out(height / 2) - wall / 2), 0, height / 2)}
    return RawShape(revolve(profile, sections=48), anchors)


CUP = ObjectModel(
    object_id="cup", display_name="cup", category="container", part_names=CUP_PARTS,
    builder=build_cup,
    param_space=ParamSpace((
        # a reusable 300 ml plastic tumbler: about 8 cm across the top, 5.5 cm base, 10 cm tall
        ParamSpec("top_diameter", 0.080, 0.070, 0.092, "m", "outer diameter at the rim"),
        ParamSpec("bottom_diameter", 0.056, 0.048, 0.066, "m", "outer diameter at the base"),
        ParamSpec("height", 0.100, 0.085, 0.130, "m", "overall height"),
        ParamSpec("wall_thickness", 0.002, 0.0015, 0.003, "m", "wall thickness"),
        ParamSpec("base_thickness", 0.003, 0.0025, 0.005, "m", "bottom thickness"),
    )),
    density_kg_m3=_POLYPROPYLENE, density_is_effective=False,
    density_note="polypropylene walls; an empty reusable tumbler is about 30-80 g",
    color_rgba=(0.35, 0.65, 0.90, 0.85), synonyms=("tumbler", "drinking cup", "plastic cup"),
    receptacle=True, placement_relations=("in",), keep_upright=True, grasp_parts=("body",),
    frame_note="axis of revolution = z; open top at z = height; rotationally symmetric",
    description="tapered plastic drinking cup without a handle",
)


# ----------------------------------------------------------------------------------------------
# bowl
# ----------------------------------------------------------------------------------------------
BOWL_PARTS = ("body", "rim", "base")


def build_bowl(p) -> RawShape:
    """Ceramic bowl on a foot ring. Rim = rounded lip; base = foot ring and underside."""
    body_l, rim_l, base_l = range(3)
    radius, height, wall = p["rim_diameter"] / 2, p["height"], p["wall_thickness"]
    foot_r = radius * p["foot_ratio"]
    foot_h, foot_w, recess = 0.006, 0.005, 0.003
    lip_z = height - wall / 2.0
    # outer wall: a quarter ellipse from the foot (horizontal tangent) to the rim (vertical)
    theta = np.linspace(0.0, np.pi / 2, 14)
    outer = np.column_stack([foot_r + (radius - foot_r) * np.sin(theta),
                             foot_h + (lip_z - foot_h) * (1.0 - np.cos(theta))])
    inner = offset_polyline(outer, wall)  # the curve runs outwards-up, so left is inside
    inner[-1, 0] = radius - wall  # the lip sits on a horizontal chord of the wall
    inner[-1, 1] = lip_z
    profile = Profile(0.0, inner[0, 1])
    profile.line_to(inner[0, 0], inner[0, 1], body_l, pieces=4)
    profile.points_to(inner[1:], body_l)
    _rim_arc(profile, radius - wall, radius, lip_z, rim_l)
    profile.points_to(outer[::-1][1:], body_l)
    profile.line_to(foot_r, 0.0, base_l)
    profile.line_to(foot_r - foot_w, 0.0, base_l)
    profile.line_to(foot_r - foot_w, recess, base_l)
    profile.line_to(0.0, recess, base_l, pieces=3)
    floor_z = float(inner[0, 1])
    mid = len(outer) // 2
    wall_point = (outer[mid] + inner[mid]) / 2.0
    anchors = {"cavity_floor": (0, 0, floor_z), "rim_top": (0, 0, height),
               "wall_interior": (-wall_point[0], 0, wall_point[1])}
    return RawShape(revolve(profile, sections=48), anchors)


BOWL = ObjectModel(
    object_id="bowl", display_name="bowl", category="container", part_names=BOWL_PARTS,
    builder=build_bowl,
    param_space=ParamSpace((
        # a cereal / soup bowl: 15-16 cm across, 6-7 cm tall
        ParamSpec("rim_diameter", 0.160, 0.120, 0.200, "m", "outer diameter at the rim"),
        ParamSpec("height", 0.065, 0.050, 0.090, "m", "overall height"),
        ParamSpec("wall_thickness", 0.0045, 0.0035, 0.0065, "m", "wall thickness (normal)"),
        ParamSpec("foot_ratio", 0.45, 0.38, 0.55, "1", "foot ring diameter / rim diameter"),
    )),
    density_kg_m3=_CERAMIC, density_is_effective=False,
    density_note="ceramic walls; a cereal bowl is about 0.25-0.45 kg",
    color_rgba=(0.90, 0.88, 0.82, 1.0), synonyms=("cereal bowl", "soup bowl"),
    receptacle=True, placement_relations=("in",), keep_upright=True,
    grasp_parts=("rim", "body"),
    frame_note="axis of revolution = z; open top at z = height; rotationally symmetric",
    description="ceramic bowl with a foot ring",
)


# ----------------------------------------------------------------------------------------------
# plate
# ----------------------------------------------------------------------------------------------
PLATE_PARTS = ("body", "rim", "base")


def build_plate(p) -> RawShape:
    """Dinner plate. Body = the flat well (top and underside); rim = the rising border and its
    edge; base = the foot ring."""
    body_l, rim_l, base_l = range(3)
    radius, height, thick = p["diameter"] / 2, p["height"], p["thickness"]
    well_r = radius * p["well_ratio"]
    foot_h, foot_w = 0.003, 0.004
    foot_r = 0.8 * well_r
    floor_z = foot_h + thick
    edge_r = radius - thick / 2.0
    # top surface of the border: a cosine rise from the well edge to the rim top
    s = np.linspace(0.0, 1.0, 10)
    border = np.column_stack([well_r + (edge_r - well_r) * s,
                              floor_z + (height - floor_z) * (1.0 - np.cos(np.pi * s)) / 2.0])
    under = border - np.array([0.0, thick])  # the plate's thickness, measured vertically
    profile = Profile(0.0, floor_z)
    profile.line_to(well_r, floor_z, body_l, pieces=4)
    profile.points_to(border[1:], rim_l)
    profile.arc((edge_r, height - thick / 2.0), thick / 2.0, 90.0, -90.0, rim_l, 6)
    profile.points_to(under[::-1][1:], rim_l)
    profile.line_to(foot_r + foot_w, foot_h, body_l, pieces=2)
    profile.line_to(foot_r + foot_w, 0.0, base_l)
    profile.line_to(foot_r, 0.0, base_l)
    profile.line_to(foot_r, foot_h, base_l)
    profile.line_to(0.0, foot_h, body_l, pieces=4)
    anchors = {"cavity_floor": (0, 0, floor_z), "rim_top": (0, 0, height),
               "wall_interior": (-(well_r / 2.0), 0, floor_z - thick / 2.0)}
    return RawShape(revolve(profile, sections=56), anchors)


PLATE = ObjectModel(
    object_id="plate", display_name="plate", category="tableware", part_names=PLATE_PARTS,
    builder=build_plate,
    param_space=ParamSpace((
        # a dinner plate: 26-27 cm across, about 2 cm tall
        ParamSpec("diameter", 0.260, 0.200, 0.300, "m", "outer diameter"),
        ParamSpec("height", 0.022, 0.016, 0.030, "m", "overall height"),
        ParamSpec("thickness", 0.0055, 0.0045, 0.007, "m", "thickness of the plate"),
        ParamSpec("well_ratio", 0.68, 0.55, 0.75, "1", "flat well diameter / plate diameter"),
    )),
    density_kg_m3=_CERAMIC, density_is_effective=False,
    density_note="ceramic; a 26 cm dinner plate is about 0.5-0.8 kg",
    color_rgba=(0.95, 0.95, 0.93, 1.0), synonyms=("dinner plate", "dish"),
    receptacle=True, placement_relations=("on",), keep_upright=True, grasp_parts=("rim",),
    frame_note="axis of revolution = z; the well top at anchors['cavity_floor']",
    description="ceramic dinner plate with a flat well, rising rim and foot ring",
)


# ----------------------------------------------------------------------------------------------
# tray
# ----------------------------------------------------------------------------------------------
TRAY_PARTS = ("base", "rim")


def _floor_rule(floor_label: int, other_label: int):
    """Label downward faces (outer bottom; a cavity's floor after subtraction) ``floor_label``."""
    def rule(normals: np.ndarray, centroids: np.ndarray) -> np.ndarray:
        return np.where(normals[:, 2] < -0.9, floor_label, other_label)
    return rule


def build_tray(p) -> RawShape:
    """Rectangular serving tray, long side along x. Base = bottom and inner floor; rim = the
    low walls and their top edge."""
    base_l, rim_l = range(2)
    hx, hy, height = p["length"] / 2, p["width"] / 2, p["height"]
    wall, base, flare, corner = p["wall_thickness"], p["base_thickness"], 0.008, p["corner_radius"]
    over = 0.01  # the cavity cutter pokes out of the top

    def half_at(z: float, inset: float) -> tuple[float, float]:
        shrink = flare * (1.0 - z / height) + inset  # walls lean outwards by `flare`
        return hx - shrink, hy - shrink

    outer = rounded_frustum(half_at(0, 0), half_at(height, 0), 0.0, height, corner, corner,
                            corner_segments=16).relabelled(_floor_rule(base_l, rim_l))
    cavity = rounded_frustum(half_at(base, wall), half_at(height + over, wall), base,
                             height + over, corner - wall, corner - wall,
                             corner_segments=16).relabelled(_floor_rule(base_l, rim_l))
    inner_x = half_at(height / 2, 0)[0] - wall / 2
    anchors = {"cavity_floor": (0, 0, base), "rim_top": (0, 0, height),
               "wall_interior": (-inner_x, 0, height / 2)}
    return RawShape(difference(outer, cavity), anchors)


TRAY = ObjectModel(
    object_id="tray", display_name="tray", category="tableware", part_names=TRAY_PARTS,
    builder=build_tray,
    param_space=ParamSpace((
        # a cafeteria / serving tray: about 36 x 27 cm with a 2-3 cm raised edge
        ParamSpec("length", 0.360, 0.280, 0.460, "m", "outer length (x)"),
        ParamSpec("width", 0.270, 0.200, 0.340, "m", "outer width (y)"),
        ParamSpec("height", 0.025, 0.018, 0.040, "m", "overall height"),
        ParamSpec("wall_thickness", 0.006, 0.004, 0.008, "m", "edge wall thickness"),
        ParamSpec("base_thickness", 0.005, 0.004, 0.007, "m", "bottom thickness"),
        ParamSpec("corner_radius", 0.030, 0.015, 0.050, "m", "plan-view corner radius"),
    )),
    density_kg_m3=_POLYPROPYLENE, density_is_effective=False,
    density_note="polypropylene; a plastic serving tray is about 0.4-0.9 kg",
    color_rgba=(0.45, 0.30, 0.20, 1.0), synonyms=("serving tray", "cafeteria tray"),
    receptacle=True, placement_relations=("on",), keep_upright=True, grasp_parts=("rim",),
    frame_note="long side along x; open top at z = height",
    description="rectangular plastic tray with a low raised edge",
)


# ----------------------------------------------------------------------------------------------
# bin (open storage bin / basket)
# ----------------------------------------------------------------------------------------------
BIN_PARTS = ("base", "wall", "rim")


def build_bin(p) -> RawShape:
    """Open-top tapered storage bin with an outward lip. Base = bottom and inner floor; wall =
    the side walls inside and out; rim = the top edge and lip."""
    base_l, wall_l, rim_l = range(3)
    hx, hy, height = p["length"] / 2, p["width"] / 2, p["height"]
    wall, taper, corner = p["wall_thickness"], p["taper"], p["corner_radius"]
    base = 1.5 * wall  # moulded bins have a slightly thicker floor
    lip_w, lip_t, over = 0.008, 0.004, 0.01

    def half_at(z: float, inset: float) -> tuple[float, float]:
        shrink = taper * (1.0 - z / height) + inset
        return hx - shrink, hy - shrink

    def rule(normals: np.ndarray, centroids: np.ndarray) -> np.ndarray:
        return np.where(normals[:, 2] < -0.9, base_l, np.where(normals[:, 2] > 0.9, rim_l, wall_l))

    outer = rounded_frustum(half_at(0, 0), half_at(height, 0), 0.0, height, corner, corner,
                            corner_segments=16).relabelled(rule)
    lip = rounded_frustum((hx + lip_w, hy + lip_w), (hx + lip_w, hy + lip_w), height - lip_t,
                          height, corner + lip_w, corner + lip_w, corner_segments=16,
                          label=rim_l)
    cavity = rounded_frustum(half_at(base, wall), half_at(height + over, wall), base,
                             height + over, corner - wall, corner - wall,
                             corner_segments=16).relabelled(rule)
    inner_x = half_at(height / 2, 0)[0] - wall / 2
    anchors = {"cavity_floor": (0, 0, base), "rim_top": (0, 0, height),
               "wall_interior": (-inner_x, 0, height / 2)}
    return RawShape(difference(union(outer, lip), cavity), anchors)


BIN = ObjectModel(
    object_id="bin", display_name="storage bin", category="container", part_names=BIN_PARTS,
    builder=build_bin,
    param_space=ParamSpace((
        # a small open plastic storage bin / basket: about 30 x 21 x 14 cm
        ParamSpec("length", 0.300, 0.220, 0.400, "m", "outer length at the top (x)"),
        ParamSpec("width", 0.210, 0.150, 0.300, "m", "outer width at the top (y)"),
        ParamSpec("height", 0.140, 0.100, 0.200, "m", "height to the rim"),
        ParamSpec("wall_thickness", 0.003, 0.0025, 0.005, "m", "wall thickness"),
        ParamSpec("taper", 0.012, 0.0, 0.025, "m", "how much each side narrows towards the base"),
        ParamSpec("corner_radius", 0.025, 0.015, 0.040, "m", "plan-view corner radius"),
    )),
    density_kg_m3=_POLYPROPYLENE, density_is_effective=False,
    density_note="polypropylene walls; a small storage bin is about 0.3-0.6 kg",
    color_rgba=(0.20, 0.45, 0.75, 1.0),
    # "basket" and "storage box" are kept: the library has no other basket, and "box" alone is
    # left to the cereal box
    synonyms=("storage bin", "basket", "storage box", "tub", "container"),
    receptacle=True, placement_relations=("in",), keep_upright=True, grasp_parts=("rim", "wall"),
    frame_note="long side along x; open top at z = height",
    description="open-top tapered plastic storage bin with a lip",
)

MODELS = (MUG, CUP, BOWL, PLATE, TRAY, BIN)
