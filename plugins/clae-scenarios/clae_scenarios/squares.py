"""Formation scenarios: groups of four drones with 0.5 m square start and/or goal layouts."""

from __future__ import annotations

import torch

from clae_scenarios.grid import GridScenario
from clae_sdk.sim import layout
from clae_sdk.sim.scenario import ScenarioError
from clae_sdk.sim.world import World

GROUP_SIZE = 4
SQUARE_SIDE = 0.5
# Corners of a square around its centre, in order around the square.
_CORNERS = torch.tensor([[1.0, 1.0], [1.0, -1.0], [-1.0, -1.0], [-1.0, 1.0]]) * SQUARE_SIDE / 2


def squares(centres: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    """[E, 4 G, 3] corner points of G squares with [E, G, 2] centres at [E, G] heights."""
    xy = centres.unsqueeze(2) + _CORNERS  # [E, G, 4, 2]
    zz = z.unsqueeze(2).expand(-1, -1, GROUP_SIZE)
    return layout.with_heights(xy, zz).flatten(1, 2)


def num_groups(num_drones: int) -> int:
    if num_drones <= 0 or num_drones % GROUP_SIZE:
        raise ScenarioError(f"square scenarios need a positive multiple of {GROUP_SIZE} drones, "
                            f"got {num_drones}")
    return num_drones // GROUP_SIZE


class _SquareGoals(GridScenario):
    """Shared part: obstacle layout, square goal layouts, and the formation groups."""

    square_starts: bool

    def sample(self, generator: torch.Generator, num_envs: int, num_drones: int,
               device: torch.device | str = "cpu") -> World:
        groups = num_groups(num_drones)
        n_obs = self.num_obstacles
        n_start = groups if self.square_starts else num_drones
        layout.check_room(n_obs, n_start + groups, self.density)
        cells = layout.permute_cells(generator, num_envs)
        centres = layout.cell_centres()
        start_xy = centres[cells[:, n_obs:n_obs + n_start]]
        goal_xy = centres[cells[:, n_obs + n_start:n_obs + n_start + groups]]
        start_z = layout.heights(generator, (num_envs, n_start))
        goal_z = layout.heights(generator, (num_envs, groups))
        if self.square_starts:
            starts = squares(start_xy, start_z)
        else:
            starts = layout.with_heights(start_xy, start_z)
        return World(
            obstacles=centres[cells[:, :n_obs]],
            obstacle_radius=self.obstacle_radius,
            starts=starts,
            goals=squares(goal_xy, goal_z),
            groups=torch.arange(num_drones) // GROUP_SIZE,
        ).to(device)


class SquareToSquare(_SquareGoals):
    """Each 4-drone group starts in a 0.5 m square around a free cell centre, ends in another."""

    name = "square_to_square"
    square_starts = True


class RandomToSquare(_SquareGoals):
    """Drones start in random free cells; each 4-drone group's goal is a 0.5 m square."""

    name = "random_to_square"
    square_starts = False
