"""Clearances: how far each drone is from a contact, as a smooth penalty.

The gap to a teammate is the 3-D centre distance less ``2 arm`` (the drone-drone contact
distance), the gap to an obstacle the xy distance to its axis less ``arm + radius``
(see :mod:`clae_sdk.sim.collisions`). The collisions themselves are counts and carry no
gradient; this penalty grows smoothly as a gap closes, so a gradient through the simulator
can see a crash coming: ``sum over teammates and obstacles of ((margin - gap)+ / margin)^2``,
0 with every gap at least ``margin``, 1 for each contact that has just begun. With a
``lookahead`` of ``tau`` seconds the gaps are those of the drones moved on by ``tau vel``
(obstacles stand still): a drone closing in at speed is penalised before it is near, one
flying alongside a teammate is not, and the gradient reaches the velocities directly.
"""

from __future__ import annotations

import torch

from clae_sdk.sim.geometry import relative
from clae_sdk.sim.state import BatchState


def proximity_penalty(state: BatchState, arm: float, eye: torch.Tensor, margin: float,
                      lookahead: float = 0.0) -> torch.Tensor:
    """``[N, E]`` penalty of the batch-last ``state`` (module doc); ``eye`` ``[N, N, 1]``
    marks each drone itself, ``margin > 0`` in metres, ``lookahead >= 0`` in seconds."""
    if margin <= 0:
        raise ValueError(f"margin must be > 0 m, got {margin}")
    if lookahead < 0:
        raise ValueError(f"lookahead must be >= 0 s, got {lookahead}")
    pos = state.pos + lookahead * state.vel if lookahead else state.pos
    rel = relative(pos, state.obstacles)
    drone_gap = torch.where(eye, torch.inf, rel.dist - 2.0 * arm)
    obstacle_gap = rel.dist_xy - (arm + state.obstacle_radius)

    def closeness(gap: torch.Tensor) -> torch.Tensor:
        return ((margin - gap).clamp_min(0.0) / margin).square().sum(1)

    return closeness(drone_gap) + closeness(obstacle_gap)
