"""Task conditioning through part labels: which surface an action grasps and which it leaves free.

For every action of ``core.types.ACTIONS`` and a shape's labelled surface samples, the rules give
each sample point one of three classes (the coarse affordance label, ``AFFORDANCE_*``):

- ``TARGET`` (2): where the hand should hold it for this action (the contact anchors are pulled
  onto these points, energy ``E_dis``);
- ``NEUTRAL`` (1): may be touched;
- ``AVOID`` (0): must stay free (hand vertices are pushed out of a 1 cm band, ``E_avoid``).

Part groups (by part name, over all library objects and primitives):
``BOTTOM_PARTS`` = base, bottom; ``OPENING_PARTS`` = rim, lid, cap (what a pour must not cover);
``WORKING_PARTS`` = blade, bowl, scrubber, tip (the end a tool works with); ``handle``. Besides
the part names, every point lower than ``BOTTOM_BAND`` (max(1 cm, 15 % of the height)) with a
downward normal (n_z < -0.5) counts as bottom.

Rules (T = target, A = avoid; "graspable" = the model's ``grasp_parts``, or every non-bottom part
for primitives):

- ``pick_up``: T = graspable minus bottom; A = bottom.
- ``place``: as pick_up, and A also takes the whole bottom band (a grasp that leaves the bottom
  free to set the object down).
- ``push``: T = side surface (|n_z| < 0.5) of the non-bottom parts; A = bottom and top-facing
  openings.
- ``pour``: T = ``body`` (or the graspable parts if there is none) plus the handle;
  A = openings and bottom.
- ``use``: T = ``handle`` if there is one, else the graspable parts minus working parts;
  A = working parts.
- ``hand_over``: leave a free part for the receiver. With a handle and another graspable part:
  T = the other graspable parts, A = handle (the receiver takes the handle). Otherwise: T = the
  graspable points on the lower half of the shape's long horizontal axis, A = the upper half.

If a rule leaves no TARGET point the action is not applicable to the shape (:func:`applicable_actions`).
Which actions are tried on a shape: place, pick_up, push and hand_over on all; pour on containers
and packaging (``POUR_OBJECTS``); use on utensils, tools and household items (``USE_OBJECTS``).
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.core.types import ACTIONS

__all__ = [
    "ACTIONS", "AFFORDANCE_AVOID", "AFFORDANCE_NEUTRAL", "AFFORDANCE_TARGET", "BOTTOM_PARTS", "OPENING_PARTS",
    "POUR_OBJECTS", "USE_OBJECTS", "WORKING_PARTS", "affordance_classes", "applicable_actions",
]

AFFORDANCE_AVOID, AFFORDANCE_NEUTRAL, AFFORDANCE_TARGET = 0, 1, 2
BOTTOM_PARTS = frozenset({"base", "bottom"})
OPENING_PARTS = frozenset({"rim", "lid", "cap"})
WORKING_PARTS = frozenset({"blade", "bowl", "scrubber", "tip"})
POUR_OBJECTS = frozenset({"mug", "cup", "bowl", "bottle", "can", "jar", "cereal_box"})
USE_OBJECTS = frozenset({"knife", "spoon", "spatula", "sponge", "remote", "marker"})


def _bottom_band(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    height = float(points[:, 2].max()) if len(points) else 0.0
    band = max(0.01, 0.15 * height)
    return (points[:, 2] < band) & (normals[:, 2] < -0.5)


def affordance_classes(action: str, points: np.ndarray, normals: np.ndarray, point_parts: np.ndarray,
                       part_names: tuple[str, ...], grasp_parts: tuple[str, ...]) -> np.ndarray:
    """(M,) int8 class (AVOID 0 / NEUTRAL 1 / TARGET 2) of each surface sample for ``action``.

    points (M, 3) canonical frame (z up, resting on z = 0); normals (M, 3) outward unit;
    point_parts (M,) indices into ``part_names``; grasp_parts: the model's graspable parts
    (empty = every non-bottom part).
    """
    if action not in ACTIONS:
        raise ValueError(f"action {action!r} not in {ACTIONS}")
    names = np.array(part_names)[point_parts] if len(part_names) else np.array([], dtype=str)
    is_part = lambda group: np.isin(names, list(group))
    bottom = is_part(BOTTOM_PARTS) | _bottom_band(points, normals)
    graspable_names = set(grasp_parts) if grasp_parts else set(part_names) - BOTTOM_PARTS
    graspable = is_part(graspable_names) & ~bottom
    opening = is_part(OPENING_PARTS)
    handle = is_part({"handle"})
    working = is_part(WORKING_PARTS)
    target = np.zeros(len(points), dtype=bool)
    avoid = np.zeros(len(points), dtype=bool)
    if action == "pick_up":
        target, avoid = graspable, bottom
    elif action == "place":
        height = float(points[:, 2].max()) if len(points) else 0.0
        band = points[:, 2] < max(0.01, 0.15 * height)
        avoid = bottom | band
        target = graspable & ~avoid
    elif action == "push":
        side = np.abs(normals[:, 2]) < 0.5
        target = side & ~bottom & ~is_part(BOTTOM_PARTS)
        avoid = bottom | (opening & (normals[:, 2] > 0.5))
    elif action == "pour":
        body = is_part({"body"})
        base = body if body.any() else graspable
        target = (base | handle) & ~opening & ~bottom
        avoid = opening | bottom
    elif action == "use":
        target = handle & ~bottom if handle.any() else graspable & ~working
        avoid = working
    elif action == "hand_over":
        if handle.any() and (graspable & ~handle).any():
            target, avoid = graspable & ~handle, handle
        else:
            extent = np.ptp(points[:, :2], axis=0) if len(points) else np.zeros(2)
            axis = int(np.argmax(extent))
            mid = 0.5 * (points[:, axis].min() + points[:, axis].max()) if len(points) else 0.0
            near = points[:, axis] < mid
            target, avoid = graspable & near, ~near & ~bottom
    out = np.full(len(points), AFFORDANCE_NEUTRAL, dtype=np.int8)
    out[avoid] = AFFORDANCE_AVOID
    out[target & ~avoid] = AFFORDANCE_TARGET
    return out


def applicable_actions(object_id: str, classes_by_action: dict[str, np.ndarray]) -> tuple[str, ...]:
    """Actions tried on a shape (module docstring), in ``ACTIONS`` order, that have a TARGET point."""
    base = object_id.split(":", 1)[-1]
    out = []
    for action in ACTIONS:
        if action == "pour" and base not in POUR_OBJECTS:
            continue
        if action == "use" and base not in USE_OBJECTS:
            continue
        if np.any(classes_by_action[action] == AFFORDANCE_TARGET):
            out.append(action)
    return tuple(out)
