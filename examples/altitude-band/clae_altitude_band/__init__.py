"""Example third-party plugin: registers a probe metric, a reward term and a command."""

from __future__ import annotations

import typer

from clae_altitude_band.band import Altitude, OutsideBand
from clae_sdk.interfaces import hookimpl

__all__ = ["Altitude", "OutsideBand"]


@hookimpl
def clae_register_probe_metrics(register):
    register(name="altitude", item=Altitude(), description="robot height z")


@hookimpl
def clae_register_reward_terms(register):
    register(name="outside_altitude_band", item=OutsideBand(), description="metres outside band")


@hookimpl
def clae_register_commands(app):
    @app.command("altitude-band")
    def altitude_band(
        low: float = typer.Option(1.0, help="Lower edge of the band (m)."),
        high: float = typer.Option(2.0, help="Upper edge of the band (m)."),
        z: float = typer.Option(..., help="A height to check (m)."),
    ) -> None:
        """Say how far a height is outside the altitude band."""
        import torch

        state = type("State", (), {"position": torch.tensor([[0.0, 0.0, z]])})()
        outside = float(OutsideBand(low, high).compute(state, None)[0])
        print(f"z={z:.2f} m is {outside:.2f} m outside the band [{low:.2f}, {high:.2f}]")
