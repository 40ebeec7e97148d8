"""Gymnasium ``VectorEnv`` view of the batched simulator: every drone is one sub-environment.

``num_envs = num_worlds * num_drones``; sub-env ``w * num_drones + i`` is drone ``i`` of
world ``w``. All drones of a world share its episode, so they truncate together after 15 s
(nothing terminates). Autoreset mode is NEXT_STEP (gymnasium's default): the step after a
truncation resets those worlds, ignores their actions and returns their first observation
with reward 0. Observations, rewards and flags are numpy arrays.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from clae_sdk.sim.core import Simulator
from clae_sdk.sim.reward import quadswarm_reward
from clae_sdk.sim.scenario import Scenario
from clae_sdk.sim.spaces import action_space, observation_space
from clae_sdk.sim.state import SimState

RewardFn = Callable[[SimState, torch.Tensor], torch.Tensor]


class SwarmVectorEnv(VectorEnv):
    """``num_worlds`` simulated worlds of ``num_drones`` drones, one sub-env per drone."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_worlds: int = 1, num_drones: int = 8,
                 scenario: str | Scenario = "o_random", *, noise: bool = True, seed: int = 0,
                 reward_fn: RewardFn | None = None, **sim_options):
        self.sim = Simulator(num_worlds, num_drones, scenario, noise=noise, seed=seed,
                             **sim_options)
        self.num_worlds, self.num_drones = num_worlds, num_drones
        self.num_envs = num_worlds * num_drones
        self.single_observation_space = observation_space(self.sim.obs_dim)
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        arm = self.sim.params.arm
        self.reward_fn = reward_fn or (lambda state, actions: quadswarm_reward(state, actions,
                                                                                arm))
        self._pending = np.zeros(num_worlds, dtype=bool)  # worlds to reset at the next step

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._pending[:] = False
        return self._flat(self.sim.reset(seed=seed)), {}

    def step(self, actions):
        batch = torch.as_tensor(np.asarray(actions, dtype=np.float32)).reshape(
            self.num_worlds, self.num_drones, 4)
        self.sim.step(batch)
        reward = self.reward_fn(self.sim.state, batch).cpu().numpy()
        truncated = (self.sim.batch.tick >= self.sim.config.episode_steps).cpu().numpy()
        if self._pending.any():
            worlds = np.flatnonzero(self._pending)
            self.sim.reset(env_ids=worlds.tolist())
            reward[worlds] = 0.0
            truncated[worlds] = False
        self._pending = truncated.copy()
        per_drone = np.repeat(truncated, self.num_drones)
        return (self._flat(self.sim.obs), reward.reshape(-1).astype(np.float32),
                np.zeros(self.num_envs, dtype=bool), per_drone, {})

    def _flat(self, obs: torch.Tensor) -> np.ndarray:
        return obs.reshape(self.num_envs, -1).cpu().numpy()
