"""Helpers for the simulator tests."""

from __future__ import annotations

import torch

from clae_sdk.sim.scenario import Scenario
from clae_sdk.sim.world import World


class Fixed(Scenario):
    """Hand-placed starts, goals and obstacles (the same in every env)."""

    name = "fixed_test"

    def __init__(self, starts, goals=None, obstacles=(), radius: float = 0.3):
        self.starts = torch.as_tensor(starts, dtype=torch.float32)
        self.goals = self.starts.clone() if goals is None else torch.as_tensor(
            goals, dtype=torch.float32)
        self.obstacles = torch.as_tensor(obstacles, dtype=torch.float32).reshape(-1, 2)
        self.radius = radius

    def sample(self, generator, num_envs, num_drones, device="cpu"):
        def rep(t):
            return t.unsqueeze(0).expand(num_envs, *t.shape).clone()

        return World(rep(self.obstacles), self.radius, rep(self.starts), rep(self.goals)).to(device)
