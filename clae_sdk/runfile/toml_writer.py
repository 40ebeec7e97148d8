"""A tiny TOML writer for the flat values of a run file (``tomllib`` only reads).

Tables of ``key = value`` lines; values are booleans, integers, floats (``repr``, which
reads back to the same float), strings (basic strings) and arrays of those. ``None``
cannot be written in TOML: the key becomes a comment saying it is unset.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f",
            "\r": "\\r"}


def toml_string(text: str) -> str:
    """A TOML basic string."""
    out = []
    for ch in text:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def toml_value(value: Any) -> str:
    """One value as TOML."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} ({type(value).__name__}) as TOML")


def _key(name: str) -> str:
    bare = name and all(ch.isalnum() or ch in "_-" for ch in name) and name.isascii()
    return name if bare else toml_string(name)


def dump_tables(tables: Mapping[str, Mapping[str, Any]],
                comments: Mapping[str, Mapping[str, str]] | None = None,
                header: str = "") -> str:
    """``[table]`` blocks of ``key = value  # comment`` lines (``None`` values commented)."""
    comments = comments or {}
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    for name, table in tables.items():
        if lines:
            lines.append("")
        lines.append(f"[{_key(name)}]")
        notes = comments.get(name, {})
        for key, value in table.items():
            note = f"  # {notes[key]}" if notes.get(key) else ""
            if value is None:
                lines.append(f"# {_key(key)} is unset{note}")
            else:
                lines.append(f"{_key(key)} = {toml_value(value)}{note}")
    return "\n".join(lines) + "\n"
