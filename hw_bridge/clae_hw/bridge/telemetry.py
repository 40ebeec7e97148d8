"""Hardware telemetry into the SDK's zenoh keys (``docs/telemetry.md``), through the SDK's
own ``TelemetryPublisher``: ``clae telemetry watch``, ``serve`` and ``record`` work unchanged.

One step carries every drone (robot ``i`` is the swarm's drone ``i``, key
``clae/<run>/cf<i>/state``), published whenever a drone's state estimate brought something
new: ``pos``/``vel`` from ``stateEstimate``, ``goal`` from the swarm file, ``thrusts`` the
app's normalized motor forces (``claeCtl.f0..f3``), ``gains``/``offsets`` the logged edit
params split by the bundle's edit form, ``latents`` the bundle's selected latent indices.
Before the steering policy's first decision, and whenever the app reports no edit (the
edit log not received yet, the app's all-zero edit params, steering off, an invalid state
estimate), a drone's ``gains``/``offsets`` are the edit form's identity (gain 1, offset 0,
from ``EditForm.identity``), not the zeros the app logs; a non-finite logged param reads
its identity value too (the app flies it unedited).
``t`` is seconds since the flight started (ground-station clock). A drone whose data
stopped keeps its last values (the bridge prints its age). The world (obstacles, cameras,
goals) is published once at the start.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from clae_hw.bridge.bundle import BundleInfo, logged_edit_sources
from clae_hw.bridge.link import Drone
from clae_hw.bridge.names import STATE, AppNames
from clae_hw.bridge.swarmfile import SwarmSpec

#: ``claeCtl.flags`` bits of a step whose logged edit params hold no decision (the core
#: zeroes them): CLAE_FLAG_STATE_INVALID, CLAE_FLAG_STEER_OFF (firmware/core/clae_config.h)
NO_EDIT_FLAGS = 0x0001 | 0x0080


def edit_identity(bundle: BundleInfo | None, logged: int) -> list[float]:
    """The identity value of each of the ``logged`` edit-param log variables the app fills
    for ``bundle``'s edit form (gain slots 1, offset slots 0), from the SDK's edit form."""
    if bundle is None or not bundle.latents or bundle.edit not in ("affine", "multiplicative"):
        return []
    from clae_sdk.edits import AffineEdit, MultiplicativeEdit

    form = AffineEdit() if bundle.edit == "affine" else MultiplicativeEdit()
    identity = form.identity(len(bundle.latents)).tolist()
    return [float(identity[i]) for i in logged_edit_sources(len(bundle.latents), bundle.edit,
                                                            logged)]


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
        identity = edit_identity(bundle, len(names.edit_params))
        self._gain_identity = np.array([identity[i] for i in gains], dtype=float)
        self._offset_identity = np.array([identity[i] for i in offsets], dtype=float)
        if not len(self._offset_identity):  # multiplicative: no offsets, reported as 0
            self._offset_identity = np.zeros(self._k)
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
            edits = [self._edit(v) for v in views]
            step["gains"] = np.array([g for g, _ in edits])
            step["offsets"] = np.array([o for _, o in edits])
            step["latents"] = np.array(self._latents)
        for name in ("pos", "vel", "thrusts"):
            # JSON has no NaN: a non-finite value (excluded drone) reads 0
            step[name] = np.nan_to_num(step[name], nan=0.0, posinf=0.0, neginf=0.0)
        published = self.publisher.publish_step(self._clock() - self._t0, step, env=0)
        self.steps += int(bool(published))
        return bool(published)

    def _edit(self, view: Any) -> tuple[np.ndarray, np.ndarray]:
        """The gains and offsets of one drone: the logged edit params, or the identity where
        the app reports no decision (see the module docstring). A param not received (yet)
        or not finite reads its identity value."""
        nan = math.nan
        gains = np.array(view.vector(self._gains, nan), dtype=float)
        offsets = np.array(view.vector(self._offsets, nan), dtype=float) if self._offsets \
            else np.full(self._k, nan)
        logged = np.concatenate([gains, offsets[:len(self._offsets)]])
        flags = view.values.get(self.names.flags, 0.0)
        no_edit = int(flags) & NO_EDIT_FLAGS if math.isfinite(flags) else False
        if no_edit or not np.any(np.isfinite(logged) & (logged != 0.0)):
            return self._gain_identity.copy(), self._offset_identity.copy()
        return (np.where(np.isfinite(gains), gains, self._gain_identity),
                np.where(np.isfinite(offsets), offsets, self._offset_identity))
