"""Deterministic evaluation of a steering method on a behavior.

The conventions of :mod:`clae_sdk.eval` (noise off, seed ``1_000_003``, episode ``k`` is
env ``k mod B`` of simulator episode ``k div B``) and its episode loop, so every method
sees the same worlds. The behavior's context is rebuilt at every batch of episodes from
one generator, ``behavior_generator(seed)``, so every method also gets the same
references. After every step, the behavior's ``record_columns`` of the state reached are
accumulated over the envs that count and all robots (steps ``1..T`` of every episode: the
initial state, which no method can change, is left out) and reduced by
:class:`~clae_sdk.steering.streaming.StreamingBehaviorMetrics` block by block.
"""

from __future__ import annotations

from typing import Any

import torch

from clae_sdk.behavior import Behavior, behavior_generator, record_columns, reset_behavior
from clae_sdk.eval import DEFAULT_BATCH, DEFAULT_SEED, EpisodeDriver, run_episodes
from clae_sdk.sim.core import Simulator
from clae_sdk.steering.methods import SteeringMethod
from clae_sdk.steering.streaming import DEFAULT_BLOCK_STEPS, StreamingBehaviorMetrics
from clae_sdk.telemetry.sim_stream import SimTelemetry, edit_stream_of


class MethodDriver(EpisodeDriver):
    """Drives ``method`` with the behavior's context and records its columns."""

    def __init__(self, method: SteeringMethod, behavior: Behavior, seed: int,
                 metrics: StreamingBehaviorMetrics):
        self.method, self.behavior, self.metrics = method, behavior, metrics
        self.generator = behavior_generator(seed)
        self.context: Any = None
        self.keep = 0

    def start(self, sim: Simulator, keep: int) -> None:
        self.keep = keep
        self.context = reset_behavior(self.behavior, sim.state, sim.world, self.generator)
        self.method.start(sim, self.behavior, self.context)

    def act(self, sim: Simulator) -> torch.Tensor:
        return self.method.actions(sim.obs, sim.state, self.context)

    def observe(self, sim: Simulator) -> None:
        columns = record_columns(self.behavior, sim.state, self.context)
        self.metrics.add({name: value[:self.keep] for name, value in columns.items()})


def resolve_behavior(behavior: str | Behavior) -> Behavior:
    """A registered behavior's instance (names are looked up in the registry)."""
    if isinstance(behavior, str):
        from clae_sdk.plugins import get_registry

        return get_registry().get("behaviors", behavior)
    return behavior


def evaluate_method(method: SteeringMethod, behavior: str | Behavior, episodes: int = 1000,
                    seed: int = DEFAULT_SEED, batch: int = DEFAULT_BATCH,
                    scenario: str | None = None, device: str | torch.device = "cpu",
                    progress: bool = True, num_drones: int = 8,
                    episode_seconds: float = 15.0,
                    block_steps: int = DEFAULT_BLOCK_STEPS,
                    telemetry: SimTelemetry | None = None) -> dict[str, float]:
    """General metrics (:class:`~clae_sdk.metrics.EpisodeMetrics`) and the behavior's
    metrics of ``method`` over ``episodes`` deterministic episodes (``scenario=None``: the
    behavior's scenario). Bit-identical for the same arguments. ``telemetry`` streams one
    env of every batch live."""
    behavior = resolve_behavior(behavior)
    scenario = scenario or behavior.scenario
    metrics = StreamingBehaviorMetrics(behavior, block_steps)
    driver = MethodDriver(method, behavior, seed, metrics)
    if telemetry is not None and telemetry.edit is None:  # stream the method's edit too
        telemetry.edit = edit_stream_of(method)
    general = run_episodes(driver, scenario, episodes, seed, batch, num_drones,
                           episode_seconds, device, progress, telemetry,
                           label=f"{method.name} on {behavior.name}/{scenario}")
    return {**general.as_dict(), **metrics.result()}
