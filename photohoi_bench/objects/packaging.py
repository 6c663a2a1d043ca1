"""Closed packaging: bottle, can, jar, cereal box.

These are closed, filled products, modelled as solids (a closed hollow shell would be two
bodies); their densities are effective ones, the full product's mass over its closed volume.
Round ones are revolved solid profiles labelled by profile segment; the box is a rounded box
labelled by a face-normal rule.
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.objects._solid import Profile, revolve, rounded_box
from photohoi_bench.objects.model import ObjectModel, ParamSpace, ParamSpec, RawShape


def _cosine_blend(r0: float, z0: float, r1: float, z1: float, pieces: int) -> np.ndarray:
    """Points (excluding the first) of a smooth S-curve from (r0, z0) to (r1, z1)."""
    s = np.linspace(0.0, 1.0, pieces + 1)[1:]
    return np.column_stack([r1 + (r0 - r1) * (1.0 + np.cos(np.pi * s)) / 2.0, z0 + (z1 - z0) * s])


# ----------------------------------------------------------------------------------------------
# bottle
# ----------------------------------------------------------------------------------------------
BOTTLE_PARTS = ("body", "neck", "cap")


def build_bottle(p) -> RawShape:
    """Capped plastic water bottle. Body includes the shoulder; neck = the narrow part with its
    support ring; cap = the screw cap."""
    body_l, neck_l, cap_l = range(3)
    radius, height = p["diameter"] / 2, p["height"]
    neck_r, cap_h, shoulder_h = p["neck_diameter"] / 2, p["cap_height"], p["shoulder_height"]
    cap_r, neck_len, fillet, corner = neck_r + 0.0015, 0.012, 0.006, 0.0015
    cap_z = height - cap_h
    shoulder_z = cap_z - neck_len - shoulder_h
    ring_z = cap_z - 0.004
    profile = Profile(0.0, 0.003)  # a shallow push-up in the base
    profile.line_to(radius - fillet, 0.0, body_l, pieces=3)
    profile.arc((radius - fillet, fillet), fillet, -90.0, 0.0, body_l, 4)
    profile.line_to(radius, shoulder_z, body_l, pieces=8)
    shoulder = _cosine_blend(radius, shoulder_z, neck_r, shoulder_z + shoulder_h, 10)
    profile.points_to(shoulder, body_l)
    profile.line_to(neck_r, ring_z, neck_l, pieces=2)
    profile.line_to(neck_r + 0.003, ring_z, neck_l)
    profile.line_to(neck_r + 0.003, ring_z + 0.0015, neck_l)
    profile.line_to(neck_r, ring_z + 0.0015, neck_l)
    profile.line_to(neck_r, cap_z, neck_l)
    profile.line_to(cap_r, cap_z, cap_l)
    profile.line_to(cap_r, height - corner, cap_l, pieces=3)
    profile.arc((cap_r - corner, height - corner), corner, 0.0, 90.0, cap_l, 3)
    profile.line_to(0.0, height, cap_l, pieces=2)
    return RawShape(revolve(profile, sections=40), {"cap_top": (0, 0, height)})


BOTTLE = ObjectModel(
    object_id="bottle", display_name="water bottle", category="packaging",
    part_names=BOTTLE_PARTS, builder=build_bottle,
    param_space=ParamSpace((
        # a 500 ml PET water bottle: about 6.5 cm across, 20.5 cm tall, 28 mm neck finish
        ParamSpec("diameter", 0.065, 0.055, 0.075, "m", "body diameter"),
        ParamSpec("height", 0.205, 0.170, 0.240, "m", "overall height including the cap"),
        ParamSpec("neck_diameter", 0.027, 0.024, 0.030, "m", "neck diameter"),
        ParamSpec("cap_height", 0.016, 0.013, 0.020, "m", "screw cap height"),
        ParamSpec("shoulder_height", 0.045, 0.030, 0.060, "m", "height of the shoulder taper"),
    )),
    density_kg_m3=970.0, density_is_effective=True,
    density_note="effective: a full 500 ml bottle (500 g water + about 15 g PET) over its "
                 "closed volume, with the head space; about 0.5 kg",
    color_rgba=(0.70, 0.85, 0.95, 0.6), synonyms=("water bottle", "plastic bottle"),
    keep_upright=True, grasp_parts=("body", "neck"),
    part_colors_rgba=(("cap", (0.10, 0.30, 0.80, 1.0)),),
    frame_note="axis of revolution = z; cap at the top",
    description="closed 500 ml plastic water bottle with a screw cap",
)


# ----------------------------------------------------------------------------------------------
# can
# ----------------------------------------------------------------------------------------------
CAN_PARTS = ("body", "lid")


def build_can(p) -> RawShape:
    """Drink can: domed base, straight wall, necked top; lid = the top end and its seam bead."""
    body_l, lid_l = range(2)
    radius, height = p["diameter"] / 2, p["height"]
    lid_r = radius * p["lid_ratio"]
    foot_r, dome_h, base_taper, neck_h = 0.78 * radius, 0.008, 0.010, 0.011
    bead = 0.0012
    profile = Profile(0.0, dome_h)
    profile.points_to(np.column_stack([np.linspace(0, foot_r, 7)[1:],
                                       dome_h * np.cos(np.linspace(0, np.pi / 2, 7)[1:])]), body_l)
    profile.line_to(radius, base_taper, body_l, pieces=2)
    profile.line_to(radius, height - neck_h, body_l, pieces=8)
    profile.points_to(_cosine_blend(radius, height - neck_h, lid_r, height - bead, 5), body_l)
    profile.arc((lid_r - bead, height - bead), bead, 0.0, 180.0, lid_l, 4)
    profile.line_to(lid_r - 2 * bead, height - 0.003, lid_l)
    profile.line_to(0.0, height - 0.003, lid_l, pieces=3)
    return RawShape(revolve(profile, sections=48), {"lid_top": (0, 0, height - 0.003)})


CAN = ObjectModel(
    object_id="can", display_name="soda can", category="packaging", part_names=CAN_PARTS,
    builder=build_can,
    param_space=ParamSpace((
        # a 12 oz / 355 ml drink can is 66 mm x 122 mm; slim and 250 ml cans are 53-58 mm wide,
        # tall 500 ml cans 168 mm
        ParamSpec("diameter", 0.066, 0.053, 0.070, "m", "body diameter"),
        ParamSpec("height", 0.122, 0.090, 0.168, "m", "overall height"),
        ParamSpec("lid_ratio", 0.82, 0.78, 0.88, "1", "lid diameter / body diameter"),
    )),
    density_kg_m3=950.0, density_is_effective=True,
    density_note="effective: a full 355 ml can (about 370 g: drink plus 13 g of aluminium) "
                 "over its closed volume",
    color_rgba=(0.80, 0.10, 0.12, 1.0), synonyms=("soda can", "drink can", "beverage can"),
    keep_upright=True, grasp_parts=("body",),
    part_colors_rgba=(("lid", (0.75, 0.76, 0.78, 1.0)),),
    frame_note="axis of revolution = z; lid at the top",
    description="closed aluminium drink can",
)


# ----------------------------------------------------------------------------------------------
# jar
# ----------------------------------------------------------------------------------------------
JAR_PARTS = ("body", "lid")


def build_jar(p) -> RawShape:
    """Glass jar with a screw lid. Body = glass (base, wall, shoulder, neck); lid = the lid."""
    body_l, lid_l = range(2)
    radius, height, lid_h = p["diameter"] / 2, p["height"], p["lid_height"]
    neck_r = radius * p["neck_ratio"]
    lid_r, fillet, corner, shoulder_h, neck_h = neck_r + 0.0025, 0.005, 0.002, 0.012, 0.004
    lid_z = height - lid_h
    shoulder_z = lid_z - neck_h - shoulder_h
    profile = Profile(0.0, 0.0015)
    profile.line_to(radius - fillet, 0.0, body_l, pieces=3)
    profile.arc((radius - fillet, fillet), fillet, -90.0, 0.0, body_l, 4)
    profile.line_to(radius, shoulder_z, body_l, pieces=6)
    profile.points_to(_cosine_blend(radius, shoulder_z, neck_r, shoulder_z + shoulder_h, 6), body_l)
    profile.line_to(neck_r, lid_z, body_l)
    profile.line_to(lid_r, lid_z, lid_l)
    profile.line_to(lid_r, height - corner, lid_l, pieces=3)
    profile.arc((lid_r - corner, height - corner), corner, 0.0, 90.0, lid_l, 3)
    profile.line_to(0.0, height, lid_l, pieces=3)
    return RawShape(revolve(profile, sections=48), {"lid_top": (0, 0, height)})


JAR = ObjectModel(
    object_id="jar", display_name="jar", category="packaging", part_names=JAR_PARTS,
    builder=build_jar,
    param_space=ParamSpace((
        # a jam jar: about 8 cm across and 11 cm tall with its lid (about 370-450 ml)
        ParamSpec("diameter", 0.080, 0.065, 0.095, "m", "body diameter"),
        ParamSpec("height", 0.110, 0.080, 0.150, "m", "overall height including the lid"),
        ParamSpec("lid_height", 0.013, 0.010, 0.017, "m", "lid height"),
        ParamSpec("neck_ratio", 0.86, 0.80, 0.92, "1", "neck diameter / body diameter"),
    )),
    density_kg_m3=1150.0, density_is_effective=True,
    density_note="effective: a full jam jar (about 200 g glass and lid plus jam at "
                 "1.3 g/cm^3, with head space) over its closed volume; about 0.6 kg",
    color_rgba=(0.65, 0.15, 0.25, 0.9), synonyms=("jam jar", "glass jar", "mason jar"),
    keep_upright=True, grasp_parts=("body", "lid"),
    part_colors_rgba=(("lid", (0.85, 0.75, 0.20, 1.0)),),
    frame_note="axis of revolution = z; lid at the top",
    description="closed glass jar with a screw lid (closed, so not a receptacle)",
)


# ----------------------------------------------------------------------------------------------
# cereal box
# ----------------------------------------------------------------------------------------------
BOX_PARTS = ("front", "back", "side", "top", "bottom")


def _box_faces_rule(normals: np.ndarray, centroids: np.ndarray) -> np.ndarray:
    """Label each face by the dominant axis of its normal (rounded edges go to the nearer)."""
    axis = np.argmax(np.abs(normals), axis=1)
    sign = np.sign(normals[np.arange(len(normals)), axis])
    front, back, side, top, bottom = range(5)
    return np.select([axis == 0, (axis == 1) & (sign < 0), axis == 1, sign > 0],
                     [side, front, back, top], default=bottom)


def build_cereal_box(p) -> RawShape:
    """A closed carton, width along x, front panel facing -y."""
    solid = rounded_box((p["width"], p["depth"], p["height"]), p["edge_radius"], segments=6)
    return RawShape(solid.relabelled(_box_faces_rule), {})


CEREAL_BOX = ObjectModel(
    object_id="cereal_box", display_name="cereal box", category="packaging",
    part_names=BOX_PARTS, builder=build_cereal_box,
    param_space=ParamSpace((
        # a 500 g corn-flakes carton is about 19.5 x 7 x 28 cm; the YCB cracker box 16 x 6 x 21
        ParamSpec("width", 0.190, 0.140, 0.240, "m", "front panel width (x)"),
        ParamSpec("depth", 0.070, 0.050, 0.090, "m", "depth (y)"),
        ParamSpec("height", 0.280, 0.200, 0.330, "m", "height (z)"),
        ParamSpec("edge_radius", 0.003, 0.002, 0.005, "m", "rounding of the carton edges"),
    )),
    density_kg_m3=125.0, density_is_effective=True,
    density_note="effective: a full box (about 375 g of cereal plus 70 g of carton) over its "
                 "closed volume; about 0.45 kg",
    color_rgba=(0.95, 0.75, 0.15, 1.0), synonyms=("cereal", "box of cereal", "cereal carton"),
    keep_upright=False, grasp_parts=("side", "front", "back"),
    frame_note="width along x, depth along y, front panel facing -y",
    description="closed cardboard cereal box",
)

MODELS = (BOTTLE, CAN, JAR, CEREAL_BOX)
