"""Household things: sponge, TV remote, toy block, marker.

Boxy ones are rounded boxes (convex hulls of corner spheres); the marker is a revolved solid
turned onto its side. Pieces are labelled on their own and joined with manifold3d booleans that
carry the labels as face ids; the block is labelled by a face-normal rule.
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.objects._solid import Profile, revolve, rotation_about, rounded_box, union
from photohoi_bench.objects.model import ObjectModel, ParamSpace, ParamSpec, RawShape

# ----------------------------------------------------------------------------------------------
# sponge
# ----------------------------------------------------------------------------------------------
SPONGE_PARTS = ("foam", "scrubber")


def build_sponge(p) -> RawShape:
    """Kitchen scrub sponge: a foam block with the scouring pad on top (+z)."""
    foam_l, scrub_l = range(2)
    length, width, foam_t, scrub_t = p["length"], p["width"], p["foam_thickness"], p[
        "scrubber_thickness"]
    foam = rounded_box((length, width, foam_t), 0.004, segments=6, label=foam_l)
    foam = foam.translated((0, 0, foam_t / 2))
    overlap = 0.0005  # the pad is glued slightly into the foam so the union is one body
    pad = rounded_box((length - 0.002, width - 0.002, scrub_t + overlap), 0.0015, segments=4,
                      label=scrub_l)
    pad = pad.translated((0, 0, foam_t + (scrub_t - overlap) / 2))
    return RawShape(union(foam, pad), {})


SPONGE = ObjectModel(
    object_id="sponge", display_name="sponge", category="household", part_names=SPONGE_PARTS,
    builder=build_sponge,
    param_space=ParamSpace((
        # a kitchen scrub sponge: about 11 x 7 x 2.3 cm
        ParamSpec("length", 0.110, 0.090, 0.140, "m", "length (x)"),
        ParamSpec("width", 0.070, 0.058, 0.090, "m", "width (y)"),
        ParamSpec("foam_thickness", 0.018, 0.014, 0.030, "m", "foam layer thickness"),
        ParamSpec("scrubber_thickness", 0.005, 0.003, 0.007, "m", "scouring pad thickness"),
    )),
    density_kg_m3=70.0, density_is_effective=True,
    density_note="effective, dry: open-cell foam plus the scouring pad; a dry kitchen sponge "
                 "is about 8-20 g",
    color_rgba=(0.95, 0.85, 0.30, 1.0), synonyms=("kitchen sponge", "scrub sponge", "dish sponge"),
    grasp_parts=("foam",), part_colors_rgba=(("scrubber", (0.15, 0.55, 0.25, 1.0)),),
    frame_note="length along x, scouring pad on top (+z)",
    description="kitchen scrub sponge",
)


# ----------------------------------------------------------------------------------------------
# remote
# ----------------------------------------------------------------------------------------------
REMOTE_PARTS = ("body", "buttons")


def _button(radius: float, z0: float, z1: float, label: int):
    profile = Profile(0.0, z0).line_to(radius, z0, label).line_to(radius, z1, label)
    profile.line_to(0.0, z1, label)
    return revolve(profile, sections=16)


def build_remote(p) -> RawShape:
    """TV remote lying face up: buttons on top (+z), the IR end (power button) at +x."""
    body_l, button_l = range(2)
    length, width, thick = p["length"], p["width"], p["thickness"]
    body = rounded_box((length, width, thick), min(0.006, thick * 0.4), segments=6, label=body_l)
    top = thick / 2
    z0, z1 = top - 0.001, top + 0.0015  # buttons are sunk 1 mm into the shell
    half = length / 2
    col = 0.27 * width
    layout = [(0.82 * half, col, 0.0045)]  # power
    layout += [(f * half, y, 0.0035) for f in (0.53, 0.38, 0.22, 0.07) for y in (-col, 0, col)]
    layout += [(-0.24 * half, 0.0, 0.009)]  # navigation pad
    layout += [(-0.53 * half, -0.4 * col, 0.004), (-0.53 * half, 0.4 * col, 0.004)]
    buttons = [_button(r, z0, z1, button_l).translated((x, y, 0)) for x, y, r in layout]
    return RawShape(union(body, *buttons), {})


REMOTE = ObjectModel(
    object_id="remote", display_name="remote control", category="household",
    part_names=REMOTE_PARTS, builder=build_remote,
    param_space=ParamSpace((
        # a TV remote: about 17 x 4.5 x 2 cm, 100-150 g with batteries
        ParamSpec("length", 0.170, 0.140, 0.220, "m", "length (x)"),
        ParamSpec("width", 0.045, 0.038, 0.055, "m", "width (y)"),
        ParamSpec("thickness", 0.020, 0.015, 0.025, "m", "thickness (z), without buttons"),
    )),
    density_kg_m3=800.0, density_is_effective=True,
    density_note="effective: plastic shell, board and two AAA batteries over the closed volume",
    color_rgba=(0.12, 0.12, 0.13, 1.0), synonyms=("remote control", "tv remote", "clicker"),
    grasp_parts=("body",), part_colors_rgba=(("buttons", (0.55, 0.55, 0.57, 1.0)),),
    frame_note="long axis along x, IR end at +x, buttons up",
    description="TV remote control",
)


# ----------------------------------------------------------------------------------------------
# block
# ----------------------------------------------------------------------------------------------
BLOCK_PARTS = ("top", "bottom", "side")


def _top_bottom_side(normals: np.ndarray, centroids: np.ndarray) -> np.ndarray:
    axis = np.argmax(np.abs(normals), axis=1)
    return np.where(axis != 2, 2, np.where(normals[:, 2] > 0, 0, 1))


def build_block(p) -> RawShape:
    """Wooden toy block with softened edges; ``elongation`` stretches it along x."""
    edge = p["edge_length"]
    solid = rounded_box((edge * p["elongation"], edge, edge), p["edge_radius"], segments=6)
    return RawShape(solid.relabelled(_top_bottom_side), {})


BLOCK = ObjectModel(
    object_id="block", display_name="toy block", category="toy", part_names=BLOCK_PARTS,
    builder=build_block,
    param_space=ParamSpace((
        # wooden toy blocks are 3-5 cm cubes (1.25-2 in); unit blocks are longer
        ParamSpec("edge_length", 0.040, 0.025, 0.060, "m", "edge length (y and z)"),
        ParamSpec("elongation", 1.0, 1.0, 2.0, "1", "x length / edge length"),
        ParamSpec("edge_radius", 0.002, 0.001, 0.004, "m", "rounding of the edges"),
    )),
    density_kg_m3=700.0, density_is_effective=False,
    density_note="beech / maple wood (0.65-0.75 g/cm^3)",
    color_rgba=(0.85, 0.20, 0.20, 1.0), synonyms=("toy block", "wooden block", "building block",
                                                   "cube"),
    grasp_parts=("side",),
    frame_note="axis-aligned, longest side along x",
    description="wooden toy block",
)


# ----------------------------------------------------------------------------------------------
# marker
# ----------------------------------------------------------------------------------------------
MARKER_PARTS = ("body", "cap")


def build_marker(p) -> RawShape:
    """Whiteboard marker lying on its side, cap (with its clip up) at +x."""
    body_l, cap_l = range(2)
    length, r_body, cap_len = p["length"], p["diameter"] / 2, p["cap_length"]
    r_cap, butt, dome = r_body + 0.0008, 0.002, 0.004
    profile = Profile(0.0, 0.0)
    profile.line_to(r_body - butt, 0.0, body_l, pieces=2)
    profile.arc((r_body - butt, butt), butt, -90.0, 0.0, body_l, 3)
    profile.line_to(r_body, length - cap_len, body_l, pieces=8)
    profile.line_to(r_cap, length - cap_len, cap_l)
    profile.line_to(r_cap, length - dome, cap_l, pieces=3)
    profile.arc((r_cap - dome, length - dome), dome, 0.0, 90.0, cap_l, 4)
    profile.line_to(0.0, length, cap_l, pieces=2)
    barrel = revolve(profile, sections=32).transformed(rotation_about("y", np.pi / 2))
    clip_len = 0.65 * cap_len
    clip = rounded_box((clip_len, 0.0045, 0.003), 0.001, segments=3, label=cap_l)
    clip = clip.translated((length - cap_len + 0.004 + clip_len / 2, 0, r_cap + 0.001))
    return RawShape(union(barrel, clip), {})


MARKER = ObjectModel(
    object_id="marker", display_name="marker", category="tool", part_names=MARKER_PARTS,
    builder=build_marker,
    param_space=ParamSpace((
        # a whiteboard marker: about 13.5 cm long, 1.7 cm thick, cap 4.5 cm
        ParamSpec("length", 0.135, 0.110, 0.150, "m", "overall length with the cap"),
        ParamSpec("diameter", 0.017, 0.012, 0.020, "m", "barrel diameter"),
        ParamSpec("cap_length", 0.045, 0.035, 0.055, "m", "cap length"),
    )),
    density_kg_m3=500.0, density_is_effective=True,
    density_note="effective: a hollow plastic barrel with its ink reservoir; about 12-20 g",
    color_rgba=(0.92, 0.92, 0.90, 1.0), synonyms=("whiteboard marker", "felt-tip pen",
                                                   "felt pen"),
    grasp_parts=("body",), part_colors_rgba=(("cap", (0.15, 0.32, 0.80, 1.0)),),
    frame_note="long axis along x, cap at +x, clip up",
    description="whiteboard marker with its cap on",
)

MODELS = (SPONGE, REMOTE, BLOCK, MARKER)
