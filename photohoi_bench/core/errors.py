"""Error types. Every error names the file/field at fault and what was expected."""

from __future__ import annotations


class PhotoHOIError(Exception):
    """Base class of all errors raised by photohoi-bench."""


class RegistryError(PhotoHOIError, KeyError):
    """Unknown or duplicate registry name."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class SchemaError(PhotoHOIError, ValueError):
    """A record does not match its schema (wrong field, shape, type or version)."""


class MeshError(PhotoHOIError, ValueError):
    """A mesh cannot be loaded or repaired into a valid watertight solid."""


class SceneFileError(PhotoHOIError, ValueError):
    """A scene file is malformed or physically inconsistent."""


class OptionalDependencyError(PhotoHOIError, ImportError):
    """An optional dependency is missing; the message names the extra to install."""


class ParseError(PhotoHOIError, ValueError):
    """An instruction cannot be parsed into a TaskSpec (unknown or ambiguous reference, no action).

    ``candidates`` lists the scene instances the failing reference could have meant.
    """

    def __init__(self, message: str, *, candidates: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.candidates = tuple(candidates)


class PlanningError(PhotoHOIError, RuntimeError):
    """No valid target pose or collision-free object trajectory exists within the budget.

    ``reason`` is one of :data:`PLANNING_FAILURE_REASONS`.
    """

    def __init__(self, message: str, *, reason: str) -> None:
        super().__init__(f"[{reason}] {message}")
        self.reason = reason


#: why planning can fail (PlanningError.reason)
PLANNING_FAILURE_REASONS = (
    "unsupported_task",   # the relation/action is not plannable (e.g. 'pour')
    "goal_too_small",     # the object does not fit on / in the goal
    "target_occupied",    # no collision-free placement near the nominal target
    "off_support",        # the relation's target region lies outside the support
    "start_in_collision", # the recovered start pose already intersects another object
    "no_path",            # no collision-free trajectory within the replanning budget
)
