"""The 40-value observation of each drone: self 19 | 2 neighbours 12 | obstacle SDF 9.

| index | content |
| --- | --- |
| 0-2 | p - g (world, sensor noise on p) |
| 3-5 | v (world, sensor noise) |
| 6-14 | R row-major, body-to-world |
| 15-17 | omega (body, gyro noise) |
| 18 | z (noisy p_z) |
| 19-30 | per neighbour [p_j - p_i, v_j - v_i] (true states, clipped +-10 / +-6) |
| 31-39 | SDF at offsets {-0.1, 0, 0.1} m, x outer, y inner |
"""

from __future__ import annotations

import torch

from clae_sdk.sim.geometry import Relative, pairwise
from clae_sdk.sim.neighbors import neighbor_block
from clae_sdk.sim.sdf import sdf_grid

SELF_DIM = 19
NEIGHBOR_FEATURES = 6  # per neighbour: relative position and relative velocity
SDF_DIM = 9
SDF_CENTER = SELF_DIM + 2 * NEIGHBOR_FEATURES + SDF_DIM // 2  # 35: the SDF at the robot


def obs_dim(num_neighbors: int) -> int:
    """Observation length: 40 for QuadSwarm's 2 neighbours."""
    return SELF_DIM + NEIGHBOR_FEATURES * num_neighbors + SDF_DIM


def self_block(pos: torch.Tensor, vel: torch.Tensor, rot: torch.Tensor, omega: torch.Tensor,
               goals: torch.Tensor, sensor: torch.Tensor | None,
               sensor_std: torch.Tensor) -> torch.Tensor:
    """[19, N, E]; ``sensor`` holds N(0, 1) draws for (pos, vel, gyro) or is None (no noise)."""
    if sensor is not None:
        noise = sensor * sensor_std
        pos, vel, omega = pos + noise[0:3], vel + noise[3:6], omega + noise[6:9]
    return torch.cat([pos - goals, vel, rot.flatten(0, 1), omega, pos[2:3]])


def observe(pos: torch.Tensor, vel: torch.Tensor, rot: torch.Tensor, omega: torch.Tensor,
            goals: torch.Tensor, radius: float, rel: Relative, eye: torch.Tensor,
            offsets: torch.Tensor, num_neighbors: int, sensor: torch.Tensor | None,
            sensor_std: torch.Tensor) -> torch.Tensor:
    """[E, N, 19 + 6 K + 9] observations (contiguous) from batch-last state and geometry."""
    obs = torch.cat([
        self_block(pos, vel, rot, omega, goals, sensor, sensor_std),
        neighbor_block(rel.dp, rel.dist, pairwise(vel), eye, num_neighbors),
        sdf_grid(rel.dx, rel.dy, offsets, radius),
    ])
    return envs_first(obs)


def envs_first(x: torch.Tensor) -> torch.Tensor:
    """Contiguous [E, N, k] copy of a batch-last [k, N, E] tensor.

    Two plain transposes, which CPU kernels do faster than one 3-D permute.
    """
    k, num_drones, num_envs = x.shape
    flat = x.transpose(1, 2).contiguous().view(k, num_envs * num_drones)
    return flat.T.contiguous().view(num_envs, num_drones, k)
