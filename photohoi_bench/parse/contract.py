"""The parser contract: instruction + scene -> TaskSpec (paper Eq. vlm_parse).

A parser maps the image-instruction pair to the structured task ``tau = (a, o_int, o_goal, r)``
and the task-relevant object set ``O_task``. The project ships an offline, rule-based parser
(:mod:`photohoi_bench.parse.rules`) grounded in the recovered scene's objects; a VLM-backed
parser plugs in by subclassing :class:`TaskParser` and registering under :data:`PARSERS`. Either
way the output is the same :class:`~photohoi_bench.core.types.TaskSpec` whose object fields are
scene instance ids, so downstream stages never see free text.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from photohoi_bench.core.registry import Registry
from photohoi_bench.core.types import Scene, TaskSpec


class TaskParser(ABC):
    """Instruction + scene (+ optionally the photo) -> TaskSpec.

    Implementations raise :class:`~photohoi_bench.core.errors.ParseError` for an instruction
    they cannot ground (no action, an unknown or ambiguous object reference); the error lists
    the candidate instances.
    """

    #: registry id, versioned where the output depends on it
    name: str = "parser"

    @abstractmethod
    def parse(self, instruction: str, scene: Scene, image: np.ndarray | None = None) -> TaskSpec:
        """Return the TaskSpec of ``instruction`` grounded in ``scene`` (paper Eq. vlm_parse).

        Args:
            instruction: free-form text ("I am hungry, put the banana on the plate").
            scene: the recovered scene; object references resolve to its instance ids.
            image: optional (H, W, 3) uint8 photo (used by VLM parsers, ignored offline).
        """


#: parser id -> TaskParser subclass (lazy "module:attr" entries)
PARSERS: Registry[type[TaskParser]] = Registry("parser")
PARSERS.register("rules-v1", "photohoi_bench.parse.rules:RuleBasedParser", description="offline rule-based parser grounded in the scene objects")
PARSERS.register("vlm-v1", "photohoi_bench.parse.vlm:VLMTaskParser", description="VLM over an OpenAI-compatible chat-completions API (parse/vlm.py)")

DEFAULT_PARSER = "rules-v1"


def get_parser(name: str = DEFAULT_PARSER, **kwargs) -> TaskParser:
    """Instantiate the registered parser ``name`` (did-you-mean error if unknown)."""
    return PARSERS.get(name)(**kwargs)


def parse_instruction(instruction: str, scene: Scene, *, parser: str = DEFAULT_PARSER) -> TaskSpec:
    """Parse ``instruction`` against ``scene`` with the registered parser ``parser``."""
    return get_parser(parser).parse(instruction, scene)
