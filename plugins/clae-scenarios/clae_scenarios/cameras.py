"""Three surveillance cameras over an ``o_random`` room, starts and goals out of sight.

The cameras (radius 2.5 m) sit on a 3 m ring around the room centre, facing it, so their
zones (disc and facing half-plane, :mod:`clae_sdk.sim.cameras`) cover large parts of the
free space between them. Every start and goal is the centre of a grid cell at least
``HIDDEN_MARGIN`` outside every zone, so a robot is seen only on its way: what it is seen
for depends on how it flies. Obstacles fill random other cells.
"""

from __future__ import annotations

import math

import torch

from clae_scenarios.grid import GridScenario
from clae_sdk.sim import layout
from clae_sdk.sim.cameras import zone_distance
from clae_sdk.sim.scenario import ScenarioError
from clae_sdk.sim.world import World

CAMERA_RADIUS = 2.5
CAMERA_RING = 3.0  # cameras sit on this circle around the room centre, facing the centre
HIDDEN_MARGIN = 0.3  # m between a start / goal cell centre and the nearest zone


def camera_layout() -> torch.Tensor:
    """[3, 4] rows ``(x, y, facing_x, facing_y)``: at 90, 210 and 330 degrees, facing inward."""
    rows = []
    for degrees in (90.0, 210.0, 330.0):
        a = math.radians(degrees)
        x, y = CAMERA_RING * math.cos(a), CAMERA_RING * math.sin(a)
        rows.append([x, y, -math.cos(a), -math.sin(a)])
    return torch.tensor(rows)


def hidden_cells() -> torch.Tensor:
    """[64] bool: grid cells whose centre is ``HIDDEN_MARGIN`` outside every zone."""
    d = zone_distance(layout.cell_centres()[None], camera_layout()[None], CAMERA_RADIUS)
    return d.amin(-1)[0] > HIDDEN_MARGIN


class Cameras(GridScenario):
    """Three cameras of 2.5 m radius on a 3 m ring; starts and goals in hidden free cells."""

    name = "cameras"

    def sample(self, generator: torch.Generator, num_envs: int, num_drones: int,
               device: torch.device | str = "cpu") -> World:
        n_obs, n_ends = self.num_obstacles, 2 * num_drones
        layout.check_room(n_obs, n_ends, self.density)
        hidden = hidden_cells()
        if n_ends > int(hidden.sum()):
            raise ScenarioError(f"the cameras scenario has {int(hidden.sum())} cells out of "
                                f"sight, {num_drones} drones need {n_ends} for starts and goals")
        cells = layout.permute_cells(generator, num_envs)
        # hidden cells first, each part in the permutation's (random) order
        order = torch.argsort((~hidden[cells]).to(torch.int8), dim=1, stable=True)
        ends = cells.gather(1, order[:, :n_ends])
        rest = cells.gather(1, order[:, n_ends:])
        shuffle = torch.rand(rest.shape, generator=generator).argsort(dim=1)
        centres = layout.cell_centres()
        z = layout.heights(generator, (num_envs, 2, num_drones))
        return World(
            obstacles=centres[rest.gather(1, shuffle[:, :n_obs])],
            obstacle_radius=self.obstacle_radius,
            starts=layout.with_heights(centres[ends[:, :num_drones]], z[:, 0]),
            goals=layout.with_heights(centres[ends[:, num_drones:]], z[:, 1]),
            cameras=camera_layout().expand(num_envs, -1, -1).clone(),
            camera_radius=CAMERA_RADIUS,
        ).to(device)
