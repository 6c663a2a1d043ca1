"""Checks of the CLI's arguments and input files, run before any heavy import or computation.

Every check raises :class:`~photohoi_bench.core.errors.SchemaError` (a PhotoHOIError: the CLI
prints one line and exits 2) whose message names the file or flag, the field, and what was
expected. Units that cannot be right are errors naming the likely unit: keypoints or meshes
1000x off (millimetres read as metres), a mesh the size of a room, a hand far from its object.
This module imports numpy, json and the registries only (no torch, trimesh, mujoco or rerun).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from photohoi_bench.core.errors import PhotoHOIError, SchemaError

__all__ = [
    "HAND_SPAN_RANGE_M", "HANDSTATE_REQUIRED_FIELDS", "MAX_OBJECT_EXTENT_M", "MAX_WRIST_TO_OBJECT_M", "MIN_OBJECT_EXTENT_M",
    "check_hand_near_object", "check_input_file", "check_keypoints_scale", "check_methods", "check_object_extent",
    "check_protocol_selection", "one_line", "read_hand_state", "read_keypoints",
]

#: a hand's keypoint span (largest distance from the wrist keypoint to another keypoint): the
#: mean adult hand is ~0.19 m (wrist to middle tip) and the rig takes sizes 0.3x .. 3x
HAND_SPAN_RANGE_M = (0.04, 0.6)
#: an object a hand can grasp: the protocol's largest (plate, bowl) span ~0.3 m, its smallest ~2 cm
MIN_OBJECT_EXTENT_M = 0.005
MAX_OBJECT_EXTENT_M = 1.0
#: beyond this largest extent (m) a mesh read in metres is furniture or a room, not an object
ROOM_EXTENT_M = 10.0
#: a grasping hand's wrist is within a hand length (~0.19 m) of the object's surface; twice that
#: still cannot touch it (times the hand's scale)
MAX_WRIST_TO_OBJECT_M = 0.4
#: the fields a HandState file must carry (scale and side have documented defaults)
HANDSTATE_REQUIRED_FIELDS = ("global_orient", "hand_pose", "transl")
#: unit names of the user-facing length fields and their factor to metres
LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}


def one_line(message: object) -> str:
    """The message on one line (the CLI's error contract)."""
    return " ".join(str(message).split())


def check_input_file(path: str | os.PathLike, flag: str, suffixes: Sequence[str] | None = None, what: str = "file") -> Path:
    """``path`` if it is an existing file with one of ``suffixes``; else an error naming ``flag``."""
    p = Path(path)
    if not p.exists():
        raise SchemaError(f"{flag} {p}: {what} not found")
    if not p.is_file():
        raise SchemaError(f"{flag} {p}: not a file")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise SchemaError(f"{flag} {p}: expected a {' or '.join(suffixes)} {what}, got {p.suffix or 'no suffix'!r}")
    return p


def _likely_length_unit(size: float, lo: float, hi: float) -> str | None:
    """The unit the numbers were probably written in when, read as metres, ``size`` falls outside
    [lo, hi]: millimetres or centimetres for too large, metres-as-millimetres for too small."""
    for name, factor in (("millimetres", 1e-3), ("centimetres", 1e-2)):
        if size > hi and lo <= size * factor <= hi:
            return name
    if size < lo and lo <= size * 1e3 <= hi:
        return "metres scaled by 0.001 (e.g. metres labelled 'mm')"
    return None


# ---- hand keypoints -----------------------------------------------------------------------------
def check_keypoints_scale(kp_m: np.ndarray, path: Path, unit: str, unit_given: bool) -> None:
    """A (21, 3) keypoint set in metres must span a hand (:data:`HAND_SPAN_RANGE_M`)."""
    span = float(np.linalg.norm(kp_m - kp_m[0], axis=1).max())
    lo, hi = HAND_SPAN_RANGE_M
    if lo <= span <= hi:
        return
    read_as = f"'unit': {unit!r}" if unit_given else f"no 'unit' field, so {unit!r}"
    raw = span / LENGTH_UNITS[unit]
    for name, factor in LENGTH_UNITS.items():
        if name != unit and lo <= raw * factor <= hi:
            raise SchemaError(f"{path}: field 'keypoints' spans {span:.3g} m read with {read_as} (a hand spans "
                              f"{lo}-{hi} m): the numbers look like {name}: set \"unit\": \"{name}\"")
    raise SchemaError(f"{path}: field 'keypoints' spans {span:.3g} m read with {read_as}; a hand spans {lo}-{hi} m "
                      f"in any of the units {sorted(LENGTH_UNITS)}: these are not the 21 keypoints of one hand")


def read_keypoints(path: str | os.PathLike) -> np.ndarray:
    """(21, 3) keypoints in metres from ``.json`` ``{"keypoints": 21 x 3, "unit": "m"|"cm"|"mm"}``
    (no unit: metres) or ``.npy`` (21 x 3, metres), checked for shape, finiteness and a hand's size."""
    p = check_input_file(path, "--keypoints", (".json", ".npy"), "keypoints file")
    unit, unit_given = "m", False
    if p.suffix.lower() == ".npy":
        try:
            raw = np.load(p, allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise SchemaError(f"{p}: not a readable .npy array ({one_line(exc)})") from exc
    else:
        try:
            doc = json.loads(p.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise SchemaError(f"{p}: not valid JSON ({one_line(exc)})") from exc
        if not isinstance(doc, dict) or "keypoints" not in doc:
            raise SchemaError(f"{p}: missing field 'keypoints' (a 21 x 3 list, with 'unit': 'm', 'cm' or 'mm')")
        raw = doc["keypoints"]
        if "unit" in doc:
            unit, unit_given = doc["unit"], True
    if unit not in LENGTH_UNITS:
        raise SchemaError(f"{p}: field 'unit' must be one of {sorted(LENGTH_UNITS)}, got {unit!r}")
    try:
        kp = np.asarray(raw, dtype=float) * LENGTH_UNITS[unit]
    except (TypeError, ValueError) as exc:
        raise SchemaError(f"{p}: field 'keypoints' must be 21 x 3 numbers ({one_line(exc)})") from exc
    if kp.shape != (21, 3) or not np.all(np.isfinite(kp)):
        raise SchemaError(f"{p}: field 'keypoints' must be 21 x 3 finite numbers (21-keypoint order), got shape {kp.shape}")
    check_keypoints_scale(kp, p, unit, unit_given)
    return kp


# ---- meshes ------------------------------------------------------------------------------------
def check_object_extent(extents_m: Iterable[float], source: str) -> None:
    """A mesh read in metres must be the size of a graspable object; ``source`` names the file
    (and flag). The error names the likely unit (millimetres, centimetres) or a room-sized mesh."""
    ext = np.asarray(list(extents_m), dtype=float)
    size = float(ext.max()) if ext.size else 0.0
    if MIN_OBJECT_EXTENT_M <= size <= MAX_OBJECT_EXTENT_M:
        return
    head = f"{source}: the mesh spans {size:.3g} m (largest extent; meshes are read in metres, z up)"
    unit = _likely_length_unit(size, MIN_OBJECT_EXTENT_M, MAX_OBJECT_EXTENT_M)
    if size > MAX_OBJECT_EXTENT_M and (size <= ROOM_EXTENT_M or unit is None):
        tail = f"; in centimetres it would span {size * 1e-2:.3g} m" if unit == "centimetres" else ""
        raise SchemaError(f"{head}: the size of a room or of furniture, not an object a hand grasps "
                          f"({MIN_OBJECT_EXTENT_M}-{MAX_OBJECT_EXTENT_M} m){tail}")
    if unit is not None:
        raise SchemaError(f"{head}, not {MIN_OBJECT_EXTENT_M}-{MAX_OBJECT_EXTENT_M} m: the file looks like it is in {unit}; "
                          f"scale it to metres")
    raise SchemaError(f"{head}: smaller than any object a hand grasps ({MIN_OBJECT_EXTENT_M}-{MAX_OBJECT_EXTENT_M} m)")


# ---- hand states -------------------------------------------------------------------------------
def read_hand_state(path: str | os.PathLike, flag: str = "--hand"):
    """A HandState JSON that carries every required field (:data:`HANDSTATE_REQUIRED_FIELDS`):
    a file without ``hand_pose`` or ``transl`` would otherwise be read as a flat hand at the origin."""
    from photohoi_bench.core.types import HandState

    p = check_input_file(path, flag, (".json",), "HandState file")
    try:
        doc = json.loads(p.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SchemaError(f"{flag} {p}: not valid JSON ({one_line(exc)})") from exc
    if not isinstance(doc, dict):
        raise SchemaError(f"{flag} {p}: expected a HandState object, got a JSON {type(doc).__name__}")
    missing = [f for f in HANDSTATE_REQUIRED_FIELDS if f not in doc]
    if missing:
        raise SchemaError(f"{flag} {p}: HandState lacks field(s) {', '.join(repr(m) for m in missing)} (a HandState carries "
                          f"global_orient (3, axis-angle), hand_pose (45, axis-angle) and transl (3, metres))")
    return HandState.load_json(p)


def check_hand_near_object(transl_world: np.ndarray, bounds_world: np.ndarray, hand_path: str, *, scale: float = 1.0,
                           object_pose_given: bool = False) -> None:
    """The wrist (``transl``: the rig's wrist is its origin) must be within
    :data:`MAX_WRIST_TO_OBJECT_M` (x the hand's scale) of the object's bounding box (2, 3)."""
    t = np.asarray(transl_world, dtype=float)
    lo, hi = np.asarray(bounds_world, dtype=float)
    gap = float(np.linalg.norm(np.maximum(0.0, np.maximum(lo - t, t - hi))))
    limit = MAX_WRIST_TO_OBJECT_M * max(float(scale), 1.0)
    if gap <= limit:
        return
    hint = "; is 'transl' in millimetres?" if gap * 1e-3 <= limit else ""
    if not object_pose_given:
        hint += " Without --object-pose the hand must be in the object's frame."
    raise SchemaError(f"--hand {hand_path}: field 'transl' puts the wrist {gap:.3g} m from the object (a hand that grasps it "
                      f"is within {limit:.2g} m){hint}")


# ---- registries / protocol ---------------------------------------------------------------------
def check_methods(methods: Sequence[str], flag: str = "--methods") -> None:
    """Every method registered (names only: no method code is imported)."""
    from photohoi_bench.methods.registry import METHODS

    if not methods:
        raise SchemaError(f"{flag}: give at least one method (photohoi-bench ls methods)")
    for m in methods:
        try:
            METHODS.metadata(m)
        except PhotoHOIError as exc:
            raise SchemaError(f"{flag}: {exc}") from exc
    dup = sorted({m for m in methods if list(methods).count(m) > 1})
    if dup:
        raise SchemaError(f"{flag}: {', '.join(dup)} given twice")


def check_protocol_selection(protocol: str | None, objects: Sequence[str] | None, trials_per_object: int | None) -> None:
    """The protocol exists, the objects are among its objects, trials per object >= 1."""
    from photohoi_bench.protocol.runner import DEFAULT_PROTOCOL
    from photohoi_bench.protocol.spec import get_protocol

    try:
        proto = get_protocol(protocol or DEFAULT_PROTOCOL)
    except PhotoHOIError as exc:
        raise SchemaError(f"--protocol: {exc}") from exc
    unknown = [o for o in objects or () if o not in proto.objects]
    if unknown:
        raise SchemaError(f"--objects: {', '.join(unknown)} not in {proto.protocol_id} (its objects: {', '.join(proto.objects)})")
    if trials_per_object is not None and trials_per_object < 1:
        raise SchemaError(f"--trials-per-object: expected >= 1, got {trials_per_object}")
