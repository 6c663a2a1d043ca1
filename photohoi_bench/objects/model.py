"""The object data model: variant parameter spaces, object models and built geometry.

An :class:`ObjectModel` describes one kind of object (``"mug"``): its metadata, its default
density, a typed :class:`ParamSpace` of variant parameters, and a builder, a pure function of
those parameters. ``model.build(params)`` gives an :class:`ObjectGeometry`: a watertight mesh in
the object's canonical frame with one part label per face.

Canonical frame (every object, procedural or user mesh): right-handed, z up, the object resting
on z = 0 (its lowest vertex at exactly z = 0), the centre of its xy bounding box at x = y = 0.
Objects with a long axis lie along x with their working end (blade, bowl, tip, cap, stem,
buttons) towards +x; a mug's handle points along +x; a box's widest side faces -y.
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
import trimesh

from photohoi_bench.core.errors import MeshError, SchemaError
from photohoi_bench.objects._solid import Solid

SCHEMA_VERSION = 1

#: the face-count range every procedural object is built within (keeps CoACD and SDFs fast)
FACE_BUDGET = (500, 5000)

#: object categories used by the library
CATEGORIES = ("container", "tableware", "packaging", "food", "utensil", "household", "toy",
              "tool", "user")

RGBA = tuple[float, float, float, float]


# ----------------------------------------------------------------------------------------------
# Variant parameters
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ParamSpec:
    """One variant parameter: its default, inclusive range, unit and meaning.

    ``integer`` parameters are sampled uniformly among the integers of [low, high]; the others
    uniformly on [low, high]. Lengths are in metres, angles in radians, ratios unitless.
    """

    name: str
    default: float
    low: float
    high: float
    unit: str
    description: str
    integer: bool = False

    def __post_init__(self) -> None:
        if not (self.low <= self.default <= self.high):
            raise SchemaError(f"ParamSpec {self.name!r}: default {self.default} outside "
                              f"[{self.low}, {self.high}]")

    def to_dict(self) -> dict:
        return {"name": self.name, "default": self.default, "low": self.low, "high": self.high,
                "unit": self.unit, "description": self.description, "integer": self.integer}


@dataclass(frozen=True)
class ParamSpace:
    """An ordered set of :class:`ParamSpec`; sampling draws them in this order."""

    specs: tuple[ParamSpec, ...] = ()

    def __post_init__(self) -> None:
        names = [s.name for s in self.specs]
        if len(set(names)) != len(names):
            raise SchemaError(f"ParamSpace: duplicate parameter names in {names}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.specs)

    def spec(self, name: str) -> ParamSpec:
        for s in self.specs:
            if s.name == name:
                return s
        raise SchemaError(f"unknown parameter {name!r} (expected one of {list(self.names)})")

    def defaults(self) -> dict[str, float]:
        return {s.name: float(s.default) for s in self.specs}

    def sample(self, rng: np.random.Generator) -> dict[str, float]:
        """Draw every parameter from ``rng`` (same generator state -> same parameters)."""
        values = {}
        for s in self.specs:
            if s.integer:
                values[s.name] = float(rng.integers(int(s.low), int(s.high) + 1))
            else:
                values[s.name] = float(rng.uniform(s.low, s.high))
        return values

    def resolve(self, params: Mapping[str, float] | None,
                owner: str = "object") -> dict[str, float]:
        """Defaults overridden by ``params``; unknown names or out-of-range values are errors."""
        values = self.defaults()
        for name, value in (params or {}).items():
            if name not in values:
                raise SchemaError(f"{owner}: unknown parameter {name!r} "
                                  f"(expected one of {list(self.names)})")
            spec = self.spec(name)
            value = float(value)
            tol = 1e-9 * max(1.0, abs(spec.high))
            if not math.isfinite(value) or value < spec.low - tol or value > spec.high + tol:
                raise SchemaError(f"{owner}: parameter {name!r} = {value} outside "
                                  f"[{spec.low}, {spec.high}] {spec.unit}")
            values[name] = round(value) if spec.integer else value
        return values

    def to_dict(self) -> dict:
        return {"specs": [s.to_dict() for s in self.specs]}


# ----------------------------------------------------------------------------------------------
# Builder output and built geometry
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class RawShape:
    """What a builder returns: a labelled solid in any frame plus named anchor points there."""

    solid: Solid
    anchors: Mapping[str, tuple[float, float, float]] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class ObjectGeometry:
    """A built object in its canonical frame.

    mesh: watertight ``trimesh.Trimesh`` (metres). face_labels: (F,) int32, indices into
    ``part_names``; every part has at least one face. anchors: name -> (3,) float64 points in the
    canonical frame (``cavity_floor`` is the centre of a receptacle's inner floor / support top,
    ``rim_top`` the centre of its opening at rim height, ``wall_interior`` a point inside the
    wall material). ``params`` are the resolved variant parameters it was built from.
    """

    object_id: str
    mesh: trimesh.Trimesh
    face_labels: np.ndarray
    part_names: tuple[str, ...]
    density_kg_m3: float
    params: Mapping[str, float]
    anchors: Mapping[str, np.ndarray]
    schema_version: int = SCHEMA_VERSION

    @property
    def volume_m3(self) -> float:
        return float(self.mesh.volume)

    @property
    def mass_kg(self) -> float:
        """volume x density (the density may be an effective one, see the model's note)."""
        return self.volume_m3 * self.density_kg_m3

    @property
    def extents(self) -> np.ndarray:
        """(3,) bounding-box size in metres."""
        return np.asarray(self.mesh.extents, dtype=np.float64)

    @property
    def center_of_mass(self) -> np.ndarray:
        return np.asarray(self.mesh.center_mass, dtype=np.float64)

    def part_index(self, name: str) -> int:
        try:
            return self.part_names.index(name)
        except ValueError:
            raise SchemaError(f"{self.object_id}: unknown part {name!r} "
                              f"(parts: {list(self.part_names)})") from None

    def part_mask(self, name: str) -> np.ndarray:
        """(F,) bool: the faces of part ``name``."""
        return self.face_labels == self.part_index(name)

    def part_submesh(self, name: str) -> trimesh.Trimesh:
        """The faces of one part as their own (open) mesh."""
        faces = np.flatnonzero(self.part_mask(name))
        return self.mesh.submesh([faces], append=True)

    def part_areas(self) -> dict[str, float]:
        """part name -> surface area in m^2."""
        areas = np.bincount(self.face_labels, weights=self.mesh.area_faces,
                            minlength=len(self.part_names))
        return {name: float(a) for name, a in zip(self.part_names, areas)}

    def vertex_labels(self) -> np.ndarray:
        """(V,) int32: for each vertex, the label of its largest incident face."""
        order = np.argsort(self.mesh.area_faces, kind="stable")
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        best = np.full(len(self.mesh.vertices), -1, dtype=np.int64)
        np.maximum.at(best, self.mesh.faces.ravel(), np.repeat(rank, 3))
        labels = np.zeros(len(best), dtype=np.int32)
        used = best >= 0
        labels[used] = self.face_labels[order[best[used]]]
        return labels

    def copy(self) -> ObjectGeometry:
        """A copy with its own mesh (the label and anchor arrays are read-only and shared)."""
        return ObjectGeometry(self.object_id, self.mesh.copy(), self.face_labels, self.part_names,
                              self.density_kg_m3, self.params, self.anchors, self.schema_version)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """NPZ-ready arrays (no pickles): vertices, faces, labels, part names, density, anchors."""
        arrays = {
            "schema_version": np.array(self.schema_version),
            "object_id": np.array(self.object_id),
            "vertices": np.asarray(self.mesh.vertices, dtype=np.float64),
            "faces": np.asarray(self.mesh.faces, dtype=np.int64),
            "face_labels": np.asarray(self.face_labels, dtype=np.int32),
            "part_names": np.array(self.part_names),
            "density_kg_m3": np.array(self.density_kg_m3),
            "param_names": np.array(list(self.params), dtype=str),
            "param_values": np.array(list(self.params.values()), dtype=np.float64),
            "anchor_names": np.array(list(self.anchors), dtype=str),
            "anchor_points": np.array(list(self.anchors.values()), dtype=np.float64).reshape(-1, 3),
        }
        return arrays

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> ObjectGeometry:
        version = int(arrays["schema_version"])
        if version != SCHEMA_VERSION:
            raise SchemaError(f"ObjectGeometry.schema_version: expected {SCHEMA_VERSION}, "
                              f"got {version}")
        mesh = trimesh.Trimesh(arrays["vertices"], arrays["faces"], process=False)
        labels = _readonly(np.asarray(arrays["face_labels"], dtype=np.int32))
        params = dict(zip([str(n) for n in arrays["param_names"]],
                          [float(v) for v in arrays["param_values"]]))
        anchors = {str(n): _readonly(np.asarray(p, dtype=np.float64))
                   for n, p in zip(arrays["anchor_names"], arrays["anchor_points"])}
        return cls(str(arrays["object_id"]), mesh, labels,
                   tuple(str(n) for n in arrays["part_names"]), float(arrays["density_kg_m3"]),
                   types.MappingProxyType(params), types.MappingProxyType(anchors))


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def canonical_geometry(object_id: str, raw: RawShape, part_names: tuple[str, ...],
                       density_kg_m3: float, params: Mapping[str, float],
                       require_all_parts: bool = True,
                       require_single_body: bool = True) -> ObjectGeometry:
    """Move a builder's solid into the canonical frame and check it is a valid single solid.

    Raises :class:`MeshError` (naming the object and parameters) if the result is not
    watertight, not a positive volume, not one body, or a declared part has no face.
    """
    solid = raw.solid
    lo, hi = solid.vertices.min(axis=0), solid.vertices.max(axis=0)
    offset = np.array([-(lo[0] + hi[0]) / 2.0, -(lo[1] + hi[1]) / 2.0, -lo[2]])
    vertices = solid.vertices + offset
    vertices[:, 2] = np.maximum(vertices[:, 2], 0.0)  # exact zero despite rounding
    mesh = trimesh.Trimesh(vertices, solid.faces, process=False)
    labels = np.asarray(solid.labels, dtype=np.int32)
    where = f"object {object_id!r} with params {dict(params)}"
    if labels.shape != (len(mesh.faces),):
        raise MeshError(f"{where}: {labels.shape} labels for {len(mesh.faces)} faces")
    if labels.min() < 0 or labels.max() >= len(part_names):
        raise MeshError(f"{where}: face label outside the parts {part_names}")
    if not mesh.is_watertight or not mesh.is_volume or mesh.volume <= 0:
        raise MeshError(f"{where}: the built mesh is not a closed positive volume")
    if require_single_body and mesh.body_count != 1:
        raise MeshError(f"{where}: the built mesh has {mesh.body_count} bodies, expected 1")
    if require_all_parts:
        missing = [n for i, n in enumerate(part_names) if not np.any(labels == i)]
        if missing:
            raise MeshError(f"{where}: parts {missing} have no faces")
    anchors = {name: _readonly(np.asarray(p, dtype=np.float64) + offset)
               for name, p in raw.anchors.items()}
    return ObjectGeometry(object_id, mesh, _readonly(labels), tuple(part_names),
                          float(density_kg_m3), types.MappingProxyType(dict(params)),
                          types.MappingProxyType(anchors))


# ----------------------------------------------------------------------------------------------
# The object model
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ObjectModel:
    """One kind of object: metadata, density, variant space and a pure geometry builder.

    ``builder(params) -> RawShape`` takes the resolved parameter dict. ``receptacle`` says the
    object can be a goal ("put X in/on it") with ``placement_relations`` ("in" for a cavity,
    "on" for a support surface); ``keep_upright`` that it should stay upright when carried.
    ``density_is_effective``: the density is the total mass over the closed volume of a solid
    that is hollow or filled in reality (a full can, a box of cereal), not a material density.
    ``single_body``: every build is one connected solid (true of all procedural objects).
    """

    object_id: str
    display_name: str
    category: str
    part_names: tuple[str, ...]
    builder: Callable[[Mapping[str, float]], RawShape]
    param_space: ParamSpace
    density_kg_m3: float
    density_note: str
    density_is_effective: bool
    color_rgba: RGBA
    frame_note: str
    description: str = ""
    synonyms: tuple[str, ...] = ()
    receptacle: bool = False
    placement_relations: tuple[str, ...] = ()
    keep_upright: bool = False
    grasp_parts: tuple[str, ...] = ()
    part_colors_rgba: tuple[tuple[str, RGBA], ...] = ()
    source: str = "procedural"
    single_body: bool = True
    schema_version: int = SCHEMA_VERSION

    def __post_init__(self) -> None:
        if self.category not in CATEGORIES:
            raise SchemaError(f"ObjectModel[{self.object_id}].category: {self.category!r} not in "
                              f"{CATEGORIES}")
        if self.density_kg_m3 <= 0:
            raise SchemaError(f"ObjectModel[{self.object_id}].density_kg_m3: must be positive")
        for part in (*self.grasp_parts, *(p for p, _ in self.part_colors_rgba)):
            if part not in self.part_names:
                raise SchemaError(f"ObjectModel[{self.object_id}]: part {part!r} not in "
                                  f"{self.part_names}")
        if self.receptacle and not self.placement_relations:
            raise SchemaError(f"ObjectModel[{self.object_id}]: a receptacle needs "
                              "placement_relations")

    @property
    def is_receptacle(self) -> bool:
        """Alias of ``receptacle`` (the spelling the CLI listing uses)."""
        return self.receptacle

    @property
    def density(self) -> float:
        """Alias of ``density_kg_m3``."""
        return self.density_kg_m3

    def default_params(self) -> dict[str, float]:
        return self.param_space.defaults()

    def sample_params(self, rng: np.random.Generator) -> dict[str, float]:
        return self.param_space.sample(rng)

    def resolve_params(self, params: Mapping[str, float] | None = None) -> dict[str, float]:
        return self.param_space.resolve(params, owner=self.object_id)

    def build(self, params: Mapping[str, float] | None = None) -> ObjectGeometry:
        """Build the variant ``params`` (missing names take their defaults; uncached)."""
        resolved = self.resolve_params(params)
        raw = self.builder(resolved)
        return canonical_geometry(self.object_id, raw, self.part_names, self.density_kg_m3,
                                  resolved, require_single_body=self.single_body)

    def part_color(self, part: str) -> RGBA:
        return dict(self.part_colors_rgba).get(part, self.color_rgba)

    def metadata(self) -> dict:
        """A JSON-ready description (everything but the builder)."""
        return {
            "object_id": self.object_id, "display_name": self.display_name,
            "category": self.category, "part_names": list(self.part_names),
            "synonyms": list(self.synonyms), "description": self.description,
            "density_kg_m3": self.density_kg_m3, "density_note": self.density_note,
            "density_is_effective": self.density_is_effective,
            "receptacle": self.receptacle, "placement_relations": list(self.placement_relations),
            "keep_upright": self.keep_upright, "grasp_parts": list(self.grasp_parts),
            "color_rgba": list(self.color_rgba),
            "part_colors_rgba": {p: list(c) for p, c in self.part_colors_rgba},
            "frame_note": self.frame_note, "source": self.source, "single_body": self.single_body,
            "param_space": self.param_space.to_dict(), "schema_version": self.schema_version,
        }
