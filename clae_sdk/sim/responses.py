"""What a collision does to a drone (QuadSwarm's responses, vectorized over all contacts).

Random parts read ``Draws``; with noise off they take their central values (decay 0.5, kick
magnitude at mid-range, no velocity noise, kick about the horizontal axis perpendicular to
the contact normal), which makes the responses deterministic. Angular kicks are computed in
the world frame and added to the body rates through ``R^T``. A drone with several new
contacts in one step gets the summed pairwise exchange and one decay factor.
Layout: vectors [3, N, E], pairs [., N, N, E], obstacles [., N, O, E].
"""

from __future__ import annotations

import math

import torch

from clae_sdk.sim.geometry import body_frame, horizontal_axis
from clae_sdk.sim.noise import U_KICK, U_SCALE, U_WALL_X, U_WALL_Y, U_WALL_Z, U_YAW, Draws
from clae_sdk.sim.rotation import yaw_matrix, yaw_of
from clae_sdk.sim.vec import dot, norm, unit

SPEED_DECAY = (0.2, 0.8)
SHARED_NOISE = 0.8
OWN_NOISE = 0.15
DRONE_KICK = (10 * math.pi, 20 * math.pi)
OBSTACLE_KICK = (0.5 * math.pi, math.pi)
WALL_KICK = (10 * math.pi, 20 * math.pi)
WALL_SPEED = (0.1, 6.0)
WALL_DOWN = (0.5, 1.0)  # the new direction's z component is -U(0.5, 1) before normalizing


def between(u: torch.Tensor, bounds: tuple[float, float]) -> torch.Tensor:
    """Map U(0, 1) samples to U(low, high)."""
    low, high = bounds
    return low + (high - low) * u


def _decay_and_cap(v: torch.Tensor, u: torch.Tensor, cap: torch.Tensor) -> torch.Tensor:
    v = v * between(u, SPEED_DECAY)
    return v * (cap / norm(v).clamp_min(1e-9)).clamp_max(1.0)


def drone_drone(vel: torch.Tensor, omega: torch.Tensor, rot: torch.Tensor, dp: torch.Tensor,
                dist: torch.Tensor, new: torch.Tensor, draws: Draws) -> tuple[torch.Tensor, ...]:
    """Exchange the normal velocity components, add noise, decay, cap; kick the rates."""
    m = new.to(vel.dtype)  # [N, N, E], symmetric
    n = -dp / dist.clamp_min(1e-9)  # unit vector from j to i
    dv = vel.unsqueeze(1) - vel.unsqueeze(2)  # v_j - v_i
    exchange = (m * dot(dv, n) * n).sum(2)
    count = m.sum(1)
    # pairwise noise c_ij = 0.8 (g_i - g_j) / sqrt 2: N(0, 0.8^2) and antisymmetric
    shared = SHARED_NOISE / math.sqrt(2) * (count * draws.shared
                                            - (m * draws.shared.unsqueeze(1)).sum(2))
    speed = norm(vel)
    cap = torch.maximum(speed, (m * speed.unsqueeze(0)).amax(1))
    v_new = _decay_and_cap(vel + exchange + shared + OWN_NOISE * draws.own,
                           draws.uniform[U_SCALE], cap)
    vel = torch.where(count > 0, v_new, vel)
    u = draws.uniform[U_KICK]
    magnitude = between(torch.frac(u.unsqueeze(0) + u.unsqueeze(1) + 0.5), DRONE_KICK)
    axis = unit(draws.axis.unsqueeze(2) - draws.axis.unsqueeze(1) + horizontal_axis(n))
    kick = (m * magnitude * axis).sum(2)
    return vel, omega + body_frame(rot, kick)


def obstacle(vel: torch.Tensor, omega: torch.Tensor, rot: torch.Tensor, dx: torch.Tensor,
             dy: torch.Tensor, dist_xy: torch.Tensor, new: torch.Tensor,
             draws: Draws) -> tuple[torch.Tensor, ...]:
    """Send the drone's speed out along the xy contact normal (plus noise), decayed and capped."""
    w = new.to(vel.dtype) / dist_xy.clamp_min(1e-9)
    n = unit(torch.stack([(w * dx).sum(1), (w * dy).sum(1), torch.zeros_like(dx[:, 0])]))
    hit = new.any(1)
    speed = norm(vel)
    v_new = speed * n + SHARED_NOISE * draws.shared + OWN_NOISE * draws.own
    v_new = _decay_and_cap(v_new, draws.uniform[U_SCALE], speed)
    kick = between(draws.uniform[U_KICK], OBSTACLE_KICK) * unit(horizontal_axis(n) + draws.axis)
    return torch.where(hit, v_new, vel), omega + body_frame(rot, kick * hit)


def wall(pos: torch.Tensor, vel: torch.Tensor, omega: torch.Tensor, rot: torch.Tensor,
         new: torch.Tensor, low: torch.Tensor, high: torch.Tensor,
         draws: Draws) -> tuple[torch.Tensor, ...]:
    """New speed ``clip(U(0.2, 0.8)|v|, 0.1, 6)`` away from the wall and downward; rate kick."""
    at_low, at_high = (pos <= low).to(vel.dtype), (pos >= high).to(vel.dtype)
    normal = torch.stack([at_low[0] - at_high[0], at_low[1] - at_high[1], -at_high[2]])
    u = draws.uniform
    n_xy = unit(normal[:2])
    d_xy = n_xy + 2.0 * u[U_WALL_X:U_WALL_Y + 1] - 1.0
    d_xy = d_xy - 2.0 * dot(d_xy, n_xy).clamp_max(0.0) * n_xy  # reflect into the room
    direction = unit(torch.cat([d_xy, -between(u[U_WALL_Z:U_WALL_Z + 1], WALL_DOWN)]))
    speed = (between(u[U_SCALE], SPEED_DECAY) * norm(vel)).clamp(*WALL_SPEED)
    kick = between(u[U_KICK], WALL_KICK) * unit(horizontal_axis(normal) + draws.axis)
    return torch.where(new, speed * direction, vel), omega + body_frame(rot, kick * new)


def floor(vel: torch.Tensor, omega: torch.Tensor, rot: torch.Tensor, motor: torch.Tensor,
          new: torch.Tensor, draws: Draws) -> tuple[torch.Tensor, ...]:
    """Landing: zero v and w, keep only the heading (random if upside down), reset motors."""
    yaw = torch.where(rot[2, 2] < 0, between(draws.uniform[U_YAW], (-math.pi, math.pi)),
                      yaw_of(rot))
    return (torch.where(new, 0.0, vel), torch.where(new, 0.0, omega),
            torch.where(new, yaw_matrix(yaw), rot), torch.where(new, 0.0, motor))
