"""Shared CLI option helpers: ``key=value`` parameters checked against a dataclass."""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Callable
from pathlib import Path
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
                if kind is float and not math.isfinite(out[key]):
                    raise ValueError(raw)
            else:
                out[key] = raw
        except ValueError:
            raise typer.BadParameter(f"{pair!r}: {key} must be a finite {kind.__name__}"
                                     if kind is float else f"{pair!r}: {key} must be "
                                     f"{kind.__name__}", param_hint=option) from None
    return out


def check_choice(value: str, accepted: list[str], option: str) -> str:
    """Raise a one-line usage error unless ``value`` is one of ``accepted``."""
    if value not in accepted:
        from clae_sdk.errors import plugin_filter_note

        listed = ", ".join(accepted) or "(none registered)"
        raise typer.BadParameter(f"{value!r} is not one of: {listed}{plugin_filter_note()}",
                                 param_hint=option)
    return value


def selected_latents(latents: str | None, probe: Path | None,
                     required: bool = True) -> tuple[list[int] | None, str]:
    """The latents of ``--latents 1,2,3`` or ``--probe probe.json`` (exactly one of them;
    neither gives ``None`` unless ``required``) and the option they came from."""
    from clae_sdk.steering.build import parse_latents, probe_latents

    both, neither = latents is not None and probe is not None, latents is None and probe is None
    if both or (required and neither):
        raise typer.BadParameter("give exactly one of --latents 1,2,3 or --probe probe.json",
                                 param_hint="--latents")
    if latents is not None:
        return parse_latents(latents), "--latents"
    if probe is not None:
        return probe_latents(probe), f"--probe {probe}"
    return None, "--latents"


def refuse_non_finite(command: Any) -> None:
    """Make every option and argument of ``command`` and its subcommands refuse a non-finite
    number (``nan``, ``inf``: Python's ``float`` takes them) with a usage error naming it."""
    for param in command.params:
        param.process_value = _finite(param.process_value, param)
    for sub in getattr(command, "commands", {}).values():
        refuse_non_finite(sub)


def _finite(process: Callable[..., Any], param: Any) -> Callable[..., Any]:
    def checked(ctx: Any, value: Any) -> Any:
        value = process(ctx, value)
        values = value if isinstance(value, list | tuple) else [value]
        bad = [v for v in values if isinstance(v, float) and not math.isfinite(v)]
        if bad:
            raise typer.BadParameter(f"{bad[0]!r} is not a finite number", ctx=ctx, param=param)
        return value

    return checked
