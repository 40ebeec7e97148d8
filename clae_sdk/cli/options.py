"""Shared CLI option helpers: ``key=value`` parameters checked against a dataclass."""

from __future__ import annotations

import dataclasses
import typing
from typing import Any

import typer


def parse_params(cls: type, pairs: list[str], option: str = "--param") -> dict[str, Any]:
    """Turn ``["k=1.5", ...]`` into typed values for the fields of dataclass ``cls``."""
    hints = typing.get_type_hints(cls)
    fields = {f.name for f in dataclasses.fields(cls)}
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, raw = pair.partition("=")
        if not sep or key not in fields:
            accepted = ", ".join(sorted(fields))
            raise typer.BadParameter(f"{pair!r}: expected KEY=VALUE with KEY one of {accepted}",
                                     param_hint=option)
        kind = hints.get(key)
        optional = [t for t in typing.get_args(kind) if t is not type(None)]
        if type(None) in typing.get_args(kind) and len(optional) == 1:  # e.g. float | None
            if raw.lower() == "none":
                out[key] = None
                continue
            kind = optional[0]
        try:
            if kind is bool:
                out[key] = raw.lower() in ("1", "true", "yes", "on")
            elif kind in (int, float, str):
                out[key] = kind(raw)
            else:
                out[key] = raw
        except ValueError:
            raise typer.BadParameter(f"{pair!r}: {key} must be {kind.__name__}",
                                     param_hint=option) from None
    return out


def check_choice(value: str, accepted: list[str], option: str) -> str:
    """Raise a one-line usage error unless ``value`` is one of ``accepted``."""
    if value not in accepted:
        raise typer.BadParameter(f"{value!r} is not one of: {', '.join(accepted)}",
                                 param_hint=option)
    return value
