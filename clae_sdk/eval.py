"""Deterministic evaluation: noise off, fixed seeds, the same worlds for every method.

Episode ``k`` of an evaluation with seed ``s`` and batch size ``B`` is env ``k mod B`` in
simulator episode ``k div B`` of a simulator seeded with ``s``; with the defaults every
method is evaluated on exactly the same worlds.

:func:`run_episodes` is the one episode loop: it drives an :class:`EpisodeDriver` (what
acts, and what it records) and returns the general metrics. :func:`evaluate_policy` drives
a plain policy; :func:`clae_sdk.steering.evaluate.evaluate_method` a steering method with a
behavior's context and metrics.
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


class EpisodeDriver:
    """What :func:`run_episodes` drives through each batch of episodes.

    ``start(sim, keep)`` after every (re)set of the simulator (only envs ``[0, keep)`` of
    the batch count towards the evaluation); ``act(sim)`` returns the actions ``[E, N, 4]``
    for ``sim.obs``; ``observe(sim)`` after every ``sim.step``.
    """

    def start(self, sim: Simulator, keep: int) -> None:
        """A new batch of episodes begins."""

    def act(self, sim: Simulator) -> torch.Tensor:
        raise NotImplementedError

    def observe(self, sim: Simulator) -> None:
        """The step's new state is in ``sim``."""


class PolicyDriver(EpisodeDriver):
    """A plain policy: ``actions = policy(obs)``."""

    def __init__(self, policy: PolicyFn):
        self.policy = policy

    def act(self, sim: Simulator) -> torch.Tensor:
        return self.policy(sim.obs)


Outcomes = tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]
"""Per episode and robot: collision-free, success, final goal distance, first time at goal."""


@torch.no_grad()
def run_episodes(
    driver: EpisodeDriver,
    scenario: str = "o_random",
    episodes: int = 1000,
    seed: int = DEFAULT_SEED,
    batch: int = DEFAULT_BATCH,
    num_drones: int = 8,
    episode_seconds: float = 15.0,
    device: str | torch.device = "cpu",
    progress: bool = True,
    telemetry: SimTelemetry | None = None,
    label: str | None = None,
) -> EpisodeMetrics:
    """Run ``episodes`` deterministic episodes driven by ``driver``; the general metrics."""
    return summarize(*episode_outcomes(driver, scenario, episodes, seed, batch, num_drones,
                                       episode_seconds, device, progress, telemetry, label))


def episode_batches(episodes: int, batch: int = DEFAULT_BATCH) -> int:
    """How many simulator batches ``episodes`` episodes take."""
    batch = min(batch, episodes)
    return (episodes + batch - 1) // batch


@torch.no_grad()
def episode_outcomes(
    driver: EpisodeDriver,
    scenario: str = "o_random",
    episodes: int = 1000,
    seed: int = DEFAULT_SEED,
    batch: int = DEFAULT_BATCH,
    num_drones: int = 8,
    episode_seconds: float = 15.0,
    device: str | torch.device = "cpu",
    progress: bool = True,
    telemetry: SimTelemetry | None = None,
    label: str | None = None,
    batches: range | None = None,
) -> Outcomes:
    """:func:`run_episodes`' outcomes of every episode, in order. The sharding hook:
    ``batches`` runs only those simulator batches (a range of ``0 ..
    episode_batches(episodes, batch)``); the ones before are reset and started but not
    stepped (the step counter moved on as if they were), so each batch sees exactly the
    worlds, references and simulator state it sees in a whole evaluation."""
    batch = min(batch, episodes)
    sim = Simulator(batch, num_drones, scenario, noise=False, seed=seed, device=device,
                    episode_seconds=episode_seconds)
    radius = sim.config.success_radius
    parts: dict[str, list[torch.Tensor]] = {"free": [], "success": [], "dist": [], "first": []}
    chunks = episode_batches(episodes, batch)
    batches = range(chunks) if batches is None else batches
    steps = sim.config.episode_steps
    with progress_bar(progress) as bar:
        task = bar.add_task(label or f"evaluate on {scenario}",
                            total=len(batches) * steps, info="")
        for chunk in range(min(chunks, batches.stop)):
            if chunk:
                sim.reset()
            keep = min(batch, episodes - chunk * batch)
            driver.start(sim, keep)
            if chunk not in batches:
                state = sim.state_dict()
                sim.load_state_dict({**state, "steps": state["steps"] + steps})
                continue
            timer = GoalTimer((batch, num_drones), sim.device)
            if telemetry is not None:
                telemetry.start(sim)
            for _ in range(steps):
                actions = driver.act(sim)
                sim.step(actions)
                timer.update(sim.state.goal_distance, sim.state.time, radius)
                driver.observe(sim)
                if telemetry is not None:
                    telemetry.step(sim, actions)
                bar.advance(task)
            out = sim.outcomes()
            if telemetry is not None:
                telemetry.end(out)
            parts["free"].append(out.collision_free[:keep].cpu())
            parts["success"].append(out.success[:keep].cpu())
            parts["dist"].append(out.goal_distance[:keep].cpu())
            parts["first"].append(timer.first[:keep].cpu())
    return tuple(torch.cat(parts[k]) for k in ("free", "success", "dist", "first"))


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
    return run_episodes(PolicyDriver(policy), scenario, episodes, seed, batch, num_drones,
                        episode_seconds, device, progress, telemetry)
