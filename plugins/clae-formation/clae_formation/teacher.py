"""The formation behavior's teacher: the expert pilot's field nudged toward the squares.

Distance-based formation control. Robot ``i`` is pushed along the direction to each
teammate ``j`` by ``K (d_ij - d*_j)``, with ``d*`` = ``(s, s, s sqrt 2)`` for its
teammates nearest first (two sides, one diagonal), and toward its teammates' mean xy
velocity by ``K_v``. The nudge is at most ``max_speed`` fast. It fades (to nothing, with
``fade = 1``) near a cylinder, over the expert's obstacle influence zone where a group must
bend around it, and within ``GOAL_FADE`` of the goal, where the goals themselves form the
square. It goes through the expert's field
(:meth:`~clae_sdk.policies.expert.ExpertPilot.desired_velocity`), so the field's turns
around cylinders, speed cap and barriers still hold.
"""

from __future__ import annotations

import math
from typing import Any

import torch

from clae_formation.geometry import teammate_values, teammates
from clae_sdk.policies.expert import ExpertPilot

GOAL_FADE = 1.0  # m from the goal where the nudge has faded to nothing


def formation_nudge(state: Any, obs: torch.Tensor, groups: torch.Tensor, side: float,
                    gain: float, velocity_gain: float, pilot: ExpertPilot,
                    max_speed: float = math.inf, fade: float = 1.0) -> torch.Tensor:
    """[E, N, 3] the xy velocity nudge of every robot (module doc), zero in z; ``fade``: how
    far it fades near a cylinder and the goal (1: to nothing, 0: not at all)."""
    pos, vel = state.pos, state.vel
    index, dist = teammates(pos, groups)  # [E, N, 3], nearest first
    wanted = pos.new_tensor([side, side, side * math.sqrt(2.0)])
    toward = teammate_values(pos[..., :2], index) - pos[..., None, :2]
    toward = toward / dist.clamp_min(1e-3).unsqueeze(-1)
    shape = ((dist - wanted).unsqueeze(-1) * toward).sum(2)
    match = teammate_values(vel[..., :2], index).mean(2) - vel[..., :2]
    nudge = gain * shape + velocity_gain * match
    nudge = nudge * (max_speed / nudge.norm(dim=-1, keepdim=True).clamp_min(1e-9)).clamp(max=1)
    near_goal = 1 - ((state.goals - pos).norm(dim=-1, keepdim=True) / GOAL_FADE).clamp(0, 1)
    nudge = nudge * (1 - fade * pilot.obstacle_weight(obs)) * (1 - fade * near_goal)
    return torch.cat([nudge, torch.zeros_like(nudge[..., :1])], -1)
