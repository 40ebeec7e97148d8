"""The 1 m obstacle grid over the central 8 x 8 m and helpers to place things in it.

Cells are numbered ``ix * 8 + iy`` with centres at ``-3.5 + ix`` (x) and ``-3.5 + iy`` (y).
Scenario plugins draw one random permutation of the 64 cells per env: the first cells get
obstacles, the following ones (all free) starts and goals, so every placement is distinct.
"""

from __future__ import annotations

import torch

from clae_sdk.sim.scenario import ScenarioError

GRID_SIZE = 8
CELL_SIZE = 1.0
NUM_CELLS = GRID_SIZE * GRID_SIZE
OBSTACLE_SIZE = 0.6  # diameter, m
HEIGHT_RANGE = (1.0, 3.0)


def cell_centres(device: torch.device | str = "cpu") -> torch.Tensor:
    """[64, 2] xy centres of the grid cells."""
    axis = (torch.arange(GRID_SIZE, dtype=torch.float32) - (GRID_SIZE - 1) / 2) * CELL_SIZE
    gx, gy = torch.meshgrid(axis, axis, indexing="ij")
    return torch.stack([gx.reshape(-1), gy.reshape(-1)], dim=-1).to(device)


def obstacle_count(density: float) -> int:
    """``int(64 * density)`` after checking that density lies in [0, 1]."""
    if not 0.0 <= density <= 1.0:
        raise ScenarioError(f"obstacle density {density!r} is outside the accepted range [0, 1]")
    return int(NUM_CELLS * density)


def check_room(num_obstacles: int, cells_needed: int, density: float) -> None:
    """Raise ``ScenarioError`` unless obstacles and ``cells_needed`` free cells fit the grid."""
    if num_obstacles + cells_needed > NUM_CELLS:
        most = (NUM_CELLS - cells_needed) / NUM_CELLS
        raise ScenarioError(
            f"obstacle density {density!r} leaves {NUM_CELLS - num_obstacles} free cells, but "
            f"{cells_needed} are needed for starts and goals; accepted range [0, {most:.4g}] "
            f"for this many drones")


def permute_cells(generator: torch.Generator, num_envs: int) -> torch.Tensor:
    """[E, 64] an independent random permutation of the cell indices for each env."""
    return torch.rand(num_envs, NUM_CELLS, generator=generator).argsort(dim=-1)


def heights(generator: torch.Generator, shape: tuple[int, ...]) -> torch.Tensor:
    """Uniform start/goal heights in [1, 3] m."""
    low, high = HEIGHT_RANGE
    return low + (high - low) * torch.rand(shape, generator=generator)


def with_heights(xy: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    """[..., 3] points from [..., 2] xy and [...] z."""
    return torch.cat([xy, z.unsqueeze(-1)], dim=-1)
