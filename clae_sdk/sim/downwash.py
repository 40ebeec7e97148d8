"""Downwash: a drone flying inside the cylinder below another one is pushed along its -z axis.

The cylinder has radius 0.1 m and extends 0.7 m below the upper drone along the upper drone's
body z axis. Per control step the lower drone gets ``dv = a(d) (-z_up) dt`` with
``a(d) = max(1e-6, (6/17)(7 - 10 d) + U(-0.1, 0.1))`` and ``dw = b(d) axis dt`` with
``b(d) = max(1e-6, 0.3 (d - 1)^2 + U(-0.01, 0.01))`` about a random axis (none with noise
off), ``d`` being the 3-D distance. From QuadSwarm (after Neural-Swarm's measurements).
"""

from __future__ import annotations

import torch

from clae_sdk.sim.noise import U_DOWNWASH, U_DOWNWASH_OMEGA, Draws
from clae_sdk.sim.vec import dot, unit

RADIUS = 0.1
DEPTH = 0.7
ACC_NOISE = 0.1
OMEGA_NOISE = 0.01


def downwash_mask(rot: torch.Tensor, dp: torch.Tensor, dist: torch.Tensor) -> torch.Tensor:
    """[N (upper i), N (lower j), E] bool: drone j is inside drone i's downwash cylinder."""
    z_up = rot[:, 2]  # [3, N, E] body z of every drone
    along = dot(dp, z_up.unsqueeze(2))  # [i, j, E]: offset of j along z_i
    radial2 = (dist * dist - along * along).clamp_min(0.0)
    return (along < 0) & (along > -DEPTH) & (radial2 < RADIUS * RADIUS)


def downwash(vel: torch.Tensor, omega: torch.Tensor, rot: torch.Tensor, dist: torch.Tensor,
             inside: torch.Tensor, draws: Draws, dt: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Velocities and body rates after one control step of downwash."""
    m = inside.to(vel.dtype)
    z_up = rot[:, 2]
    u = draws.uniform
    acc_noise = ACC_NOISE * (2 * u[U_DOWNWASH] - 1)  # per lower drone j
    acc = ((6 / 17) * (7 - 10 * dist) + acc_noise.unsqueeze(0)).clamp_min(1e-6)
    dv = -(m * acc * z_up.unsqueeze(2)).sum(1)  # [:, j] = -sum_i m_ij a_ij z_i
    rate_noise = OMEGA_NOISE * (2 * u[U_DOWNWASH_OMEGA] - 1)
    rate = (0.3 * (dist - 1) ** 2 + rate_noise.unsqueeze(0)).clamp_min(1e-6)
    spin = (m * rate).sum(0) * unit(draws.axis)
    return vel + dt * dv, omega + dt * spin
