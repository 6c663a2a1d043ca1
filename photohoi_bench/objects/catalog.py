"""The ``OBJECTS`` registry: the 20 procedural tabletop objects, by id."""

from __future__ import annotations

from photohoi_bench.core.registry import Registry
from photohoi_bench.objects import containers, food, household, packaging, utensils
from photohoi_bench.objects.model import ObjectModel

#: object id -> :class:`ObjectModel`; metadata carries the listing fields (no build needed)
OBJECTS: Registry[ObjectModel] = Registry("object")

_MODELS: tuple[ObjectModel, ...] = (
    *containers.MODELS, *packaging.MODELS, *food.MODELS, *utensils.MODELS, *household.MODELS,
)

for _model in _MODELS:
    OBJECTS.register(_model.object_id, _model, display_name=_model.display_name,
                     category=_model.category, receptacle=_model.receptacle,
                     placement_relations=_model.placement_relations,
                     keep_upright=_model.keep_upright, part_names=_model.part_names)

#: the procedural object ids, in catalogue order
OBJECT_IDS: tuple[str, ...] = tuple(m.object_id for m in _MODELS)
