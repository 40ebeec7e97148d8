"""Collecting activations: base-policy rollouts recorded at the policy's intervention point.

Every ``every``-th control step of every env, each robot gives one row: its activation
``x = F(o)`` for the observation the policy acts on, and the columns the probes read,
taken from the true simulator state at that observation:

* ``velocity``, ``position``, ``goal`` [N, 3]; ``speed`` [N] (``|v|``); ``time`` [N] (s
  since the episode's start); ``collided`` [N] bool (a drone or obstacle collision earlier
  in the episode);
* with a behavior, its ``record_columns(state, context)`` (e.g. ``reference_velocity``);
  a name it shares with the columns above (``velocity``) takes the behavior's value.

``traj_id`` is ``(episode * envs + env) * drones + robot``: one id per robot trajectory,
so probe splits keep whole trajectories. Rows are ordered by step, then env, then robot.
Episodes restart together when they end, so ``steps`` may span several episodes.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch

from clae_sdk.behavior import behavior_generator, record_columns, reset_behavior
from clae_sdk.dataset import ActivationDataset
from clae_sdk.device import resolve_device
from clae_sdk.errors import ClaeError
from clae_sdk.intervention import policy_intervention_point
from clae_sdk.progress import progress_bar
from clae_sdk.sim.core import Simulator


@dataclass
class CollectConfig:
    """What to roll out: ``steps`` control steps of ``envs`` worlds, every ``every``-th kept."""

    policy: str = "base"
    scenario: str = "o_random"
    steps: int = 1500
    envs: int = 64
    drones: int = 8
    seed: int = 0
    every: int = 1
    noise: bool = True
    behavior: str | None = None
    episode_seconds: float = 15.0
    device: str = "cpu"


def _unchanged(_x: torch.Tensor) -> None:
    return None


def _state_columns(state) -> dict[str, torch.Tensor]:
    """The probe columns of every env and robot, ``[E, N, ...]``."""
    vel = state.vel
    time = state.time[:, None].expand(vel.shape[:2])
    return {"velocity": vel, "speed": vel.norm(dim=-1), "position": state.pos,
            "goal": state.goals, "time": time, "collided": state.collided}


@torch.no_grad()
def collect_activations(cfg: CollectConfig, progress: bool = True) -> ActivationDataset:
    """Roll out ``cfg.policy`` and return the recorded activations with their columns."""
    from clae_sdk.plugins import get_registry
    from clae_sdk.policies.loading import load_policy_spec

    if cfg.steps < 1 or cfg.envs < 1 or cfg.drones < 1 or cfg.every < 1:
        raise ClaeError("steps, envs, drones and every must all be >= 1")
    registry = get_registry()
    registry.get("scenarios", cfg.scenario)  # unknown names list the registered ones
    behavior = registry.get("behaviors", cfg.behavior) if cfg.behavior else None
    device = resolve_device(cfg.device)
    policy = load_policy_spec(cfg.policy, device, seed=cfg.seed)
    point_name, point = policy_intervention_point(cfg.policy)
    sim = Simulator(cfg.envs, cfg.drones, cfg.scenario, noise=cfg.noise, seed=cfg.seed,
                    device=device, episode_seconds=cfg.episode_seconds)
    generator = behavior_generator(cfg.seed)
    context = reset_behavior(behavior, sim.state, sim.world, generator) if behavior else None
    robot_ids = torch.arange(cfg.envs * cfg.drones, device=device).view(cfg.envs, cfg.drones)
    rows: dict[str, list[torch.Tensor]] = {}
    seen: list[torch.Tensor] = []
    episode = 0

    def keep(name: str, value: torch.Tensor) -> None:
        rows.setdefault(name, []).append(value.reshape(cfg.envs * cfg.drones, *value.shape[2:])
                                         .to("cpu", copy=True))

    with progress_bar(progress) as bar:
        task = bar.add_task(f"collect {cfg.policy} on {cfg.scenario}", total=cfg.steps, info="")
        for step in range(cfg.steps):
            record = step % cfg.every == 0
            seen.clear()
            actions = point.run(policy, seen.append if record else _unchanged, sim.obs)
            if record:
                state = sim.state
                keep("activations", seen[0])
                keep("traj_id", episode * cfg.envs * cfg.drones + robot_ids)
                columns = _state_columns(state)
                if behavior is not None:
                    columns.update(record_columns(behavior, state, context))
                for name, value in columns.items():
                    keep(name, value)
            _, info = sim.step(actions)
            if step + 1 < cfg.steps and bool(info["done"].all()):
                sim.reset()
                episode += 1
                if behavior is not None:
                    context = reset_behavior(behavior, sim.state, sim.world, generator)
            bar.advance(task)
    data = {name: torch.cat(parts) for name, parts in rows.items()}
    meta = {**asdict(cfg), "point": point_name, "episodes": episode + 1}
    activations, traj_id = data.pop("activations").float(), data.pop("traj_id")
    return ActivationDataset(activations, traj_id, data, meta)
