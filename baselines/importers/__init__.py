"""Import adapters for the published baselines' native outputs (issue #8, part 1).

``IMPORTERS`` maps a versioned format id to a :class:`SequenceImporter` subclass (lazy
``"module:attr"`` entries, so listing imports nothing heavy). :func:`import_sequence` is the one
call the CLI makes. Formats and their conventions: README section "Importing baselines" and each
module's docstring; facts from ``../shared/reference/peers.md``.
"""

from __future__ import annotations

from pathlib import Path

from photohoi_bench.core.registry import Registry

from baselines.importers.contract import ImportResult, SequenceImporter

__all__ = ["IMPORTERS", "ImportResult", "SequenceImporter", "get_importer", "import_sequence"]

IMPORTERS: Registry[type[SequenceImporter]] = Registry("import format")
_M = "baselines.importers"
IMPORTERS.register("text2hoi-obj-v1", f"{_M}.text2hoi:Text2HOIObjImporter", peer="Text2HOI",
                   description="per-frame OBJ meshes object/lhand/rhand/{frame:03d}.obj (30 fps)", needs_mano="optional")
IMPORTERS.register("text2hoi-npy-v1", f"{_M}.text2hoi:Text2HOINpyImporter", peer="Text2HOI",
                   description="[T, 99] hand + [T, 9] object tensors as .npy/.npz (30 fps)", needs_mano="for the MANO transl (or --option j0=...)")
IMPORTERS.register("openhoi-obj-v1", f"{_M}.text2hoi:OpenHOIObjImporter", peer="OpenHOI",
                   description="OpenHOI's diffusion output: Text2HOI's OBJ layout", needs_mano="optional")
IMPORTERS.register("openhoi-npy-v1", f"{_M}.text2hoi:OpenHOINpyImporter", peer="OpenHOI",
                   description="OpenHOI's diffusion output: Text2HOI's [T, 99] / [T, 9] layout", needs_mano="for the MANO transl (or --option j0=...)")
IMPORTERS.register("diffh2o-npy-v1", f"{_M}.diffh2o:DiffH2OImporter", peer="DiffH2O",
                   description="results_*.npy dict, motion [T, 117] (24 PCA per hand, 20 fps)", needs_mano="always (24 PCA)")
IMPORTERS.register("graspd-npy-v1", f"{_M}.graspd:GraspDImporter", peer="Grasp'D",
                   description="outputs/{exp}.npy dict(result, obj_config, name): one static grasp (44 PCA)", needs_mano="always (44 PCA)")
IMPORTERS.register("grasptta-json-v1", f"{_M}.grasptta:GraspTTAImporter", peer="GraspTTA",
                   description="obj_id_*.json recon_params N x 61 (45 PCA) + object [R|t]: one static grasp", needs_mano="always (45 PCA)")
IMPORTERS.register("mano-aa-npz-v1", f"{_M}.mano_npz:ManoAxisAngleImporter", peer="any (plain MANO)",
                   description="NPZ global_orient (T,3), hand_pose (T,45), transl (T,3) [+ object pose]", needs_mano="only for transl_kind=mano")


def get_importer(name: str) -> SequenceImporter:
    """Instantiate the importer of format ``name`` (did-you-mean error if unknown)."""
    return IMPORTERS.get(name)()


def import_sequence(fmt: str, path: str | Path, *, scene, object_instance: str | None = None,
                    instruction: str | None = None, mano_model: str | Path | None = None,
                    options: dict[str, str] | None = None) -> ImportResult:
    """Read ``path`` in format ``fmt`` and place it in ``scene`` (see :class:`SequenceImporter`)."""
    return get_importer(fmt).read(path, scene=scene, object_instance=object_instance, instruction=instruction,
                                  mano_model=mano_model, options=options)
