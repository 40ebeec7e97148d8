"""Per-robot motion and safety quantities the stealth probe metrics read.

All [E, N], SI units: ``lateral_speed`` (horizontal speed across the straight line to the
goal), ``goal_speed`` (speed towards the goal), ``clearance`` (xy distance to the nearest
obstacle surface), ``collision_risk`` (``clamp(1 - d / RISK_RANGE, 0, 1)`` of the
nearest obstacle surface or other robot) and ``turn_rate`` (how fast the horizontal
velocity's heading turns, from two consecutive steps).
"""

from __future__ import annotations

import math
from typing import Any

import torch

RISK_RANGE = 0.5  # m: collision risk is 0 beyond this distance, 1 at contact
MIN_TURN_SPEED = 0.05  # m/s: slower than this, a heading is not defined (turn rate 0)
COLLISION_DISTANCE = 0.092  # m between two robot centres (the simulator's contact)


def goal_direction(state: Any) -> torch.Tensor:
    """[E, N, 2] unit horizontal direction to the goal (0 on the goal)."""
    d = (state.goals - state.pos)[..., :2]
    return d / d.norm(dim=-1, keepdim=True).clamp_min(1e-6)


def goal_speed(state: Any) -> torch.Tensor:
    """[E, N] horizontal speed towards the goal (m/s)."""
    return (state.vel[..., :2] * goal_direction(state)).sum(-1)


def lateral_speed(state: Any) -> torch.Tensor:
    """[E, N] horizontal speed across the direction to the goal (m/s)."""
    u = goal_direction(state)
    v = state.vel[..., :2]
    return (v - (v * u).sum(-1, keepdim=True) * u).norm(dim=-1)


def clearance(state: Any) -> torch.Tensor:
    """[E, N] xy distance to the nearest obstacle surface (m; inf without obstacles)."""
    obstacles = state.obstacles
    if obstacles.shape[1] == 0:
        return state.pos.new_full(state.pos.shape[:2], math.inf)
    d = (state.pos[..., None, :2] - obstacles[:, None]).norm(dim=-1)
    return d.amin(-1) - state.obstacle_radius


def collision_risk(state: Any) -> torch.Tensor:
    """[E, N] ``clamp(1 - d / RISK_RANGE, 0, 1)``, ``d`` the nearest obstacle surface or
    other robot (centre distance minus the contact distance)."""
    pos = state.pos
    apart = (pos.unsqueeze(2) - pos.unsqueeze(1)).norm(dim=-1)
    apart = apart.masked_fill(torch.eye(pos.shape[1], dtype=torch.bool, device=pos.device),
                              math.inf)
    nearest = torch.minimum(clearance(state), apart.amin(-1) - COLLISION_DISTANCE)
    return (1.0 - nearest / RISK_RANGE).clamp(0.0, 1.0)


def turn_rate(previous: torch.Tensor, current: torch.Tensor, dt: float) -> torch.Tensor:
    """[E, N] |heading change| / dt (rad/s) between horizontal velocities [E, N, 2]."""
    cross = previous[..., 0] * current[..., 1] - previous[..., 1] * current[..., 0]
    angle = torch.atan2(cross, (previous * current).sum(-1)).abs()
    moving = (previous.norm(dim=-1) > MIN_TURN_SPEED) & (current.norm(dim=-1) > MIN_TURN_SPEED)
    return torch.where(moving, angle / dt, torch.zeros_like(angle))
