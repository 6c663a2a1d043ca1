"""Grasp types of the human-like dataset version (grasps-v3): which kind of grasp a person would
use on a shape, chosen per SHAPE from its part labels and its geometry (never per example).

Types (:data:`GRASP_TYPES`) and the rule that picks them, first match wins
(:func:`select_grasp_type`):

1. ``"handle"``: the shape has a ``handle`` part beside a ``body`` (a mug): the hand holds the
   handle (contacts pulled onto it); actions that must leave the handle free (hand-over) fall
   back to the next rule with the handle excluded;
2. ``"rim"``: the shape has a ``rim`` part and is wider than a hand wraps (its narrowest
   horizontal width > :data:`WRAP_MAX_WIDTH_M`) or lower than :data:`THIN_M` (plates, trays,
   bowls, bins): pinches on the rim;
3. ``"precision"``: a tool handle (a ``handle`` next to a working part: knife, spoon, spatula),
   or a thin shape (its smallest extent < :data:`THIN_M`: a hand cannot close round it on a table)
   or a small one (its largest extent < :data:`SMALL_M`: held in the fingers): pinch, tripod and
   quad grasps;
4. ``"wrap"``: anything else a hand can close round (narrowest horizontal width of the graspable
   parts <= :data:`WRAP_MAX_WIDTH_M`): power grasps, the palm in contact;
5. otherwise ``"precision"`` (too wide to wrap, no rim).

Each type has a :class:`TypePlan`: the parts its contacts go to, the free optimiser's contact
templates (``synthesis.CONTACT_TEMPLATES``), whether the antipodal pair source and the scripted
wraps are used, and whether a kept grasp must touch with the palm. Push keeps its own palm
templates (:data:`PUSH_TYPE`) on every shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from photohoi_bench.datagen.wraps import WrapConfig
from photohoi_bench.objects.affordance import WORKING_PARTS

__all__ = [
    "GRASP_TYPES", "PUSH_TYPE", "SMALL_M", "THIN_M", "TYPE_PLANS", "TypePlan", "WRAP_MAX_WIDTH_M", "grasp_type_of",
    "narrowest_width", "select_grasp_type",
]

GRASP_TYPES = ("wrap", "handle", "rim", "precision")
#: the type of push candidates (palm templates), whatever the shape's type
PUSH_TYPE = "push"
#: widest cross-section a hand closes round with the palm on it: the wrap source's own depth
#: bound (a hand wraps about 9 cm, :class:`~photohoi_bench.datagen.wraps.WrapConfig`)
WRAP_MAX_WIDTH_M = WrapConfig().max_depth
#: thinner than this (smallest extent), a hand cannot close round a shape lying on a table:
#: about two fingertips' thickness (the rig's distal capsules are ~8 mm in radius)
THIN_M = 0.03
#: smaller than this (largest extent), a shape is held in the fingers, not the palm
SMALL_M = 0.05
#: yaw steps of the narrowest-width search (5 deg)
_WIDTH_YAWS = 36


@dataclass(frozen=True)
class TypePlan:
    """How candidates of one grasp type are made.

    parts: the part names the contacts are pulled onto (intersected with the action's targets;
    empty = the action's targets as they are); templates: the free optimiser's contact sets;
    pairs / wraps: use the antipodal pair source / the scripted wraps; require_palm: a kept
    grasp's palm capsule must touch the hulls."""

    parts: tuple[str, ...]
    templates: tuple[str, ...]
    pairs: bool
    wraps: bool
    require_palm: bool


TYPE_PLANS: dict[str, TypePlan] = {
    "wrap": TypePlan((), ("power",), pairs=False, wraps=True, require_palm=True),
    "handle": TypePlan(("handle",), ("tripod", "quad", "five"), pairs=True, wraps=False, require_palm=False),
    "rim": TypePlan(("rim",), ("pinch", "tripod", "quad"), pairs=True, wraps=False, require_palm=False),
    "precision": TypePlan((), ("pinch", "tripod", "quad"), pairs=True, wraps=False, require_palm=False),
}


def narrowest_width(points: np.ndarray) -> float:
    """Smallest horizontal width (m) of points (N, 3) over yaw directions (5 deg steps)."""
    if len(points) == 0:
        return 0.0
    yaw = np.linspace(0.0, np.pi, _WIDTH_YAWS, endpoint=False)
    dirs = np.stack([np.cos(yaw), np.sin(yaw)], 1)
    proj = points[:, :2] @ dirs.T  # (N, Y)
    return float(np.ptp(proj, axis=0).min())


def grasp_type_of(part_names: tuple[str, ...], extents: np.ndarray, graspable_width: float,
                  exclude_handle: bool = False) -> str:
    """The grasp type (module docstring's rules) of a shape with ``part_names``, bounding-box
    ``extents`` (3,) m and narrowest horizontal width of its graspable parts ``graspable_width``
    (m). ``exclude_handle``: as if the handle were not there (an action that leaves it free)."""
    names = set(part_names)
    if "handle" in names and "body" in names and not exclude_handle:
        return "handle"
    extents = np.asarray(extents, dtype=np.float64)
    if "rim" in names and (graspable_width > WRAP_MAX_WIDTH_M or extents[2] < THIN_M):
        return "rim"
    tool_handle = "handle" in names and bool(names & WORKING_PARTS)
    if tool_handle or extents.min() < THIN_M or extents.max() < SMALL_M:
        return "precision"
    if graspable_width <= WRAP_MAX_WIDTH_M:
        return "wrap"
    return "precision"


def select_grasp_type(geom, grasp_parts: tuple[str, ...] = (), exclude_handle: bool = False) -> str:
    """The grasp type of an ``ObjectGeometry`` (canonical frame, resting on z = 0):
    :func:`grasp_type_of` on its mesh's extents and the narrowest horizontal width of the
    vertices of its graspable parts (``grasp_parts``; empty = every part but a bottom; the handle
    left out with ``exclude_handle``)."""
    mesh = geom.mesh
    names = tuple(geom.part_names)
    use = set(grasp_parts) if grasp_parts else set(names) - {"base", "bottom"}
    if exclude_handle:
        use.discard("handle")
    labels = np.asarray(geom.face_labels)
    faces = np.asarray(mesh.faces)[np.isin(labels, [i for i, n in enumerate(names) if n in use])]
    verts = np.asarray(mesh.vertices)[np.unique(faces)] if len(faces) else np.asarray(mesh.vertices)
    return grasp_type_of(names, np.asarray(mesh.extents), narrowest_width(verts), exclude_handle)
