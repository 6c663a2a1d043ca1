"""Display colours of scene objects."""

from __future__ import annotations

from photohoi_bench.core.colors import NAMED_COLORS
from photohoi_bench.core.types import SceneObject


def object_rgba(obj: SceneObject) -> tuple[float, float, float, float]:
    """The scene's colour word if known, else the library object's default colour."""
    if obj.color in NAMED_COLORS:
        return NAMED_COLORS[obj.color]
    from photohoi_bench.objects import object_default_rgba

    return tuple(object_default_rgba(obj.object_id))  # type: ignore[return-value]
