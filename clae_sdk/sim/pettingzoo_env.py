"""PettingZoo ``ParallelEnv`` view of one simulated world: one agent per drone.

Agents are ``cf0`` ... ``cf{N-1}``; observations are the 40-value vectors, actions four motor
commands in [-1, 1], rewards QuadSwarm's (``clae_sdk.sim.reward``) unless a ``reward_fn`` is
given. Episodes end by truncation after 15 s (or ``max_cycles`` steps if set); collisions do
not terminate. ``reset(seed=s)`` restarts the world sequence of seed ``s``; ``reset()``
without a seed moves on to the next world of the current seed.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
from gymnasium import spaces
from pettingzoo import ParallelEnv

from clae_sdk.sim.core import Simulator
from clae_sdk.sim.reward import quadswarm_reward
from clae_sdk.sim.scenario import Scenario
from clae_sdk.sim.spaces import action_space, observation_space
from clae_sdk.sim.state import SimState

RewardFn = Callable[[SimState, torch.Tensor], torch.Tensor]


class SwarmParallelEnv(ParallelEnv):
    """One world of ``num_drones`` Crazyflies as a PettingZoo parallel environment."""

    metadata = {"name": "clae_swarm_v0", "render_modes": []}

    def __init__(self, scenario: str | Scenario = "o_random", num_drones: int = 8, *,
                 noise: bool = True, seed: int = 0, reward_fn: RewardFn | None = None,
                 max_cycles: int | None = None, **sim_options):
        self.sim = Simulator(1, num_drones, scenario, noise=noise, seed=seed, **sim_options)
        self.possible_agents = [f"cf{i}" for i in range(num_drones)]
        self.agents: list[str] = []
        self.max_cycles = max_cycles
        self.render_mode = None
        self._observation_space = observation_space(self.sim.obs_dim)  # one object, as
        self._action_space = action_space()  # PettingZoo expects for every call
        arm = self.sim.params.arm
        self.reward_fn = reward_fn or (lambda state, actions: quadswarm_reward(state, actions,
                                                                                arm))

    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._action_space

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs = self.sim.reset(seed=seed)
        self.agents = self.possible_agents[:]
        return self._per_agent(obs[0]), {agent: {} for agent in self.agents}

    def step(self, actions: dict[str, np.ndarray]):
        missing = [agent for agent in self.agents if agent not in actions]
        if missing:
            raise ValueError(f"no action for live agent(s) {missing}")
        batch = np.stack([np.asarray(actions.get(a, np.zeros(4)), dtype=np.float32)
                          for a in self.possible_agents])[None]
        obs, info = self.sim.step(torch.from_numpy(batch))
        reward = self.reward_fn(self.sim.state, torch.from_numpy(batch))[0].cpu().numpy()
        limit = self.sim.config.episode_steps
        if self.max_cycles is not None:
            limit = min(limit, self.max_cycles)
        done = int(self.sim.batch.tick[0]) >= limit
        agents = self.agents
        out = (self._per_agent(obs[0]), {a: float(reward[i]) for i, a in enumerate(agents)},
               {a: False for a in agents}, {a: done for a in agents},
               {a: {"nonfinite_actions": int(info["nonfinite_actions"][0, i])}
                for i, a in enumerate(agents)})
        if done:
            self.agents = []
        return out

    def _per_agent(self, obs: torch.Tensor) -> dict[str, np.ndarray]:
        values = obs.cpu().numpy()
        return {agent: values[i] for i, agent in enumerate(self.agents)}
