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
