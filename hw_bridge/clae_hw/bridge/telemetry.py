"""Hardware telemetry into the SDK's zenoh keys (``docs/telemetry.md``), through the SDK's
own ``TelemetryPublisher``: ``clae telemetry watch``, ``serve`` and ``record`` work unchanged.

One step carries every drone (robot ``i`` is the swarm's drone ``i``, key
``clae/<run>/cf<i>/state``), published whenever a drone's state estimate brought something
new: ``pos``/``vel`` from ``stateEstimate``, ``goal`` from the swarm file, ``thrusts`` the
app's normalized motor forces (``claeCtl.f0..f3``), ``gains``/``offsets`` the logged edit
params split by the bundle's edit form, ``latents`` the bundle's selected latent indices.
``t`` is seconds since the flight started (ground-station clock). A drone whose data
stopped keeps its last values (the bridge prints its age). The world (obstacles, cameras,
goals) is published once at the start.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from clae_hw.bridge.bundle import BundleInfo
from clae_hw.bridge.link import Drone
from clae_hw.bridge.names import STATE, AppNames
from clae_hw.bridge.swarmfile import SwarmSpec


class TelemetryBridge:
    """Publishes the drones of a flight through a ``TelemetryPublisher``."""

    def __init__(self, publisher: Any, drones: list[Drone], spec: SwarmSpec, names: AppNames,
                 bundle: BundleInfo | None, clock: Callable[[], float] = time.monotonic) -> None:
        self.publisher = publisher
        self.drones = drones
        self.spec = spec
        self.names = names
        self._clock = clock
        self._t0 = clock()
        self._last_seq = -1
        self.steps = 0
        gains, offsets = bundle.edit_layout(len(names.edit_params)) if bundle else ([], [])
        self._k = len(gains)
        self._gains = tuple(names.edit_params[i] for i in gains)
        self._offsets = tuple(names.edit_params[i] for i in offsets)
        self._latents = list(bundle.latents[:self._k]) if bundle else []
        self._goals = np.array([d.goal for d in spec.drones], dtype=float)

    def start(self) -> None:
        """Publish the world; the flight clock starts now."""
        self._t0 = self._clock()
        self.publisher.publish_world(self.spec.world(), env=0)

    def publish(self) -> bool:
        """Publish a step if any drone's state estimate is new since the last one."""
        views = [d.state.view() for d in self.drones]
        seq = sum(v.seq for v in views)
        if seq == self._last_seq or not any(v.seq for v in views):
            return False
        self._last_seq = seq
        pos = np.array([v.vector(STATE[0:3]) for v in views])
        vel = np.array([v.vector(STATE[3:6]) for v in views])
        thrusts = np.array([v.vector(self.names.forces[:4]) for v in views])
        step: dict[str, Any] = {"pos": pos, "vel": vel, "goal": self._goals, "thrusts": thrusts}
        if self._k:
            step["gains"] = np.array([v.vector(self._gains, 1.0) for v in views])
            step["offsets"] = (np.array([v.vector(self._offsets) for v in views])
                               if self._offsets else np.zeros((len(views), self._k)))
            step["latents"] = np.array(self._latents)
        for name in ("pos", "vel", "thrusts", "gains", "offsets"):
            if name in step:  # JSON has no NaN: a non-finite value (excluded drone) reads 0
                step[name] = np.nan_to_num(step[name], nan=0.0, posinf=0.0, neginf=0.0)
        published = self.publisher.publish_step(self._clock() - self._t0, step, env=0)
        self.steps += int(bool(published))
        return bool(published)
