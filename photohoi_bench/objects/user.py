"""Any user mesh as an :class:`ObjectModel`, through the same interface as a procedural object.

The mesh is loaded and repaired by ``photohoi_bench.geometry.mesh_io.load_mesh`` (imported when
used), turned so that its ``up_axis`` points along +z, and moved into the canonical frame
(lowest point at z = 0, xy bounding box centred). Without labels it is one part, ``"body"``.
Given per-face labels of the file's faces, they are carried onto the repaired mesh by nearest
face centroid (repair can merge, drop or add faces). Its one variant parameter is a uniform
``scale`` about the canonical origin (z = 0 stays the resting plane). Unlike the procedural
objects, a user mesh may have several bodies (a mug with a separate lid, a scan with a crumb).
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
import trimesh

from photohoi_bench.core.errors import MeshError, SchemaError
from photohoi_bench.objects._solid import Solid
from photohoi_bench.objects.model import ObjectModel, ParamSpace, ParamSpec, RawShape

_AXES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0),
         "+z": (0, 0, 1), "-z": (0, 0, -1)}

USER_COLOR = (0.60, 0.60, 0.62, 1.0)


def _up_rotation(up_axis: str) -> np.ndarray:
    if up_axis not in _AXES:
        raise SchemaError(f"up_axis: {up_axis!r} is not one of {sorted(_AXES)}")
    return trimesh.geometry.align_vectors(np.array(_AXES[up_axis], float), np.array([0, 0, 1.0]))


def user_object_from_mesh(
    mesh: trimesh.Trimesh,
    *,
    object_id: str,
    density_kg_m3: float = 1000.0,
    mass_kg: float | None = None,
    face_labels: Sequence[int] | np.ndarray | None = None,
    part_names: Sequence[str] | None = None,
    up_axis: str = "+z",
    display_name: str | None = None,
    scale_range: tuple[float, float] = (0.9, 1.1),
    source: str = "user",
) -> ObjectModel:
    """Wrap an already watertight mesh (metres) as an object model.

    ``face_labels`` (F,) index ``part_names`` per face of ``mesh``. ``mass_kg``, if given,
    sets the density to mass / volume (then recorded as an effective density).
    """
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshError(f"{object_id}: expected a non-empty trimesh.Trimesh")
    if not mesh.is_watertight or not mesh.is_volume:
        raise MeshError(f"{object_id}: the mesh is not a closed volume (repair it first, e.g. "
                        "photohoi_bench.geometry.mesh_io.load_mesh)")
    names = tuple(part_names) if part_names is not None else ("body",)
    if face_labels is None:
        labels = np.zeros(len(mesh.faces), dtype=np.int32)
    else:
        labels = np.asarray(face_labels, dtype=np.int64)
        if labels.shape != (len(mesh.faces),):
            raise SchemaError(f"{object_id}: face_labels has shape {labels.shape}, expected "
                              f"({len(mesh.faces)},)")
        if part_names is None:
            raise SchemaError(f"{object_id}: face_labels need part_names")
        if labels.min() < 0 or labels.max() >= len(names):
            raise SchemaError(f"{object_id}: face_labels must index part_names {names}")
    rotation = _up_rotation(up_axis)
    vertices = np.asarray(mesh.vertices, np.float64) @ rotation[:3, :3].T
    solid = Solid(vertices, np.asarray(mesh.faces, np.int64), labels.astype(np.int32))
    volume = float(mesh.volume)
    if mass_kg is not None:
        if mass_kg <= 0:
            raise SchemaError(f"{object_id}: mass_kg must be positive")
        density, effective, note = mass_kg / volume, True, f"from the given mass {mass_kg} kg"
    else:
        density, effective, note = float(density_kg_m3), False, "given by the user"
    low, high = scale_range
    if not 0 < low <= 1.0 <= high:
        raise SchemaError(f"{object_id}: scale_range {scale_range} must contain 1.0 and be > 0")

    def build_user(params) -> RawShape:
        scale = params["scale"]
        lo, hi = solid.vertices.min(axis=0), solid.vertices.max(axis=0)
        origin = np.array([(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, lo[2]])
        return RawShape(Solid(origin + (solid.vertices - origin) * scale, solid.faces,
                              solid.labels), {})

    return ObjectModel(
        object_id=object_id, display_name=display_name or object_id, category="user",
        part_names=names, builder=build_user,
        param_space=ParamSpace((ParamSpec("scale", 1.0, low, high, "1",
                                          "uniform scale about the canonical origin"),)),
        density_kg_m3=density, density_note=note, density_is_effective=effective,
        color_rgba=USER_COLOR, frame_note=f"the mesh's {up_axis} turned to +z, then canonical",
        description=f"user mesh ({source})", source=source, single_body=False,
    )


def _transfer_labels(path: str, repaired: trimesh.Trimesh, labels: np.ndarray) -> np.ndarray:
    """Carry labels of the file's faces onto the repaired mesh by nearest face centroid."""
    from scipy.spatial import cKDTree

    raw = trimesh.load(path, force="mesh", process=False)
    if len(raw.faces) != len(labels):
        raise SchemaError(f"{path}: part_labels has {len(labels)} entries but the file has "
                          f"{len(raw.faces)} faces")
    _, nearest = cKDTree(raw.triangles_center).query(repaired.triangles_center)
    return labels[nearest]


def load_user_object(
    path: str | os.PathLike,
    *,
    object_id: str | None = None,
    density_kg_m3: float = 1000.0,
    mass_kg: float | None = None,
    part_labels: Sequence[int] | np.ndarray | None = None,
    part_names: Sequence[str] | None = None,
    up_axis: str = "+z",
    display_name: str | None = None,
    scale_range: tuple[float, float] = (0.9, 1.1),
) -> ObjectModel:
    """Load a mesh file (metres) as an :class:`ObjectModel`; ``.build()`` gives its geometry.

    ``object_id`` defaults to ``"mesh:<path>"`` (the scene-file spelling). ``part_labels`` are
    per face of the file as written, indexing ``part_names``. Raises :class:`MeshError` if the
    file cannot be loaded or repaired into a watertight solid.
    """
    from photohoi_bench.geometry.mesh_io import load_mesh  # written alongside; imported on use

    path = os.fspath(path)
    mesh = load_mesh(path, repair=True)
    labels = None
    if part_labels is not None:
        labels = np.asarray(part_labels, dtype=np.int64)
        # repair may merge, drop, add or reorder faces: always carry the labels over
        labels = _transfer_labels(path, mesh, labels)
    return user_object_from_mesh(
        mesh, object_id=object_id or f"mesh:{path}", density_kg_m3=density_kg_m3,
        mass_kg=mass_kg, face_labels=labels, part_names=part_names, up_axis=up_axis,
        display_name=display_name or os.path.splitext(os.path.basename(path))[0],
        scale_range=scale_range, source=f"user:{path}",
    )
