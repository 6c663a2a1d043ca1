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
from dataclasses import dataclass

import numpy as np

from photohoi_bench.core.registry import Registry
from photohoi_bench.core.types import Scene, TaskSpec


#: a parse whose confidence is below this is reported as unsure (its explanation and alternatives shown)
UNSURE_BELOW = 0.8


@dataclass(frozen=True)
class Reading:
    """One reading of an instruction: the task it would mean, its score in (0, 1], and why."""

    task: TaskSpec
    score: float
    explanation: str

    def to_dict(self) -> dict:
        return {"task": self.task.to_dict(), "score": round(self.score, 4), "explanation": self.explanation}


@dataclass(frozen=True)
class ParseResult:
    """What a parser understood: the task, how sure it is, why, and the readings it set aside.

    ``task`` is None where two or more readings tie (then they are all in ``alternatives`` and
    :meth:`TaskParser.parse` raises :class:`~photohoi_bench.core.errors.ParseError` naming them).
    ``confidence`` is in [0, 1] (None for a parser that does not score its output); a result is
    :attr:`unsure` below :data:`UNSURE_BELOW`, at a tie, or when it lists alternatives.
    """

    task: TaskSpec | None
    confidence: float | None
    explanation: str
    alternatives: tuple[Reading, ...] = ()
    parser: str = ""

    @property
    def ambiguous(self) -> bool:
        return self.task is None

    @property
    def unsure(self) -> bool:
        low = self.confidence is not None and self.confidence < UNSURE_BELOW
        return self.task is None or low or bool(self.alternatives)

    def to_dict(self) -> dict:
        return {
            "task": None if self.task is None else self.task.to_dict(),
            "confidence": None if self.confidence is None else round(self.confidence, 4),
            "unsure": self.unsure,
            "explanation": self.explanation,
            "alternatives": [a.to_dict() for a in self.alternatives],
            "parser": self.parser,
        }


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

    def analyse(self, instruction: str, scene: Scene, image: np.ndarray | None = None) -> ParseResult:
        """The parse with its confidence, explanation and alternatives.

        Parsers that score their readings override this; the default wraps :meth:`parse`
        (confidence None: not scored). Raises ParseError where nothing can be grounded.
        """
        task = self.parse(instruction, scene, image)
        return ParseResult(task, None, f"parsed by {self.name} (it reports no confidence)", (), self.name)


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


def analyse_instruction(instruction: str, scene: Scene, *, parser: str = DEFAULT_PARSER) -> ParseResult:
    """:meth:`TaskParser.analyse` of the registered parser ``parser``: task, confidence, explanation, alternatives."""
    return get_parser(parser).analyse(instruction, scene)
