"""An altitude band: a probe metric and a reward term written against the public API."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch

from clae_sdk.interfaces import ProbeMetric, RewardTerm


class Altitude(ProbeMetric):
    """The robot's height, the ``z`` of the ``position`` column."""

    name = "altitude"
    columns = ("position",)

    def compute(self, record: Mapping[str, torch.Tensor]) -> torch.Tensor:
        return record["position"][..., 2]


@dataclass
class OutsideBand(RewardTerm):
    """Metres outside ``[low, high]`` (0 inside the band); use with a negative weight."""

    low: float = 1.0
    high: float = 2.0
    name: str = "outside_altitude_band"

    def compute(self, state: Any, context: Any) -> torch.Tensor:
        z = state.position[..., 2]
        return torch.relu(self.low - z) + torch.relu(z - self.high)
