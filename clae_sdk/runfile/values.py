"""Checking a TOML value against a field's type hint, and naming types for errors and docs.

The flat types a run file uses: ``bool``, ``int``, ``float`` (an integer is accepted),
``str``, ``Literal[...]`` strings, ``list[X]`` / ``tuple[X, ...]`` of those, and
``X | None`` (TOML has no null: leave the key out for ``None``).
"""

from __future__ import annotations

import types
import typing
from typing import Any, Literal

from clae_sdk.errors import ClaeError

_NAMES = {bool: "a boolean", int: "an integer", float: "a number", str: "a string"}


def optional_inner(kind: Any) -> Any:
    """``X`` for ``X | None``, otherwise ``kind``."""
    if typing.get_origin(kind) in (typing.Union, types.UnionType):
        rest = [a for a in typing.get_args(kind) if a is not type(None)]
        if len(rest) == 1:
            return rest[0]
    return kind


def is_optional(kind: Any) -> bool:
    return type(None) in typing.get_args(kind)


def type_name(kind: Any) -> str:
    """``an integer``, ``a list of strings``, ``one of "a", "b"``..."""
    inner = optional_inner(kind)
    origin = typing.get_origin(inner)
    if origin is Literal:
        return "one of " + ", ".join(f'"{a}"' for a in typing.get_args(inner))
    if origin in (list, tuple):
        item = type_name(typing.get_args(inner)[0])
        return "a list of " + item.split(" ", 1)[-1] + "s"
    return _NAMES.get(inner, getattr(inner, "__name__", str(inner)))


def toml_type(value: Any) -> str:
    """The TOML name of a parsed value's type."""
    if isinstance(value, bool):
        return "a boolean"
    for kind, name in (((int,), "an integer"), ((float,), "a float"), ((str,), "a string"),
                       ((list,), "an array"), ((dict,), "a table")):
        if isinstance(value, kind):
            return name
    return type(value).__name__


def _fail(kind: Any, value: Any) -> ClaeError:
    return ClaeError(f"expected {type_name(kind)}, got {value!r} ({toml_type(value)})")


def check_value(value: Any, kind: Any) -> Any:
    """``value`` as the type ``kind`` wants; raises ``ClaeError`` saying what was expected."""
    inner = optional_inner(kind)
    origin = typing.get_origin(inner)
    if origin is Literal:
        choices = typing.get_args(inner)
        if not isinstance(value, str):
            raise _fail(kind, value)
        if value not in choices:
            raise ClaeError(f"unknown value {value!r}; accepted: {', '.join(choices)}")
        return value
    if origin in (list, tuple):
        item = typing.get_args(inner)[0]
        if not isinstance(value, list):
            raise _fail(kind, value)
        try:
            return [check_value(v, item) for v in value]
        except ClaeError:
            raise _fail(kind, value) from None
    if inner is bool:
        if not isinstance(value, bool):
            raise _fail(kind, value)
        return value
    if inner is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _fail(kind, value)
        return value
    if inner is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _fail(kind, value)
        return float(value)
    if inner is str:
        if not isinstance(value, str):
            raise _fail(kind, value)
        return value
    raise ClaeError(f"fields of type {inner!r} cannot be set from a run file")
