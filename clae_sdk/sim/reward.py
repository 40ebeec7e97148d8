"""QuadSwarm's per-step navigation reward, the default reward of the standard API wrappers.

``r = -dt (|p - g| + 0.05 |a| + 1[floor] + (1 if on floor else -R_22) + 0.1 |w|)``
``- 5 (new drone collision) - 5 (new obstacle collision) - proximity``, with ``dt = 0.005``,
``a`` the unclipped action, and for each other drone closer than 4 arm = 0.184 m a proximity
penalty ``control_dt (4 - 4 d / 0.184)``. The collision terms are not annealed here.
"""

from __future__ import annotations

import torch

from clae_sdk.sim.state import SimState

DT = 0.005
EFFORT = 0.05
OMEGA = 0.1
COLLISION = 5.0
PROXIMITY_MAX = 4.0


def quadswarm_reward(state: SimState, actions: torch.Tensor, arm: float) -> torch.Tensor:
    """[E, N] reward after a step taken with [E, N, 4] ``actions``."""
    floor = state.on_floor.to(state.pos.dtype)
    upright = torch.where(state.on_floor, 1.0, -state.rot[..., 2, 2])
    shaping = (state.goal_distance + EFFORT * torch.nan_to_num(actions).norm(dim=-1) + floor
               + upright + OMEGA * state.omega.norm(dim=-1))
    collisions = state.new_drone_collision.to(floor.dtype) \
        + state.new_obstacle_collision.to(floor.dtype)
    falloff = 4.0 * arm
    dist = (state.pos.unsqueeze(1) - state.pos.unsqueeze(2)).norm(dim=-1)  # [E, N, N]
    others = ~torch.eye(dist.shape[-1], dtype=torch.bool, device=dist.device)
    near = torch.where((dist <= falloff) & others, PROXIMITY_MAX * (1.0 - dist / falloff), 0.0)
    return -DT * shaping - COLLISION * collisions - state.control_dt * near.sum(-1)
