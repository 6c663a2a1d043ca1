"""The training-shape corpus: variants of the procedural objects plus primitives, protocol held out.

A corpus is a deterministic list of :class:`ShapeSpec` (a pure function of its seed and sizes):

- **library variants**: for each of the 20 procedural objects, ``variants_per_object`` parameter
  sets drawn with ``ObjectModel.sample_params`` and an overall scale uniform in
  ``LIBRARY_SCALE_RANGE``; part labels are the object's own (``mug``: body/handle/rim, ...);
- **primitives** (``PRIMITIVE_KINDS``): boxes, cylinders, spheres (ellipsoids) and superquadrics,
  ``primitives_per_kind`` each, with sizes in hand-graspable ranges (``PRIMITIVE_SIZE_RANGE``).
  Their parts are ``side`` / ``top`` / ``bottom`` by face normal (``|n_z| < 0.7`` is side), so the
  task rules (place -> leave the bottom free, ...) apply to them too.

**Held-out protocol instances**: every (object id, resolved params, scale) of the protocol scenes
(``scenes/*.yaml``, :func:`protocol_instances`) is excluded, and so is every *near* duplicate: a
library variant whose parameters all lie within ``HOLDOUT_TOLERANCE`` (as a fraction of each
parameter's range) of a protocol instance's and whose scale is within the same fraction of it.
A rejected draw is replaced by the next draw of the same stream, so the corpus keeps its size.

Every shape has a content key (:attr:`ShapeSpec.key`, rounded parameters) and the corpus has no
two shapes with the same key.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import types
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.objects import OBJECT_IDS, ObjectGeometry, build_object, get_object

__all__ = [
    "HOLDOUT_TOLERANCE", "LIBRARY_SCALE_RANGE", "PRIMITIVE_KINDS", "PRIMITIVE_PARTS", "ShapeSpec",
    "build_corpus", "build_shape", "is_held_out", "primitive_geometry", "protocol_instances",
]

PRIMITIVE_KINDS = ("box", "cylinder", "sphere", "superquadric")
PRIMITIVE_PARTS = ("side", "top", "bottom")
#: overall scale of library variants (on top of their sampled parameters)
LIBRARY_SCALE_RANGE = (0.85, 1.15)
#: primitive half-extents (m): graspable by one hand (5-11 cm wide at most)
PRIMITIVE_SIZE_RANGE = {"half_x": (0.012, 0.055), "half_y": (0.012, 0.045), "half_z": (0.015, 0.07)}
#: superquadric exponents (1 = ellipsoid, -> 0 box-like, 2 = octahedron-like)
SUPERQUADRIC_EXPONENT_RANGE = (0.25, 1.6)
#: primitive density (kg/m^3), a plastic / wood solid
PRIMITIVE_DENSITY = 600.0
#: near-duplicate tolerance of the protocol hold-out (fraction of each parameter's range)
HOLDOUT_TOLERANCE = 0.02
_KEY_DECIMALS = 6


@dataclass(frozen=True)
class ShapeSpec:
    """One training shape.

    shape_id: ``"<index>-<object or primitive kind>"`` (stable for a corpus seed); source:
    ``"library"`` or ``"primitive"``; object_id: the library id or ``"primitive:<kind>"``;
    category: the library category or ``"primitive"``; params: resolved variant parameters
    (library) or primitive sizes (m) / exponents; scale: uniform scale of the canonical mesh.
    """

    shape_id: str
    source: str
    object_id: str
    category: str
    params: dict[str, float] = field(default_factory=dict)
    scale: float = 1.0

    @property
    def key(self) -> tuple:
        """Content key (id, rounded params, rounded scale): equal keys = the same shape."""
        return (self.object_id, tuple(sorted((k, round(v, _KEY_DECIMALS)) for k, v in self.params.items())),
                round(self.scale, _KEY_DECIMALS))

    def to_dict(self) -> dict:
        return {"shape_id": self.shape_id, "source": self.source, "object_id": self.object_id,
                "category": self.category, "params": dict(self.params), "scale": self.scale}

    @staticmethod
    def from_dict(d: dict) -> ShapeSpec:
        try:
            return ShapeSpec(str(d["shape_id"]), str(d["source"]), str(d["object_id"]), str(d["category"]),
                             {str(k): float(v) for k, v in d["params"].items()}, float(d["scale"]))
        except KeyError as e:
            raise SchemaError(f"ShapeSpec: missing field {e.args[0]!r}") from None

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.key, sort_keys=True).encode()).hexdigest()[:16]


# ----------------------------------------------------------------------------------------------
# protocol hold-out
# ----------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=4)
def _protocol_instances_cached(scenes_dir: str | None) -> tuple[tuple[str, tuple, float], ...]:
    from photohoi_bench.recover.scene_files import load_scene_file, scene_paths

    out = set()
    for path in scene_paths(scenes_dir).values():
        scene = load_scene_file(path)
        for obj in scene.objects:
            if obj.object_id.startswith("mesh:"):
                continue
            resolved = get_object(obj.object_id).resolve_params(obj.params)
            out.add((obj.object_id, tuple(sorted(resolved.items())), float(obj.pose.scale)))
    return tuple(sorted(out))


def protocol_instances(scenes_dir: str | Path | None = None) -> list[tuple[str, dict[str, float], float]]:
    """Every (library object id, resolved params, scale) used by the protocol scene files."""
    return [(o, dict(p), s) for o, p, s in _protocol_instances_cached(None if scenes_dir is None else str(scenes_dir))]


def is_held_out(spec: ShapeSpec, instances: list[tuple[str, dict[str, float], float]],
                tolerance: float = HOLDOUT_TOLERANCE) -> bool:
    """True if ``spec`` is a protocol instance or within ``tolerance`` of one (see module doc)."""
    if spec.source != "library":
        return False
    space = get_object(spec.object_id).param_space
    for object_id, params, scale in instances:
        if object_id != spec.object_id:
            continue
        if abs(spec.scale - scale) > tolerance * max(abs(scale), 1e-9) + 1e-12:
            continue
        close = True
        for s in space.specs:
            span = max(s.high - s.low, 1e-12)
            if abs(spec.params.get(s.name, s.default) - params.get(s.name, s.default)) > tolerance * span + 1e-12:
                close = False
                break
        if close:
            return True
    return False


# ----------------------------------------------------------------------------------------------
# the corpus
# ----------------------------------------------------------------------------------------------
def _sample_primitive(kind: str, rng: np.random.Generator) -> dict[str, float]:
    p = {name: float(rng.uniform(*rng_range)) for name, rng_range in PRIMITIVE_SIZE_RANGE.items()}
    if kind == "cylinder":
        p["half_y"] = p["half_x"] = min(p["half_x"], 0.045)
    elif kind == "sphere":
        p["half_y"] = float(np.clip(p["half_x"] * rng.uniform(0.8, 1.2), 0.012, 0.055))
        p["half_z"] = float(np.clip(p["half_x"] * rng.uniform(0.8, 1.2), 0.012, 0.055))
    elif kind == "superquadric":
        p["e1"] = float(rng.uniform(*SUPERQUADRIC_EXPONENT_RANGE))
        p["e2"] = float(rng.uniform(*SUPERQUADRIC_EXPONENT_RANGE))
    return p


def build_corpus(*, seed: int = 0, variants_per_object: int = 40, primitives_per_kind: int = 60,
                 scenes_dir: str | Path | None = None, max_draws_per_shape: int = 20) -> list[ShapeSpec]:
    """The deterministic corpus (library variants first, object by object, then primitives).

    With the defaults: 20 x 40 + 4 x 60 = 1,040 distinct shapes. Each object / primitive kind
    draws from its own stream ``SeedSequence([seed, stream])``, so changing one count does not
    reshuffle the others. Protocol instances and near-duplicates are skipped (module doc).
    """
    instances = protocol_instances(scenes_dir)
    specs: list[ShapeSpec] = []
    seen: set = set()

    def add(spec_fn, count: int, stream: int) -> None:
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), stream]))
        made = 0
        for _ in range(count * max_draws_per_shape):
            if made == count:
                break
            spec = spec_fn(rng, len(specs))
            if spec.key in seen or is_held_out(spec, instances):
                continue
            seen.add(spec.key)
            specs.append(spec)
            made += 1

    for k, object_id in enumerate(OBJECT_IDS):
        model = get_object(object_id)

        def lib(rng, index, model=model, object_id=object_id):
            params = model.resolve_params(model.sample_params(rng))
            scale = float(rng.uniform(*LIBRARY_SCALE_RANGE))
            return ShapeSpec(f"{index:05d}-{object_id}", "library", object_id, model.category, params, scale)

        add(lib, variants_per_object, 1 + k)
    for k, kind in enumerate(PRIMITIVE_KINDS):
        def prim(rng, index, kind=kind):
            return ShapeSpec(f"{index:05d}-{kind}", "primitive", f"primitive:{kind}", "primitive",
                             _sample_primitive(kind, rng), 1.0)

        add(prim, primitives_per_kind, 1000 + k)
    return specs


# ----------------------------------------------------------------------------------------------
# geometry
# ----------------------------------------------------------------------------------------------
def _superquadric_radius(d: np.ndarray, a: float, b: float, c: float, e1: float, e2: float) -> np.ndarray:
    """Radial distance of the superquadric surface along unit directions d (N, 3) -> (N,)."""
    x, y, z = np.abs(d[:, 0]) / a, np.abs(d[:, 1]) / b, np.abs(d[:, 2]) / c
    f = (np.power(x + 1e-12, 2.0 / e2) + np.power(y + 1e-12, 2.0 / e2)) ** (e2 / e1) + np.power(z + 1e-12, 2.0 / e1)
    return np.power(f, -e1 / 2.0)


def primitive_geometry(kind: str, params: dict[str, float]) -> ObjectGeometry:
    """A primitive in the canonical frame (resting on z = 0, xy-centred) with side/top/bottom parts.

    box: ``trimesh.creation.box`` subdivided to ~2 cm edges; cylinder: 48 segments; sphere
    (ellipsoid) and superquadric: a subdivided icosphere whose vertices are moved radially onto
    the surface (star-shaped, so the mesh stays closed and un-folded).
    """
    hx, hy, hz = params["half_x"], params["half_y"], params["half_z"]
    if kind == "box":
        mesh = trimesh.creation.box(extents=(2 * hx, 2 * hy, 2 * hz))
        for _ in range(3):
            if mesh.edges_unique_length.max() <= 0.02:
                break
            mesh = mesh.subdivide()
    elif kind == "cylinder":
        mesh = trimesh.creation.cylinder(radius=hx, height=2 * hz, sections=48)
    elif kind in ("sphere", "superquadric"):
        sphere = trimesh.creation.icosphere(subdivisions=4)
        d = np.asarray(sphere.vertices, dtype=np.float64)
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        e1, e2 = (1.0, 1.0) if kind == "sphere" else (params["e1"], params["e2"])
        r = _superquadric_radius(d, hx, hy, hz, e1, e2)
        mesh = trimesh.Trimesh(d * r[:, None], sphere.faces, process=False)
    else:
        raise SchemaError(f"primitive kind {kind!r} not in {PRIMITIVE_KINDS}")
    mesh = trimesh.Trimesh(np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces), process=True)
    if mesh.volume < 0:
        mesh.invert()
    lo, hi = mesh.bounds
    mesh.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    normals = mesh.face_normals
    labels = np.zeros(len(mesh.faces), dtype=np.int32)  # side
    labels[normals[:, 2] >= 0.7] = 1  # top
    labels[normals[:, 2] <= -0.7] = 2  # bottom
    labels.setflags(write=False)
    height = float(mesh.bounds[1, 2])
    anchors = {"bottom_centre": np.zeros(3), "top_centre": np.array([0.0, 0.0, height])}
    for a in anchors.values():
        a.setflags(write=False)
    return ObjectGeometry(f"primitive:{kind}", mesh, labels, PRIMITIVE_PARTS, PRIMITIVE_DENSITY,
                          types.MappingProxyType(dict(params)), types.MappingProxyType(anchors))


def build_shape(spec: ShapeSpec) -> ObjectGeometry:
    """The geometry of a corpus shape (canonical frame, scale applied, part labels carried)."""
    if spec.source == "primitive":
        return primitive_geometry(spec.object_id.split(":", 1)[1], spec.params)
    geom = build_object(spec.object_id, spec.params)
    if not math.isclose(spec.scale, 1.0):
        geom.mesh.apply_scale(spec.scale)
        anchors = {}
        for name, p in geom.anchors.items():
            a = np.asarray(p, np.float64) * spec.scale
            a.setflags(write=False)
            anchors[name] = a
        geom = ObjectGeometry(geom.object_id, geom.mesh, geom.face_labels, geom.part_names, geom.density_kg_m3,
                              geom.params, types.MappingProxyType(anchors))
    return geom
