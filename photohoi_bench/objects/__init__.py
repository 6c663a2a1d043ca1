"""Procedural tabletop objects with part labels, and any user mesh through the same interface.

Twenty objects, by id (``OBJECT_IDS``): mug, cup, bottle, can, bowl, plate, tray, cereal_box,
bin, banana, apple, orange, knife, spoon, spatula, jar, sponge, remote, block, marker.

>>> from photohoi_bench.objects import build_object, get_object
>>> mug = build_object("mug")                   # the default instance (cached)
>>> mug.mesh.is_watertight, mug.part_names      # (True, ('body', 'handle', 'rim'))
>>> params = get_object("mug").sample_params(np.random.default_rng(0))
>>> variant = build_object("mug", params)

Every geometry is in the canonical frame (see :mod:`photohoi_bench.objects.model`): z up,
resting on z = 0, xy bounding box centred on the origin, long axes along x with the working end
at +x. ``"mesh:<path>"`` ids (the scene-file spelling of a user mesh) work wherever a library
id does.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping

import numpy as np

from photohoi_bench.objects.catalog import OBJECT_IDS, OBJECTS
from photohoi_bench.objects.model import (
    CATEGORIES, FACE_BUDGET, ObjectGeometry, ObjectModel, ParamSpace, ParamSpec,
)
from photohoi_bench.objects.user import USER_COLOR, load_user_object, user_object_from_mesh

__all__ = [
    "CATEGORIES", "FACE_BUDGET", "OBJECTS", "OBJECT_IDS", "ObjectGeometry", "ObjectModel",
    "ParamSpace", "ParamSpec", "build_object", "clear_cache", "find_object", "get_object",
    "list_objects", "load_user_object", "object_default_rgba", "object_geometry",
    "sample_params", "user_object_from_mesh",
]

USER_MESH_PREFIX = "mesh:"


@functools.lru_cache(maxsize=64)
def _user_model(path: str) -> ObjectModel:
    return load_user_object(path)


def get_object(object_id: str) -> ObjectModel:
    """The model of a library id (did-you-mean error if unknown) or of ``"mesh:<path>"``."""
    if object_id.startswith(USER_MESH_PREFIX):
        return _user_model(object_id[len(USER_MESH_PREFIX):])
    return OBJECTS.get(object_id)


def list_objects(*, category: str | None = None, receptacle: bool | None = None) -> list[str]:
    """Library ids in catalogue order, optionally filtered by category or receptacle-ness."""
    ids = []
    for object_id in OBJECT_IDS:
        meta = OBJECTS.metadata(object_id)
        if category is not None and meta["category"] != category:
            continue
        if receptacle is not None and meta["receptacle"] != receptacle:
            continue
        ids.append(object_id)
    return ids


@functools.lru_cache(maxsize=256)
def _cached_build(object_id: str, params_key: tuple[tuple[str, float], ...]) -> ObjectGeometry:
    return get_object(object_id).build(dict(params_key))


def build_object(object_id: str, params: Mapping[str, float] | None = None) -> ObjectGeometry:
    """Build (or fetch from the in-memory cache) one variant; missing params take defaults.

    Returns a copy whose mesh the caller may modify without touching the cache.
    """
    resolved = get_object(object_id).resolve_params(params)
    return _cached_build(object_id, tuple(sorted(resolved.items()))).copy()


def object_geometry(object_id: str, params: Mapping[str, float] | None = None) -> ObjectGeometry:
    """Alias of :func:`build_object` (the spelling scene files use)."""
    return build_object(object_id, params)


def object_default_rgba(object_id: str) -> tuple[float, float, float, float]:
    """The default rendering colour of an object id (user meshes get a neutral grey, unloaded)."""
    if object_id.startswith(USER_MESH_PREFIX):
        return USER_COLOR
    return OBJECTS.get(object_id).color_rgba


def clear_cache() -> None:
    """Forget cached builds and loaded user meshes (e.g. after a user mesh file changed)."""
    _cached_build.cache_clear()
    _user_model.cache_clear()


@functools.lru_cache(maxsize=1)
def _names_index() -> dict[str, str]:
    index: dict[str, str] = {}
    for object_id in OBJECT_IDS:
        model = OBJECTS.get(object_id)
        for name in (object_id, object_id.replace("_", " "), model.display_name):
            index[name.lower()] = object_id
    for object_id in OBJECT_IDS:  # ids and display names win over synonyms
        for name in OBJECTS.get(object_id).synonyms:
            index.setdefault(name.lower(), object_id)
    return index


def find_object(name: str) -> str | None:
    """The library id an id, display name or synonym refers to (case-insensitive), else None."""
    return _names_index().get(" ".join(name.lower().split()))


def sample_params(object_id: str, rng: np.random.Generator) -> dict[str, float]:
    """Variant parameters of ``object_id`` drawn from ``rng`` (deterministic for its state)."""
    return get_object(object_id).sample_params(rng)
