"""The part every shipped scenario shares: cylinders in the cells of the 1 m grid."""

from __future__ import annotations

from clae_sdk.sim import layout
from clae_sdk.sim.scenario import Scenario


class GridScenario(Scenario):
    """``int(64 * density)`` cylinders of diameter ``obstacle_size`` in distinct grid cells."""

    def __init__(self, density: float = 0.2, obstacle_size: float = layout.OBSTACLE_SIZE):
        self.num_obstacles = layout.obstacle_count(density)
        self.density = density
        self.obstacle_radius = obstacle_size / 2
