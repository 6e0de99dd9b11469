"""Validation helpers and strict dict round trips of configuration dataclasses.

Every configuration in ``sarl_lib`` is a frozen dataclass whose fields are plain values or other such
dataclasses. :func:`to_dict` turns one into JSON-able types; :func:`from_dict` rebuilds it and refuses,
with a message naming the key and where it sits, any key it does not know, any required key that is
missing and any value of the wrong kind.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any, Literal, get_args, get_origin

import numpy as np


def check_choice(name: str, value: Any, allowed: tuple) -> None:
    """Raise ``ValueError`` unless ``value`` is one of ``allowed``.

    The message quotes the value and the allowed ones.
    """
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}; got {value!r}")


def _is_real(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating))


def check_real(
    name: str,
    value: Any,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """``value`` as a finite float between ``low`` and ``high``.

    The interval is closed unless ``low_open`` / ``high_open``; otherwise ``ValueError`` naming ``name``,
    the interval and the value.
    """
    ok = _is_real(value) and math.isfinite(value)
    ok = ok and (value > low if low_open else value >= low) and (value < high if high_open else value <= high)
    if not ok:
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        raise ValueError(f"{name} must be a finite number in {interval}; got {value!r}")
    return float(value)


def check_int(name: str, value: Any, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an int in [low, high].

    Either end may be None (unbounded); bools and floats are refused; ``ValueError`` naming ``name``
    otherwise.
    """
    ok = not isinstance(value, bool) and isinstance(value, (int, np.integer))
    ok = ok and (low is None or value >= low) and (high is None or value <= high)
    if not ok:
        interval = f"[{'-inf' if low is None else low}, {'inf' if high is None else high}]"
        raise ValueError(f"{name} must be an integer in {interval}; got {value!r}")
    return int(value)


def check_pair(
    name: str, value: Any, low: float = -math.inf, high: float = math.inf, *, low_open: bool = False
) -> tuple[float, float]:
    """``value`` as a pair of finite floats in the interval.

    Each entry is checked as by :func:`check_real`.
    """
    try:
        items = tuple(value)
    except TypeError:
        raise ValueError(f"{name} must be a pair of numbers; got {value!r}") from None
    if len(items) != 2:
        raise ValueError(f"{name} must be a pair of numbers; got {value!r}")
    return tuple(check_real(f"{name}[{i}]", v, low, high, low_open=low_open) for i, v in enumerate(items))


def check_literals(obj: Any) -> None:
    """Validate every ``Literal``-typed field of dataclass ``obj``.

    Call it from ``__post_init__``.
    """
    hints = typing.get_type_hints(type(obj))
    for field in dataclasses.fields(obj):
        hint = hints[field.name]
        if get_origin(hint) is Literal:
            check_choice(f"{type(obj).__name__}.{field.name}", getattr(obj, field.name), get_args(hint))


#: Field metadata of an option added after configurations were stored, whose default is the behaviour from
#: before it existed (see :func:`added`).
ADDED = "added_with_neutral_default"


def added(default: Any) -> Any:
    """A dataclass field for an option added after configs were stored.

    Its ``default`` reproduces the behaviour from before the option existed: :func:`to_dict` leaves it out
    while it has that default and :func:`from_dict` accepts a stored config without it, so stored configs
    (session files, records) keep their meaning and their bytes. Never change such a default.
    """
    return dataclasses.field(default=default, metadata={ADDED: True})


def to_dict(obj: Any) -> dict[str, Any]:
    """Plain JSON-able dict of a (nested) config dataclass.

    Tuples become lists; options added later (:func:`added`) appear only when they differ from their
    neutral default.
    """
    out: dict[str, Any] = {}
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        if field.metadata.get(ADDED) and value == field.default:
            continue
        if dataclasses.is_dataclass(value):
            value = to_dict(value)
        elif isinstance(value, tuple):
            value = list(value)
        out[field.name] = value
    return out


def from_dict(cls: type, data: Any, where: str = "") -> Any:
    """Rebuild config dataclass ``cls`` from ``data``, strictly.

    Every field must be given, except an option added later with its neutral default (:func:`added`). A
    stored configuration (a session file, a cached trial) must not change meaning when a default
    changes, so no other default is filled in here.

    Raises
    ------
    ValueError
        naming ``where.key`` for an unknown key, a missing required key or a badly typed value.
    """
    where = where or cls.__name__
    if not isinstance(data, dict):
        raise ValueError(f"{where} must be a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ValueError(f"unknown key(s) in {where}: {', '.join(unknown)}; known keys: {', '.join(fields)}")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, field in fields.items():
        if name not in data:
            if field.metadata.get(ADDED):
                continue
            raise ValueError(f"missing key in {where}: {name}")
        kwargs[name] = _convert(hints[name], data[name], f"{where}.{name}")
    return cls(**kwargs)


def _convert(hint: Any, value: Any, where: str) -> Any:
    if dataclasses.is_dataclass(hint):
        return from_dict(hint, value, where)
    origin = get_origin(hint)
    if origin is Literal:
        check_choice(where, value, get_args(hint))
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"{where} must be a list, got {value!r}")
        return tuple(
            float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v for v in value
        )
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where} must be a number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{where} must be an integer, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{where} must be true or false, got {value!r}")
        return value
    return value
