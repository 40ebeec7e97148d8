"""Obstacle signed distance sampled on the 3 x 3 grid around each drone (9 observations)."""

from __future__ import annotations

import torch

# No obstacle at all reads as this distance (the observation's declared bound).
EMPTY_DISTANCE = 10.0


def grid_offsets(step: float, device: torch.device | str = "cpu") -> torch.Tensor:
    """[3, 1, 1, 1] offsets ``(-step, 0, step)``; the 9 points are x outer, y inner."""
    return torch.tensor([-step, 0.0, step], device=device).view(3, 1, 1, 1)


def sdf_grid(dx: torch.Tensor, dy: torch.Tensor, offsets: torch.Tensor,
             radius: float) -> torch.Tensor:
    """[9, N, E]: min over obstacles of ``|p + o - c| - r`` from [N, O, E] parts of ``p - c``."""
    num_drones, num_obstacles, num_envs = dx.shape
    if num_obstacles == 0:
        return dx.new_full((9, num_drones, num_envs), EMPTY_DISTANCE)
    gx = dx.unsqueeze(0) + offsets  # [3, N, O, E]
    gy = dy.unsqueeze(0) + offsets
    gx2, gy2 = gx * gx, gy * gy
    # one x offset at a time keeps the temporaries small: [3 (y), N, O, E] each
    rows = [(gx2[ix] + gy2).amin(dim=2) for ix in range(3)]
    return torch.cat(rows).sqrt() - radius
