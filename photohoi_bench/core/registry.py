"""One generic registry for methods, baselines, backends, metrics, objects and scenes.

Entries are either objects or lazy ``"module:attr"`` strings resolved on first use, so that
listing a registry never imports heavy optional dependencies. A duplicate name is an error and
an unknown name raises a :class:`RegistryError` with did-you-mean suggestions.
"""

from __future__ import annotations

import difflib
import importlib
from collections.abc import Callable, Iterator
from typing import Generic, TypeVar

from photohoi_bench.core.errors import RegistryError

T = TypeVar("T")

_UNRESOLVED = object()


class _Entry:
    __slots__ = ("target", "value", "metadata")

    def __init__(self, target: object, metadata: dict) -> None:
        self.target = target
        self.value = _UNRESOLVED if isinstance(target, str) else target
        self.metadata = metadata


def resolve_import_path(path: str) -> object:
    """Import ``"package.module:attr"`` and return the attribute."""
    module_name, sep, attr = path.partition(":")
    if not sep or not module_name or not attr:
        raise RegistryError(f"lazy entry {path!r} must have the form 'package.module:attr'")
    module = importlib.import_module(module_name)
    obj: object = module
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


class Registry(Generic[T]):
    """A named container of entries (``kind`` says what they are, for error messages)."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, _Entry] = {}

    def register(self, name: str, target: T | str | None = None, **metadata) -> Callable:
        """Register ``target`` under ``name``; without a target, return a decorator.

        ``target`` may be a lazy ``"module:attr"`` string. Extra keyword arguments are kept as
        metadata (for listings) and never require resolving the entry.
        """
        if not isinstance(name, str) or not name:
            raise RegistryError(f"{self.kind} name must be a non-empty string, got {name!r}")

        def add(obj):
            if name in self._entries:
                raise RegistryError(f"duplicate {self.kind} name {name!r}: already registered")
            self._entries[name] = _Entry(obj, dict(metadata))
            return obj

        if target is None:
            return add
        add(target)
        return lambda obj: obj

    def get(self, name: str) -> T:
        """Return the entry ``name``, importing a lazy entry on first use."""
        entry = self._entries.get(name)
        if entry is None:
            raise RegistryError(self._unknown_message(name))
        if entry.value is _UNRESOLVED:
            entry.value = resolve_import_path(entry.target)  # type: ignore[arg-type]
        return entry.value  # type: ignore[return-value]

    def metadata(self, name: str) -> dict:
        if name not in self._entries:
            raise RegistryError(self._unknown_message(name))
        return dict(self._entries[name].metadata)

    def _unknown_message(self, name: str) -> str:
        close = difflib.get_close_matches(name, self._entries, n=3, cutoff=0.5)
        hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        known = ", ".join(sorted(self._entries)) or "none"
        return f"unknown {self.kind} {name!r}{hint} (known: {known})"

    def names(self) -> list[str]:
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self._entries)
