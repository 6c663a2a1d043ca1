"""Photo + instruction -> (Scene, TaskSpec): the front end of PhotoHOI in one call.

:func:`recover_from_photo` runs scene recovery (a backend of
:data:`~photohoi_bench.recover.contract.RECOVERY_BACKENDS`, support optimisation included) and
then the task parser (a parser of :data:`~photohoi_bench.parse.PARSERS`) on the recovered scene
and the photo (paper Eq. vlm_parse). Recovery comes first so that the parser grounds the task
in the instances that were found; ``task_objects`` (O_task, labels) restricts the recovery.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence

from photohoi_bench.core.types import Instruction, Scene, TaskSpec
from photohoi_bench.parse.contract import TaskParser, get_parser
from photohoi_bench.recover.contract import DEFAULT_BACKEND, Photo, RecoveryResult, SceneRecovery, get_backend

logger = logging.getLogger(__name__)

__all__ = ["recover_from_photo", "recover_from_photo_with_report"]


def recover_from_photo(
    photo: Photo,
    instruction: str,
    *,
    parser: str | TaskParser = "rules-v1",
    backend: str | SceneRecovery = DEFAULT_BACKEND,
    parser_options: dict | None = None,
    backend_options: dict | None = None,
    task_objects: Sequence[str] | None = None,
    instruction_id: str = "i1",
) -> tuple[Scene, TaskSpec]:
    """Recover the scene of ``photo`` and parse ``instruction`` in it.

    Args:
        photo: the photograph (:class:`Photo`; ``Photo.load`` reads files).
        instruction: free text ("I am hungry, put the banana on the plate").
        parser: a registered parser id (``rules-v1``, ``vlm-v1``) or an instance.
        backend: a registered recovery backend id (``rgbd-v1``, ``models-v1``, ``sam3d``) or an instance.
        parser_options, backend_options: keyword arguments for the registered ids.
        task_objects: restrict recovery to these labels / instance ids (None = every mask).
        instruction_id: id of the instruction stored in the returned scene.

    Returns:
        (scene, task): the support-refined scene, with the instruction and its task attached, and the task.
    """
    result, scene, task = recover_from_photo_with_report(
        photo, instruction, parser=parser, backend=backend, parser_options=parser_options, backend_options=backend_options,
        task_objects=task_objects, instruction_id=instruction_id,
    )
    return scene, task


def recover_from_photo_with_report(
    photo: Photo,
    instruction: str,
    *,
    parser: str | TaskParser = "rules-v1",
    backend: str | SceneRecovery = DEFAULT_BACKEND,
    parser_options: dict | None = None,
    backend_options: dict | None = None,
    task_objects: Sequence[str] | None = None,
    instruction_id: str = "i1",
) -> tuple[RecoveryResult, Scene, TaskSpec]:
    """:func:`recover_from_photo` that also returns the :class:`RecoveryResult` (fits, support report, timings)."""
    rec = backend if isinstance(backend, SceneRecovery) else get_backend(backend, **(backend_options or {}))
    result = rec.recover_with_report(photo, task_objects)
    par = parser if isinstance(parser, TaskParser) else get_parser(parser, **(parser_options or {}))
    task = par.parse(instruction, result.scene, photo.rgb)
    logger.info("recover_from_photo: %d objects; %r -> %s", len(result.scene.objects), instruction, task)
    scene = dataclasses.replace(result.scene, instructions=(Instruction(instruction_id, instruction, task),))
    return result, scene, task
