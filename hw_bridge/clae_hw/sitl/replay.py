"""The SDK's own simulation of an episode a ``SimWorld`` flew: same scenario and seed, same
starting states, the bundle's torch models in place of the C core.

The steered window is from the first tick the core flew a drone to the first tick after it
that the core stopped flying one (the landing). Inside it, a drone whose steering has not
begun yet is held where the world held it (its recorded state, set after every step as
the world sets its kinematic drones); each drone's steering starts at its own tick, with
its own ``action_repeat`` phase, as the C core's does (one ``ClosedLoopMethod`` per start
tick, each built as ``clae eval`` builds the bundle's ``clae`` method). ``compare(record,
bundle, scenario, seed)`` returns both trajectories.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from clae_hw.sitl.world import WorldRecord


@dataclass
class Comparison:
    """Positions [T, N, 3] over the steered window, flown (C core) and simulated (torch)."""

    window: tuple[int, int]     # record rows [start, end)
    flown: np.ndarray
    simulated: np.ndarray
    starts: np.ndarray          # [N] row where each drone's steering began

    @property
    def deviation(self) -> np.ndarray:
        """[T, N] distance between the two (m)."""
        return np.linalg.norm(self.flown - self.simulated, axis=-1)


def steered_window(record: WorldRecord) -> tuple[int, int]:
    """Rows ``[start, end)``: the core flew some drone at ``start``; at ``end`` it stopped
    flying a drone it flew at ``end - 1`` (or the record ends)."""
    any_flown = record.flown.any(axis=1)
    if not any_flown.any():
        raise ValueError("the core flew no drone in this record")
    start = int(np.argmax(any_flown))
    stopped = record.flown[start:-1] & ~record.flown[start + 1:]
    rows = np.flatnonzero(stopped.any(axis=1))
    end = start + int(rows[0]) + 1 if len(rows) else len(record.flown)
    return start, end


@torch.no_grad()
def compare(record: WorldRecord, bundle: Path, scenario: str, seed: int) -> Comparison:
    """The world's steered window next to the SDK's simulation of it."""
    from clae_sdk.behavior import behavior_generator, reset_behavior
    from clae_sdk.export.bundle import STEER_CONFIG
    from clae_sdk.plugins import get
    from clae_sdk.sim.core import Simulator
    from clae_sdk.steering.method_specs import MethodSpec, build_method, spec_from_run

    config = Path(bundle) / STEER_CONFIG
    if not config.is_file():
        raise ValueError(f"bundle {bundle}: no steering policy to simulate ({config})")
    behavior = get("behaviors", json.loads(config.read_text())["behavior"])
    spec = spec_from_run(MethodSpec("clae"), config.parent, behavior.name)  # as clae eval
    start, end = steered_window(record)
    n = record.pos.shape[1]
    sim = Simulator(1, n, scenario, noise=False, seed=seed)
    context = reset_behavior(behavior, sim.state, sim.world, behavior_generator(seed))
    begins = np.full(n, -1)
    for i in range(n):
        rows = np.flatnonzero(record.started[start:end, i])
        if len(rows):
            begins[i] = start + int(rows[0])

    def set_rows(t: int, drones: np.ndarray) -> None:
        if len(drones):
            values = {k: getattr(sim.state, k).clone() for k in record.state(t)}
            for k, v in record.state(t).items():
                values[k][0, drones] = torch.from_numpy(v[drones])
            sim.set_state(**values)

    set_rows(start, np.arange(n))
    sim.observe()
    methods: dict[int, Any] = {}
    positions = []
    for t in range(start, end):
        positions.append(sim.state.pos[0].numpy().copy())
        if t in begins:  # the drones whose steering starts now: a method of their own
            method, _ = build_method(spec, behavior)
            method.start(sim, behavior, context)
            methods[t] = method
        actions = torch.zeros(1, n, 4)
        for b, method in methods.items():
            steered = method.actions(sim.obs, sim.state, context)
            mine = torch.from_numpy(begins == b)
            actions[0, mine] = steered[0, mine]
        sim.step(actions)
        if t + 1 < len(record.pos):  # the drones the world held during tick t
            set_rows(t + 1, np.flatnonzero(~record.flown[t]))
            sim.observe()
    return Comparison((start, end), record.pos[start:end].copy(), np.stack(positions), begins)
