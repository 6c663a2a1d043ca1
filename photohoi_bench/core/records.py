"""Serialisation machinery shared by every record of the data model.

A record is a frozen dataclass that derives from :class:`Record`. Array fields are declared with
:func:`array_field`, which carries the expected shape (``-1`` = any length; a string names a
dimension that must agree across fields, e.g. ``"T"``) and dtype, so that ``from_dict`` validates
what it reads and names the field at fault.

Files: JSON for small records (``save_json``/``load_json``), NPZ for array-heavy ones
(``save_npz``/``load_npz``: the record's tree as JSON with arrays stored beside it). No pickles:
NPZ files are read with ``allow_pickle=False``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import types
import typing
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np

from photohoi_bench.core.errors import SchemaError

R = TypeVar("R", bound="Record")

_ARRAY_REF = "__array__"


def array_field(shape: tuple, dtype: str = "float64", *, default: Any = dataclasses.MISSING, doc: str = ""):
    """A dataclass field holding a numpy array of the given ``shape`` and ``dtype``.

    Shape entries: an int (exact), ``-1`` (any), or a name (``"T"``) that must take the same value
    in every field of the record that uses it.
    """
    metadata = {"shape": tuple(shape), "dtype": dtype, "doc": doc}
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata=metadata)
    return dataclasses.field(default_factory=lambda: np.array(default, dtype=dtype), metadata=metadata)


def _check_array(cls_name: str, name: str, value: Any, shape: tuple, dtype: str, dims: dict) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise SchemaError(f"{cls_name}.{name}: expected an array of {dtype}, got {type(value).__name__} ({exc})") from exc
    if arr.ndim != len(shape):
        raise SchemaError(f"{cls_name}.{name}: expected shape {_fmt_shape(shape)}, got {arr.shape}")
    for axis, (want, got) in enumerate(zip(shape, arr.shape)):
        if isinstance(want, str):
            if want in dims and dims[want] != got:
                raise SchemaError(
                    f"{cls_name}.{name}: dimension {want!r} (axis {axis}) is {got} but another field has {dims[want]}"
                )
            dims[want] = got
        elif want >= 0 and want != got:
            raise SchemaError(f"{cls_name}.{name}: expected shape {_fmt_shape(shape)}, got {arr.shape}")
    if np.issubdtype(arr.dtype, np.floating) and not np.all(np.isfinite(arr)):
        raise SchemaError(f"{cls_name}.{name}: contains NaN or infinite values")
    return arr


def _fmt_shape(shape: tuple) -> str:
    return "(" + ", ".join("*" if s == -1 else str(s) for s in shape) + ")"


class Record:
    """Base of the data-model records: validation, ``to_dict``/``from_dict``, versioning."""

    SCHEMA_VERSION: ClassVar[int] = 1

    def __post_init__(self) -> None:
        dims: dict[str, int] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            if "shape" in f.metadata:
                arr = _check_array(type(self).__name__, f.name, getattr(self, f.name), f.metadata["shape"], f.metadata["dtype"], dims)
                arr.setflags(write=False)
                object.__setattr__(self, f.name, arr)
        self.validate()

    def validate(self) -> None:
        """Record-specific checks beyond shapes; raise :class:`SchemaError`."""

    # --- dict round trip -------------------------------------------------------------------
    def to_dict(self) -> dict:
        """A JSON-safe dict (arrays as nested lists) with ``record`` (the type) and ``schema_version``."""
        return _json_safe(self._tree())

    def _tree(self) -> dict:
        out: dict[str, Any] = {"record": type(self).__name__, "schema_version": self.SCHEMA_VERSION}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            out[f.name] = _to_tree(getattr(self, f.name))
        return out

    @classmethod
    def from_dict(cls: type[R], data: dict) -> R:
        if not isinstance(data, dict):
            raise SchemaError(f"{cls.__name__}: expected a mapping, got {type(data).__name__}")
        kind = data.get("record", cls.__name__)
        if kind != cls.__name__:
            raise SchemaError(f"{cls.__name__}: record kind is {kind!r}")
        version = data.get("schema_version", cls.SCHEMA_VERSION)
        if version != cls.SCHEMA_VERSION:
            raise SchemaError(
                f"{cls.__name__}: schema_version {version} is not supported (this version reads {cls.SCHEMA_VERSION})"
            )
        hints = typing.get_type_hints(cls)
        kwargs: dict[str, Any] = {}
        names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        unknown = set(data) - names - {"record", "schema_version"}
        if unknown:
            raise SchemaError(f"{cls.__name__}: unknown field(s) {sorted(unknown)}")
        for f in dataclasses.fields(cls):  # type: ignore[arg-type]
            if f.name not in data:
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                    raise SchemaError(f"{cls.__name__}: missing field {f.name!r}")
                continue
            try:
                kwargs[f.name] = _from_tree(hints[f.name], data[f.name])
            except SchemaError as exc:
                raise SchemaError(f"{cls.__name__}.{f.name}: {exc}") from exc
        try:
            return cls(**kwargs)
        except TypeError as exc:
            raise SchemaError(f"{cls.__name__}: {exc}") from exc

    # --- files ----------------------------------------------------------------------------
    def save_json(self, path: str | os.PathLike) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=1) + "\n")
        return path

    @classmethod
    def load_json(cls: type[R], path: str | os.PathLike) -> R:
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError as exc:
            raise SchemaError(f"{path}: file not found") from exc
        except json.JSONDecodeError as exc:
            raise SchemaError(f"{path}: not valid JSON ({exc})") from exc
        try:
            return cls.from_dict(data)
        except SchemaError as exc:
            raise SchemaError(f"{path}: {exc}") from exc

    def save_npz(self, path: str | os.PathLike) -> Path:
        """Arrays stored natively, the rest of the tree as a JSON string under ``__record__``."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, np.ndarray] = {}
        tree = _extract_arrays(self._tree(), arrays, prefix="")
        arrays["__record__"] = np.array(json.dumps(_json_safe(tree)))
        with open(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        return path

    @classmethod
    def load_npz(cls: type[R], path: str | os.PathLike) -> R:
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
        except FileNotFoundError as exc:
            raise SchemaError(f"{path}: file not found") from exc
        except (ValueError, OSError) as exc:
            raise SchemaError(f"{path}: not a valid NPZ record ({exc})") from exc
        if "__record__" not in arrays:
            raise SchemaError(f"{path}: missing '__record__' entry: not a photohoi-bench record")
        tree = json.loads(str(arrays.pop("__record__")))
        try:
            return cls.from_dict(_insert_arrays(tree, arrays))
        except SchemaError as exc:
            raise SchemaError(f"{path}: {exc}") from exc


def _to_tree(value: Any) -> Any:
    if isinstance(value, Record):
        return value._tree()
    if isinstance(value, (tuple, list)):
        return [_to_tree(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _to_tree(v) for k, v in value.items()}
    return value


def _json_safe(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


def _extract_arrays(value: Any, arrays: dict, prefix: str) -> Any:
    if isinstance(value, np.ndarray):
        key = prefix or "root"
        arrays[key] = value
        return {_ARRAY_REF: key}
    if isinstance(value, dict):
        return {k: _extract_arrays(v, arrays, f"{prefix}/{k}" if prefix else k) for k, v in value.items()}
    if isinstance(value, list):
        return [_extract_arrays(v, arrays, f"{prefix}/{i}") for i, v in enumerate(value)]
    return value


def _insert_arrays(value: Any, arrays: dict) -> Any:
    if isinstance(value, dict):
        if set(value) == {_ARRAY_REF}:
            key = value[_ARRAY_REF]
            if key not in arrays:
                raise SchemaError(f"array {key!r} referenced but not stored")
            return arrays[key]
        return {k: _insert_arrays(v, arrays) for k, v in value.items()}
    if isinstance(value, list):
        return [_insert_arrays(v, arrays) for v in value]
    return value


def _from_tree(hint: Any, value: Any) -> Any:
    """Convert a JSON tree value back into the annotated type (records, tuples, optionals)."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if hint is Any or hint is np.ndarray:
        return value
    if origin is typing.Union or origin is types.UnionType:
        if value is None and type(None) in args:
            return None
        non_none = [a for a in args if a is not type(None)]
        return _from_tree(non_none[0], value) if len(non_none) == 1 else value
    if isinstance(hint, type) and issubclass(hint, Record):
        return hint.from_dict(value)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise SchemaError(f"expected a list, got {type(value).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_from_tree(args[0], v) for v in value)
        return tuple(_from_tree(a, v) for a, v in zip(args, value))
    if origin is dict:
        if not isinstance(value, dict):
            raise SchemaError(f"expected a mapping, got {type(value).__name__}")
        return {k: _from_tree(args[1], v) for k, v in value.items()} if args else dict(value)
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
            raise SchemaError(f"expected a number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise SchemaError(f"expected an integer, got {value!r}")
        return int(value)
    if hint is str:
        if not isinstance(value, str):
            raise SchemaError(f"expected a string, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise SchemaError(f"expected true/false, got {value!r}")
        return value
    return value
