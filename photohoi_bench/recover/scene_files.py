"""Scene files: the recovered task-relevant scenes of the protocol, read from ``scenes/*.yaml``.

A scene file is the file form of a recovered :class:`~photohoi_bench.core.types.Scene` (every
method of the protocol is given the same recovered scene, as in the paper). Format
``photohoi-scene/v1`` (documented with an example in ``scenes/README.md``; the JSON Schema is
:data:`SCENE_FILE_SCHEMA`)::

    format: photohoi-scene/v1
    scene_id: kitchen-01
    description: free text
    support: {id: table, center_xy: [0, 0], size: [1.2, 0.8], top_height: 0.75, thickness: 0.04}
    camera: {eye: [x, y, z], target: [x, y, z], fov_y_deg: 55, width: 640, height: 480}
    objects:
      - {id: banana-1, object: banana, position: [x, y, z], yaw_deg: 30, scale: 1.0, color: yellow}
    instructions:
      - id: i1
        text: "I am hungry, put the banana on the plate"
        task: {action: place, interaction: banana-1, goal: plate-1, relation: on}

User-facing angles are degrees; everything inside is SI. An object's ``position`` is where its
canonical origin goes (library objects rest on z = 0 in their canonical frame, so an upright
object on the table has ``z = top_height``); ``rpy_deg`` (roll, pitch, yaw, extrinsic XYZ) may
replace ``yaw_deg``. ``object`` is a library id (``photohoi-bench ls objects``) or ``mesh:PATH``
(relative to the scene file).

Validation happens in three layers, each error naming the file and field:
1. structure (JSON Schema), 2. references (known object ids, instruction tasks naming objects of
the scene), 3. physical consistency (:func:`check_physical_consistency`): every object rests on
the support with gap and penetration <= :data:`SUPPORT_TOLERANCE`, lies within the table top, and
no two objects interpenetrate by more than :data:`INTERPENETRATION_TOLERANCE_M3`.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from pathlib import Path

import jsonschema
import numpy as np
import yaml

from photohoi_bench.core.errors import PhotoHOIError, SceneFileError, SchemaError
from photohoi_bench.core.types import (
    ACTIONS,
    RELATIONS,
    Camera,
    Instruction,
    Scene,
    SceneObject,
    SimilarityTransform,
    SupportSurface,
    TaskSpec,
)

logger = logging.getLogger(__name__)

SCENE_FORMAT = "photohoi-scene/v1"
SCENES_DIR_ENV_VAR = "PHOTOHOI_SCENES_DIR"

# Resting contact: the lowest point of each object is within 1 mm of the support plane (issue #2).
SUPPORT_TOLERANCE = 1e-3
# Two objects may share at most 1 mm^3 of volume (boolean intersection; numerical slack only).
INTERPENETRATION_TOLERANCE_M3 = 1e-9

_VEC2 = {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}
_VEC3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
_ID = {"type": "string", "pattern": "^[a-z0-9][a-z0-9_-]*$"}

SCENE_FILE_SCHEMA: dict = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "photohoi-bench scene file",
    "type": "object",
    "required": ["format", "scene_id", "support", "camera", "objects", "instructions"],
    "additionalProperties": False,
    "properties": {
        "format": {"const": SCENE_FORMAT},
        "scene_id": _ID,
        "description": {"type": "string"},
        "support": {
            "type": "object",
            "required": ["id", "size", "top_height"],
            "additionalProperties": False,
            "properties": {
                "id": _ID,
                "center_xy": _VEC2,
                "size": _VEC2,
                "top_height": {"type": "number"},
                "thickness": {"type": "number", "exclusiveMinimum": 0},
            },
        },
        "camera": {
            "type": "object",
            "required": ["eye", "target"],
            "additionalProperties": False,
            "properties": {
                "eye": _VEC3,
                "target": _VEC3,
                "fov_y_deg": {"type": "number", "exclusiveMinimum": 0, "exclusiveMaximum": 180},
                "width": {"type": "integer", "minimum": 16},
                "height": {"type": "integer", "minimum": 16},
            },
        },
        "objects": {
            "type": "array",
            "minItems": 1,
            "items": {
                "type": "object",
                "required": ["id", "object", "position"],
                "additionalProperties": False,
                "properties": {
                    "id": _ID,
                    "object": {"type": "string", "minLength": 1},
                    "position": _VEC3,
                    "yaw_deg": {"type": "number"},
                    "rpy_deg": _VEC3,
                    "scale": {"type": "number", "exclusiveMinimum": 0},
                    "params": {"type": "object", "additionalProperties": {"type": "number"}},
                    "color": {"type": "string"},
                    "attributes": {"type": "object", "additionalProperties": {"type": "string"}},
                },
                "not": {"required": ["yaw_deg", "rpy_deg"]},
            },
        },
        "instructions": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["id", "text", "task"],
                "additionalProperties": False,
                "properties": {
                    "id": _ID,
                    "text": {"type": "string", "minLength": 1},
                    "task": {
                        "type": "object",
                        "required": ["action", "interaction", "relation"],
                        "additionalProperties": False,
                        "properties": {
                            "action": {"enum": list(ACTIONS)},
                            "interaction": _ID,
                            "goal": {"anyOf": [_ID, {"type": "null"}]},
                            "relation": {"enum": list(RELATIONS)},
                            "task_objects": {"type": "array", "items": _ID},
                        },
                    },
                },
            },
        },
    },
}


@dataclass(frozen=True)
class ValidationReport:
    """Per-file outcome of :func:`validate_scene_file` (what ``photohoi-bench validate`` prints)."""

    path: str
    ok: bool
    errors: tuple[str, ...] = ()
    scene_id: str | None = None
    figures: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"path": self.path, "kind": "scene", "ok": self.ok, "errors": list(self.errors), "scene_id": self.scene_id, **self.figures}


def default_scenes_dir() -> Path:
    """``$PHOTOHOI_SCENES_DIR`` or the repository's ``scenes/`` folder."""
    env = os.environ.get(SCENES_DIR_ENV_VAR)
    return Path(env) if env else Path(__file__).resolve().parents[2] / "scenes"


def scene_paths(scenes_dir: str | os.PathLike | None = None) -> dict[str, Path]:
    """Scene id -> file, for every ``*.yaml`` in the scenes folder (sorted by id)."""
    folder = Path(scenes_dir) if scenes_dir is not None else default_scenes_dir()
    if not folder.is_dir():
        raise SceneFileError(f"{folder}: scenes folder not found (set {SCENES_DIR_ENV_VAR})")
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def load_scene(scene_id: str, scenes_dir: str | os.PathLike | None = None, *, check_physics: bool = False) -> Scene:
    """Load a protocol scene by id (did-you-mean error for an unknown id)."""
    from photohoi_bench.core.registry import Registry

    paths = scene_paths(scenes_dir)
    registry: Registry[Path] = Registry("scene")
    for sid, p in paths.items():
        registry.register(sid, p)
    return load_scene_file(registry.get(scene_id), check_physics=check_physics)


def _rotation_from_fields(entry: dict) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    if "rpy_deg" in entry:
        return Rotation.from_euler("xyz", entry["rpy_deg"], degrees=True).as_matrix()
    return Rotation.from_euler("z", entry.get("yaw_deg", 0.0), degrees=True).as_matrix()


def parse_scene_dict(data: object, source: str = "<scene>") -> Scene:
    """Structure and reference validation; returns the Scene (no geometry is built)."""
    validator = jsonschema.Draft202012Validator(SCENE_FILE_SCHEMA)
    errors = sorted(validator.iter_errors(data), key=lambda e: list(e.absolute_path))
    if errors:
        msgs = [f"{source}: {_json_path(e.absolute_path)}: {e.message}" for e in errors[:10]]
        raise SceneFileError("\n".join(msgs))
    assert isinstance(data, dict)
    sup = data["support"]
    support = SupportSurface(
        instance_id=sup["id"],
        center_xy=np.array(sup.get("center_xy", [0.0, 0.0])),
        size=np.array(sup["size"]),
        top_height=float(sup["top_height"]),
        thickness=float(sup.get("thickness", 0.04)),
    )
    cam = data["camera"]
    camera = Camera.look_at(
        cam["eye"], cam["target"], width=cam.get("width", 640), height=cam.get("height", 480), fov_y_deg=cam.get("fov_y_deg", 55.0)
    )
    objects = []
    for i, entry in enumerate(data["objects"]):
        objects.append(
            SceneObject(
                instance_id=entry["id"],
                object_id=_resolve_object_ref(entry["object"], source),
                pose=SimilarityTransform(_rotation_from_fields(entry), np.array(entry["position"], dtype=float), float(entry.get("scale", 1.0))),
                params={k: float(v) for k, v in entry.get("params", {}).items()},
                color=entry.get("color", ""),
                attributes=dict(entry.get("attributes", {})),
            )
        )
    _check_object_ids(objects, source)
    instructions = []
    for i, entry in enumerate(data["instructions"]):
        t = entry["task"]
        where = f"{source}: instructions[{i}] ({entry['id']}).task"
        try:
            task = TaskSpec(
                action=t["action"],
                interaction_object=t["interaction"],
                relation=t["relation"],
                goal_object=t.get("goal"),
                task_objects=tuple(t.get("task_objects", [t["interaction"]] + ([t["goal"]] if t.get("goal") else []))),
            )
        except SchemaError as exc:
            raise SceneFileError(f"{where}: {exc}") from exc
        known = {o.instance_id for o in objects}
        for ref in task.referenced_objects():
            if ref not in known:
                raise SceneFileError(f"{where}: names object {ref!r}, which is not in the scene (objects: {', '.join(sorted(known))})")
        instructions.append(Instruction(entry["id"], entry["text"], task))
    ids = [ins.instruction_id for ins in instructions]
    if len(set(ids)) != len(ids):
        raise SceneFileError(f"{source}: instructions: duplicate instruction ids")
    try:
        return Scene(data["scene_id"], support, tuple(objects), camera, tuple(instructions), data.get("description", ""))
    except SchemaError as exc:
        raise SceneFileError(f"{source}: {exc}") from exc


def _json_path(path) -> str:
    out = "$"
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else f".{p}"
    return out


def _resolve_object_ref(ref: str, source: str) -> str:
    if ref.startswith("mesh:"):
        mesh_path = Path(ref[5:])
        if not mesh_path.is_absolute() and source not in ("<scene>", ""):
            mesh_path = Path(source).parent / mesh_path
        return f"mesh:{mesh_path}"
    return ref


def _check_object_ids(objects: list[SceneObject], source: str) -> None:
    from photohoi_bench.objects import OBJECTS

    for i, obj in enumerate(objects):
        if obj.object_id.startswith("mesh:"):
            if not Path(obj.object_id[5:]).is_file():
                raise SceneFileError(f"{source}: objects[{i}] ({obj.instance_id}).object: mesh file {obj.object_id[5:]} not found")
            continue
        if obj.object_id not in OBJECTS:
            try:
                OBJECTS.get(obj.object_id)
            except PhotoHOIError as exc:
                raise SceneFileError(f"{source}: objects[{i}] ({obj.instance_id}).object: {exc}") from exc


def load_scene_file(path: str | os.PathLike, *, check_physics: bool = False) -> Scene:
    """Read and validate a scene file; ``check_physics`` adds the geometric consistency checks."""
    path = Path(path)
    if not path.is_file():
        raise SceneFileError(f"{path}: scene file not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise SceneFileError(f"{path}: not valid YAML ({exc})") from exc
    scene = parse_scene_dict(data, str(path))
    if path.stem != scene.scene_id:
        raise SceneFileError(f"{path}: scene_id {scene.scene_id!r} must match the file name {path.stem!r}")
    if check_physics:
        problems = check_physical_consistency(scene)
        if problems:
            raise SceneFileError("\n".join(f"{path}: {p}" for p in problems))
    return scene


def scene_object_mesh(obj: SceneObject):
    """The world-frame trimesh of a scene object (library instance or user mesh)."""
    from photohoi_bench.objects import object_geometry

    mesh = object_geometry(obj.object_id, obj.params).mesh.copy()
    mesh.apply_transform(obj.pose.matrix)
    return mesh


def check_physical_consistency(scene: Scene) -> list[str]:
    """Problems that make a scene physically inconsistent (empty list = consistent).

    Success Conditions (all must hold):
        - every object's lowest point is within SUPPORT_TOLERANCE of the support plane
          (no gap, no penetration);
        - every object's footprint lies within the table top;
        - no pair of objects shares more than INTERPENETRATION_TOLERANCE_M3 of volume.
    """
    import trimesh

    problems: list[str] = []
    meshes = {o.instance_id: scene_object_mesh(o) for o in scene.objects}
    top = scene.support.top_height
    for oid, mesh in meshes.items():
        gap = float(mesh.bounds[0, 2] - top)
        if gap > SUPPORT_TOLERANCE:
            problems.append(f"objects.{oid}: floats {gap * 1000:.1f} mm above the support (tolerance {SUPPORT_TOLERANCE * 1000:.0f} mm)")
        elif gap < -SUPPORT_TOLERANCE:
            problems.append(f"objects.{oid}: penetrates the support by {-gap * 1000:.1f} mm (tolerance {SUPPORT_TOLERANCE * 1000:.0f} mm)")
        lo, hi = mesh.bounds[0, :2], mesh.bounds[1, :2]
        if not (scene.support.contains_xy(lo) and scene.support.contains_xy(hi)):
            problems.append(f"objects.{oid}: footprint [{lo.round(3).tolist()}, {hi.round(3).tolist()}] leaves the table top")
    ids = list(meshes)
    for i, a in enumerate(ids):
        for b in ids[i + 1 :]:
            ma, mb = meshes[a], meshes[b]
            if np.any(ma.bounds[0] > mb.bounds[1]) or np.any(mb.bounds[0] > ma.bounds[1]):
                continue
            inter = trimesh.boolean.intersection([ma, mb], engine="manifold")
            vol = float(inter.volume) if inter is not None and len(inter.faces) else 0.0
            if vol > INTERPENETRATION_TOLERANCE_M3:
                problems.append(f"objects.{a} and objects.{b}: interpenetrate ({vol * 1e6:.2f} cm^3 shared)")
    return problems


def validate_scene_file(path: str | os.PathLike) -> ValidationReport:
    """All three validation layers; never raises for a bad file (errors are in the report)."""
    path = Path(path)
    try:
        scene = load_scene_file(path)
    except PhotoHOIError as exc:
        return ValidationReport(str(path), False, tuple(str(exc).split("\n")))
    problems = check_physical_consistency(scene)
    relations = sorted({ins.task.relation for ins in scene.instructions})
    figures = {"objects": len(scene.objects), "instructions": len(scene.instructions), "relations": relations}
    return ValidationReport(str(path), not problems, tuple(f"{path}: {p}" for p in problems), scene.scene_id, figures)
