"""Reward terms of the stealth behavior: time in camera zones, and a soft outer margin."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from clae_sdk.interfaces import RewardTerm
from clae_sdk.sim.cameras import exposure, zone_distance


@dataclass
class ZonePenalty(RewardTerm):
    """``-sum_c 1[robot exposed to camera c]`` per robot; ``state`` must carry ``cameras``."""

    name: str = "camera_zone"

    def compute(self, state: Any, context: Any) -> torch.Tensor:
        return -exposure(state.pos, state.cameras, state.camera_radius).float().sum(-1)


def margin_penalty(distance: torch.Tensor, margin: float, exponent: float) -> torch.Tensor:
    """``clamp(1 - d / delta, 0, 1) ** kappa`` of signed zone distances ``d``: 1 inside a
    zone, falling to 0 at ``delta`` outside it."""
    return (1.0 - distance / margin).clamp(0.0, 1.0) ** exponent


@dataclass
class MarginPenalty(RewardTerm):
    """``-sum_c clamp(1 - d_c / delta, 0, 1) ** kappa`` per robot, ``d_c`` the signed
    distance to camera c's zone: keeps robots a margin ``delta`` (m) away from the zones."""

    name: str = "camera_margin"
    margin: float = 0.5
    exponent: float = 2.0

    def compute(self, state: Any, context: Any) -> torch.Tensor:
        d = zone_distance(state.pos[..., :2], state.cameras, state.camera_radius)
        return -margin_penalty(d, self.margin, self.exponent).sum(-1)
