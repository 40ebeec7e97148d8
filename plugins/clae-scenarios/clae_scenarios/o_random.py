"""QuadSwarm's ``o_random``: obstacles, starts and goals in distinct random grid cells."""

from __future__ import annotations

import torch

from clae_scenarios.grid import GridScenario
from clae_sdk.sim import layout
from clae_sdk.sim.world import World


class ORandom(GridScenario):
    """``int(64 * density)`` cylinders; each drone gets its own free start and goal cell."""

    name = "o_random"

    def sample(self, generator: torch.Generator, num_envs: int, num_drones: int,
               device: torch.device | str = "cpu") -> World:
        n_obs = self.num_obstacles
        layout.check_room(n_obs, 2 * num_drones, self.density)
        cells = layout.permute_cells(generator, num_envs)
        centres = layout.cell_centres()
        z = layout.heights(generator, (num_envs, 2, num_drones))
        starts = centres[cells[:, n_obs:n_obs + num_drones]]
        goals = centres[cells[:, n_obs + num_drones:n_obs + 2 * num_drones]]
        return World(
            obstacles=centres[cells[:, :n_obs]],
            obstacle_radius=self.obstacle_radius,
            starts=layout.with_heights(starts, z[:, 0]),
            goals=layout.with_heights(goals, z[:, 1]),
        ).to(device)
