"""The velocity-tracking reward term ``-|v - v*|_1``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from clae_sdk.interfaces import RewardTerm


@dataclass
class VelocityTracking(RewardTerm):
    """``-|v - v*|_1`` per robot (m/s); ``context`` must offer ``reference_velocity(state)``
    (a :class:`~clae_velocity.behavior.VelocityContext`). Use with weight ``w_track`` = 2."""

    name: str = "velocity_tracking"

    def compute(self, state: Any, context: Any) -> torch.Tensor:
        return -(state.vel - context.reference_velocity(state)).abs().sum(-1)
