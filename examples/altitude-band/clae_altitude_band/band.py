"""An altitude band: a probe metric and a reward term written against the public API."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch

from clae_sdk.interfaces import ProbeMetric, RewardTerm


def outside_band(z: torch.Tensor, low: float, high: float) -> torch.Tensor:
    """Metres of every height in ``z`` outside ``[low, high]`` (0 inside the band)."""
    return torch.relu(low - z) + torch.relu(z - high)


class Altitude(ProbeMetric):
    """The robot's height, the ``z`` of the ``position`` column."""

    name = "altitude"
    columns = ("position",)

    def compute(self, record: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """[rows] heights of the [rows, 3] ``position`` column."""
        return record["position"][..., 2]


@dataclass
class OutsideBand(RewardTerm):
    """Metres outside ``[low, high]`` (0 inside the band); use with a negative weight."""

    low: float = 1.0
    high: float = 2.0
    name: str = "outside_altitude_band"

    def compute(self, state: Any, context: Any) -> torch.Tensor:
        """[E, N] metres outside the band of the simulator state's ``pos`` [E, N, 3]."""
        return outside_band(state.pos[..., 2], self.low, self.high)
