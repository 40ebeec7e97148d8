"""The stealth behavior's camera observation: zone distances on the 3 x 3 grid."""

from __future__ import annotations

import torch

from clae_sdk.sim.cameras import zone_distance

GRID_STEP = 0.1  # m, the offsets {-0.1, 0, 0.1} of the 3 x 3 grid, as for the obstacle SDF


def zone_grid(pos: torch.Tensor, cameras: torch.Tensor, radius: float,
              step: float = GRID_STEP) -> torch.Tensor:
    """[E, N, 9] distance to the nearest surveillance boundary on the 3 x 3 grid
    ``p_xy + (dx, dy)``, ``dx, dy`` in ``(-step, 0, step)``, x outer, y inner."""
    offsets = torch.tensor([-step, 0.0, step], dtype=pos.dtype, device=pos.device)
    grid = torch.stack(torch.meshgrid(offsets, offsets, indexing="ij"), -1).view(9, 2)
    points = pos[..., None, :2] + grid  # [E, N, 9, 2]
    return zone_distance(points, cameras, radius).amin(-1)
