"""CLAE hardware bridge (plugin ``hw``): software Crazyflies served over CRTP/UDP for real
cflib, and the ``clae hw`` commands."""

from __future__ import annotations

from typing import Any

from clae_sdk.hookspecs import hookimpl

__all__ = ["clae_register_commands"]


@hookimpl
def clae_register_commands(app: Any) -> None:
    """The command group ``clae hw`` (``clae hw sim``)."""
    from clae_hw.cli import hw_app

    app.add_typer(hw_app, name="hw")
