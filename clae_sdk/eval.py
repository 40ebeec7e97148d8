"""Deterministic evaluation: noise off, fixed seeds, the same worlds for every method.

Episode ``k`` of an evaluation with seed ``s`` and batch size ``B`` is env ``k mod B`` in
simulator episode ``k div B`` of a simulator seeded with ``s``; with the defaults every
method is evaluated on exactly the same worlds.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

from clae_sdk.metrics import EpisodeMetrics, GoalTimer, summarize
from clae_sdk.progress import progress_bar
from clae_sdk.sim.core import Simulator
from clae_sdk.telemetry.sim_stream import SimTelemetry

PolicyFn = Callable[[torch.Tensor], torch.Tensor]
DEFAULT_SEED = 1_000_003
DEFAULT_BATCH = 1000


@torch.no_grad()
def evaluate_policy(
    policy: PolicyFn,
    scenario: str = "o_random",
    episodes: int = 1000,
    seed: int = DEFAULT_SEED,
    batch: int = DEFAULT_BATCH,
    num_drones: int = 8,
    episode_seconds: float = 15.0,
    device: str | torch.device = "cpu",
    progress: bool = True,
    telemetry: SimTelemetry | None = None,
) -> EpisodeMetrics:
    """Run ``episodes`` deterministic episodes of ``policy`` (obs [E, N, 40] -> actions).

    ``telemetry`` streams env ``telemetry.env`` of every batch live."""
    batch = min(batch, episodes)
    sim = Simulator(batch, num_drones, scenario, noise=False, seed=seed, device=device,
                    episode_seconds=episode_seconds)
    radius = sim.config.success_radius
    parts: dict[str, list[torch.Tensor]] = {"free": [], "success": [], "dist": [], "first": []}
    chunks = (episodes + batch - 1) // batch
    with progress_bar(progress) as bar:
        task = bar.add_task(f"evaluate on {scenario}", total=chunks * sim.config.episode_steps,
                            info="")
        for chunk in range(chunks):
            obs = sim.reset() if chunk else sim.obs
            timer = GoalTimer((batch, num_drones), sim.device)
            if telemetry is not None:
                telemetry.start(sim)
            for _ in range(sim.config.episode_steps):
                actions = policy(obs)
                obs, _ = sim.step(actions)
                timer.update(sim.state.goal_distance, sim.state.time, radius)
                if telemetry is not None:
                    telemetry.step(sim, actions)
                bar.advance(task)
            out = sim.outcomes()
            if telemetry is not None:
                telemetry.end(out)
            keep = min(batch, episodes - chunk * batch)
            parts["free"].append(out.collision_free[:keep].cpu())
            parts["success"].append(out.success[:keep].cpu())
            parts["dist"].append(out.goal_distance[:keep].cpu())
            parts["first"].append(timer.first[:keep].cpu())
    return summarize(*(torch.cat(parts[k]) for k in ("free", "success", "dist", "first")))
