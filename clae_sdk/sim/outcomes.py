"""Episode outcomes: goal distance, collision-free, success (the paper's SR definition)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from clae_sdk.sim.state import SimState


@dataclass(frozen=True)
class Outcomes:
    """Per-env and per-drone results at the current step (call it at episode end).

    ``success`` [E, N]: within ``radius`` of the goal and the env collision-free (no
    drone-drone or drone-obstacle collision by any of its drones this episode; wall, ceiling
    and floor contacts do not count). ``success_rate`` [E] is its mean over drones.
    """

    goal_distance: torch.Tensor
    collision_free: torch.Tensor
    success: torch.Tensor
    success_rate: torch.Tensor
    drone_collisions: torch.Tensor
    obstacle_collisions: torch.Tensor
    wall_contacts: torch.Tensor
    floor_contacts: torch.Tensor


def outcomes(state: SimState, radius: float = 0.8) -> Outcomes:
    """Outcomes of the episodes in ``state`` with success radius ``radius`` (m)."""
    distance = state.goal_distance
    free = state.collision_free
    success = (distance <= radius) & free.unsqueeze(-1)
    return Outcomes(distance, free, success, success.float().mean(-1),
                    state.ep_drone_collisions, state.ep_obstacle_collisions,
                    state.ep_wall_contacts, state.ep_floor_contacts)
