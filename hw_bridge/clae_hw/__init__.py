"""CLAE hardware bridge (plugin ``hw``): the ground station for Crazyflie swarms
(``clae_hw.bridge``), software Crazyflies served over CRTP/UDP for real cflib
(``clae_hw.sitl``), and the ``clae hw`` commands."""

from __future__ import annotations

from typing import Any

from clae_sdk.hookspecs import hookimpl

__all__ = ["clae_register_commands"]


@hookimpl
def clae_register_commands(app: Any) -> None:
    """The command group ``clae hw`` (``scan``, ``deploy``, ``fly``, ``stop``, ``flash``,
    ``sim``)."""
    from clae_hw.cli import hw_app

    app.add_typer(hw_app, name="hw")
