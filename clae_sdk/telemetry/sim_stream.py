"""Streaming simulator episodes into telemetry: the world, every step of one env, outcomes."""

from __future__ import annotations

import time
from typing import Any

import torch

from clae_sdk.telemetry.publisher import TelemetryPublisher


class SimTelemetry:
    """Publishes env ``env`` of a :class:`~clae_sdk.sim.core.Simulator` as it runs.

    Episode loops call ``start(sim)`` after a reset, ``step(sim, actions)`` after every
    ``sim.step`` and ``end(outcomes)`` when the episode is over; ``realtime`` paces the
    loop at wall-clock speed for live viewing. Steps pass the publisher's
    rate limit (``--telemetry-rate``) before any tensor is read, and a full send queue
    drops them: the loop never waits for the network.
    """

    def __init__(self, publisher: TelemetryPublisher, env: int = 0, realtime: bool = False):
        self.publisher = publisher
        self.env = env
        self.realtime = realtime
        self._wall_start = time.monotonic()

    def start(self, sim: Any) -> None:
        self._wall_start = time.monotonic()
        self.publisher.publish_world(sim.world, env=self.env)

    def step(self, sim: Any, actions: torch.Tensor, edits: dict[str, Any] | None = None) -> None:
        """Publish this step of env ``env`` (``edits``: gains, offsets, latents)."""
        if self.realtime:  # watching live: hold the loop to wall-clock speed
            ahead = float(sim.state.time[self.env]) - (time.monotonic() - self._wall_start)
            if ahead > 0:
                time.sleep(ahead)
        if not self.publisher.due(self.env):
            self.publisher.stats.decimated += 1
            return
        s, e = sim.state, self.env
        drones = {"pos": s.pos[e], "vel": s.vel[e], "goal": s.goals[e],
                  "thrusts": (actions[e].clamp(-1, 1) + 1) / 2,
                  "collision": s.collided[e], **(edits or {})}
        self.publisher.publish_step(float(s.time[e]), drones, env=e)

    def end(self, outcomes: Any) -> None:
        """Publish the episode metrics of env ``env`` from the simulator's ``Outcomes``."""
        e = self.env
        self.publisher.publish_episode({
            "collision_free": bool(outcomes.collision_free[e]),
            "success_rate": float(outcomes.success_rate[e]),
            "goal_distance": float(outcomes.goal_distance[e].mean()),
        }, env=e)
