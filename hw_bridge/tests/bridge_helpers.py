"""Helpers of the ground-station bridge's tests: software swarms that run the CLAE app's
uploads and serve ``clae.wHash``, swarm specs for them, models with faults of their own."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from clae_hw.appsource import FirmwareTocs, load_tocs
from clae_hw.bridge.swarmfile import DroneSpec, FlightSettings, SwarmSpec
from clae_hw.commands import Command, Land, Takeoff
from clae_hw.sitl import ClaeAppModel, SoftSwarm, with_weights_hash
from clae_hw.toc import Toc
from hw_helpers import free_ports

REPO = Path(__file__).resolve().parents[2]
VELOCITY = REPO / "clae_sdk" / "artifacts" / "velocity" / "clae"
MULTIPLICATIVE = REPO / "clae_sdk" / "artifacts" / "velocity" / "multiplicative"
BRIDGE_PORTS = 19900
SPACING = 0.5
FAST = FlightSettings(height=1.0, takeoff_seconds=0.4, land_seconds=0.4, start_tolerance=0.3)


class FaultyModel(ClaeAppModel):
    """A ``ClaeAppModel`` whose state estimate can turn non-finite (``nan = True``), whose
    clock can stop (``frozen = True``: the log timestamps stop advancing), whose take-off
    can lag (``climb_lag`` s longer than commanded) or stop short (``ceiling``, m)."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self.nan = False
        self.frozen_at: int | None = None
        self.climb_lag = 0.0
        self.ceiling = math.inf

    def on_command(self, command: Command) -> None:
        if isinstance(command, Takeoff):
            command = replace(command, height=min(command.height, self.ceiling),
                              duration=command.duration + self.climb_lag)
        super().on_command(command)

    def freeze(self) -> None:
        """Stop the clock the log timestamps come from."""
        self.frozen_at = super().clock_ms()

    def clock_ms(self) -> int:
        return self.frozen_at if self.frozen_at is not None else super().clock_ms()

    def log_value(self, name: str) -> float:
        if self.nan and name == "stateEstimate.x":
            return math.nan
        return super().log_value(name)


def without_weights_hash(tocs: FirmwareTocs) -> FirmwareTocs:
    """``tocs`` as a firmware from before ``clae.wHash`` serves them."""
    params = Toc([e for e in tocs.params if e.full_name != "clae.wHash"], "param")
    return FirmwareTocs(params=params, logs=tocs.logs, warnings=tocs.warnings)


def soft_swarm(n: int, weights_hash: int | None, model: type = ClaeAppModel,
               **kwargs: object) -> SoftSwarm:
    """``n`` software drones on free ports >= 19900, drone i at (0.5 i, 0, 0); serving
    ``clae.wHash = weights_hash`` (None: a firmware without that param)."""
    tocs = load_tocs()
    if weights_hash is not None:
        tocs = with_weights_hash(tocs, weights_hash)
    else:
        tocs = without_weights_hash(tocs)

    def make(i: int, tocs: FirmwareTocs) -> ClaeAppModel:
        return model(params=tocs.params.defaults(), start=(SPACING * i, 0.0, 0.0))

    return SoftSwarm(n, free_ports(n, BRIDGE_PORTS), make_model=make, tocs=tocs,
                     **kwargs)  # type: ignore[arg-type]


def spec_for(uris: list[str], bundle: Path = VELOCITY, *, obstacles: tuple = ((1.0, 1.0),
             (2.0, -1.0), (0.0, 3.0), (-1.5, 0.5)), cameras: tuple = ((0.0, 3.0, 0.0, -1.0),),
             flight: FlightSettings = FAST, behavior: str = "velocity") -> SwarmSpec:
    """A swarm spec for drones at (0.5 i, 0, 0): goal (0.5 i, 2, 1), group i // 4."""
    drones = tuple(DroneSpec(i, uri, (SPACING * i, 2.0, 1.0), group=i // 4,
                             start=(SPACING * i, 0.0, 0.0)) for i, uri in enumerate(uris))
    return SwarmSpec(behavior=behavior, bundle=bundle, drones=drones, side=0.6,
                     obstacles=obstacles, cameras=cameras, flight=flight)


def kinds(model: ClaeAppModel, *types: type) -> list[object]:
    """The commands of ``types`` a model received, in order."""
    return [c for c in list(model.commands) if isinstance(c, types)]


def flew(model: ClaeAppModel) -> bool:
    """The model got a take-off and, after it, a landing."""
    seen = kinds(model, Takeoff, Land)
    return bool(seen) and isinstance(seen[0], Takeoff) and isinstance(seen[-1], Land)
