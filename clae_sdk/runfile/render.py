"""A resolved run config as TOML text (``clae run --print-config`` and ``config.toml``).

The text loads back to the same config, and printing that again gives the same text.
"""

from __future__ import annotations

from clae_sdk.runfile.config import RunConfig
from clae_sdk.runfile.schema import SECTIONS
from clae_sdk.runfile.toml_writer import dump_tables

HEADER = ("clae run file, fully resolved: every field with its value or default.\n"
          "Relative 'path' values start from the run directory ([run] out).")


def field_help(cfg: RunConfig) -> dict[str, dict[str, str]]:
    """``{section: {field: help}}`` of every field, the dynamic ones included."""
    from clae_sdk.plugins import get_registry
    from clae_sdk.runfile.load import dynamic_fields

    behavior = get_registry().get("behaviors", cfg.steer.behavior)
    dynamic = dynamic_fields(behavior, cfg.sae.architecture)
    out = {}
    for name, spec in SECTIONS.items():
        fields = [*spec.fields, *dynamic.get(spec.dynamic, [])]
        out[name] = {f.name: f.help for f in fields}
    return out


def config_toml(cfg: RunConfig) -> str:
    """The config as TOML, one commented line per field."""
    return dump_tables(cfg.tables(), field_help(cfg), HEADER)
