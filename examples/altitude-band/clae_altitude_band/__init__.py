"""Example third-party plugin: an altitude-band behavior, its probe metric, reward term and
command, written against ``clae_sdk.interfaces`` only."""

from __future__ import annotations

from collections.abc import Callable

import typer

from clae_altitude_band.band import Altitude, OutsideBand, outside_band
from clae_altitude_band.behavior import AltitudeBandBehavior, AltitudeBandConfig
from clae_sdk.interfaces import hookimpl

__all__ = ["Altitude", "AltitudeBandBehavior", "AltitudeBandConfig", "OutsideBand",
           "outside_band"]


@hookimpl
def clae_register_behaviors(register: Callable[..., None]) -> None:
    """The behavior ``altitude_band``."""
    register(name="altitude_band", item=AltitudeBandBehavior(),
             description="keep the altitude inside [low, high] on the way to the goal")


@hookimpl
def clae_register_probe_metrics(register: Callable[..., None]) -> None:
    """The probe metric ``altitude``."""
    register(name="altitude", item=Altitude(), description="robot height z")


@hookimpl
def clae_register_reward_terms(register: Callable[..., None]) -> None:
    """The reward term ``outside_altitude_band``."""
    register(name="outside_altitude_band", item=OutsideBand(), description="metres outside band")


@hookimpl
def clae_register_commands(app: typer.Typer) -> None:
    """The command ``clae altitude-band``."""
    @app.command("altitude-band")
    def altitude_band(
        low: float = typer.Option(1.0, help="Lower edge of the band (m)."),
        high: float = typer.Option(2.0, help="Upper edge of the band (m)."),
        z: float = typer.Option(..., help="A height to check (m)."),
    ) -> None:
        """Say how far a height is outside the altitude band."""
        import torch

        outside = float(outside_band(torch.tensor(z), low, high))
        print(f"z={z:.2f} m is {outside:.2f} m outside the band [{low:.2f}, {high:.2f}]")
