"""Probe metrics of the formation behavior, read from its record columns."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import torch

from clae_sdk.interfaces import ProbeMetric


@dataclass
class SquareError(ProbeMetric):
    """Square-geometry quality: the group square error ``E_G`` of the robot's group (m)."""

    name: str = "square_error"
    columns: tuple[str, ...] = ("group_error",)

    def compute(self, record: Mapping[str, torch.Tensor]) -> torch.Tensor:
        return torch.as_tensor(record["group_error"]).float()


@dataclass
class TeammateSpacing(ProbeMetric):
    """Spacing: the mean xy distance to the robot's 2 nearest teammates (m)."""

    name: str = "teammate_spacing"
    columns: tuple[str, ...] = ("teammate_spacing",)

    def compute(self, record: Mapping[str, torch.Tensor]) -> torch.Tensor:
        return torch.as_tensor(record["teammate_spacing"]).float()
