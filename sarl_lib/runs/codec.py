"""A trial result as JSON plus ``.npy`` arrays, read without running code.

:func:`encode` turns a result (frozen dataclasses, dicts, lists, tuples, numbers, strings, numpy arrays and
scalars) into a JSON-able tree and a list of arrays; :func:`decode` rebuilds it exactly (same types, same
bits). Arrays are stored as ``.npy`` bytes and read with ``allow_pickle=False``; object arrays are refused
on both sides. A dataclass is rebuilt only when its class is a dataclass of an allowed module (sarl_lib's
own, or the trial function's), with exactly the stored fields, by setting the fields (no ``__init__``, no
``__post_init__``, no ``__setstate__``): the file chooses data, never code.

Tagged nodes are dicts with a ``"$"`` key: ``tuple``, ``dict`` (non-string keys or a ``"$"`` key),
``array`` / ``scalar`` (index into the arrays) and ``dataclass``.
"""

from __future__ import annotations

import dataclasses
import importlib
import io
from typing import Any, Iterable

import numpy as np

#: numpy dtype kinds an array may have: bool, signed/unsigned int, float, complex.
ARRAY_KINDS = "biufc"


class CodecError(ValueError):
    """A value cannot be stored, or a stored tree is not one :func:`encode` writes."""


def encode(value: Any) -> tuple[Any, list[np.ndarray]]:
    """``(tree, arrays)``: ``tree`` is JSON-able (NaN and infinities stay floats); arrays are referenced by
    index."""
    arrays: list[np.ndarray] = []
    return _enc(value, arrays), arrays


def _enc(value: Any, arrays: list[np.ndarray]) -> Any:
    if value is None or type(value) in (bool, int, float, str):
        return value
    if isinstance(value, np.ndarray) or isinstance(value, np.generic):
        arr = np.asarray(value)
        if arr.dtype.kind not in ARRAY_KINDS:
            raise CodecError(f"cannot store an array of dtype {arr.dtype} (numbers and booleans only)")
        arrays.append(np.array(arr, order="C", copy=True))  # (ascontiguousarray would make 0-d 1-d)
        return {"$": "array" if isinstance(value, np.ndarray) else "scalar", "i": len(arrays) - 1}
    if isinstance(value, list):
        return [_enc(v, arrays) for v in value]
    if isinstance(value, tuple) and type(value) is tuple:
        return {"$": "tuple", "v": [_enc(v, arrays) for v in value]}
    if isinstance(value, dict) and type(value) is dict:
        if all(type(k) is str for k in value) and "$" not in value:
            return {k: _enc(v, arrays) for k, v in value.items()}
        return {"$": "dict", "v": [[_enc(k, arrays), _enc(v, arrays)] for k, v in value.items()]}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        cls = type(value)
        return {
            "$": "dataclass",
            "class": f"{cls.__module__}:{cls.__qualname__}",
            "fields": {f.name: _enc(getattr(value, f.name), arrays) for f in dataclasses.fields(value)},
        }
    raise CodecError(
        f"cannot store a {type(value).__module__}.{type(value).__qualname__} in the trial cache "
        "(dataclasses, dicts, lists, tuples, numbers, strings and numeric arrays only)"
    )


def decode(tree: Any, arrays: list[np.ndarray], modules: Iterable[str] = ()) -> Any:
    """The value :func:`encode` gave ``(tree, arrays)`` for. Dataclasses only from ``sarl_lib`` or
    ``modules``."""
    return _dec(tree, arrays, ("sarl_lib", *modules))


def _dec(node: Any, arrays: list[np.ndarray], modules: tuple[str, ...]) -> Any:
    if node is None or type(node) in (bool, int, float, str):
        return node
    if type(node) is list:
        return [_dec(v, arrays, modules) for v in node]
    if type(node) is not dict:
        raise CodecError(f"unexpected node of type {type(node).__name__}")
    tag = node.get("$")
    if tag is None:
        return {k: _dec(v, arrays, modules) for k, v in node.items()}
    if tag == "tuple":
        return tuple(_dec(v, arrays, modules) for v in _list(node, "v"))
    if tag == "dict":
        return {_dec(k, arrays, modules): _dec(v, arrays, modules) for k, v in _list(node, "v")}
    if tag in ("array", "scalar"):
        i = node.get("i")
        if type(i) is not int or not 0 <= i < len(arrays):
            raise CodecError(f"array index {i!r} out of range")
        return arrays[i].copy() if tag == "array" else arrays[i][()]
    if tag == "dataclass":
        return _dataclass(node, arrays, modules)
    raise CodecError(f"unknown tag {tag!r}")


def _list(node: dict, key: str) -> list:
    value = node.get(key)
    if type(value) is not list:
        raise CodecError(f"node {node.get('$')!r} needs a list under {key!r}")
    return value


def _dataclass(node: dict, arrays: list[np.ndarray], modules: tuple[str, ...]) -> Any:
    name, fields = node.get("class"), node.get("fields")
    if type(name) is not str or ":" not in name or type(fields) is not dict:
        raise CodecError(f"malformed dataclass node {name!r}")
    module, qualname = name.split(":", 1)
    if not any(module == m or module.startswith(f"{m}.") for m in modules):
        raise CodecError(f"class {name} is not from an allowed module ({', '.join(modules)})")
    obj: Any = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part, None)
    if not (isinstance(obj, type) and dataclasses.is_dataclass(obj)):
        raise CodecError(f"{name} is not a dataclass")
    expected = [f.name for f in dataclasses.fields(obj)]
    if sorted(expected) != sorted(fields):
        raise CodecError(f"{name}: stored fields {sorted(fields)} differ from the class's {sorted(expected)}")
    out = object.__new__(obj)
    for key in expected:
        object.__setattr__(out, key, _dec(fields[key], arrays, modules))
    return out


def array_bytes(arr: np.ndarray) -> bytes:
    """``arr`` in ``.npy`` format."""
    buffer = io.BytesIO()
    np.save(buffer, arr, allow_pickle=False)
    return buffer.getvalue()


def read_array(raw: bytes) -> np.ndarray:
    """An array from ``.npy`` bytes, refusing pickled (object) content."""
    arr = np.load(io.BytesIO(raw), allow_pickle=False)
    if arr.dtype.kind not in ARRAY_KINDS:
        raise CodecError(f"array of dtype {arr.dtype} (numbers and booleans only)")
    return arr
