"""Probe metrics of the velocity behavior, read from the ``velocity`` record column."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import torch

from clae_sdk.interfaces import ProbeMetric

AXES = "xyz"


class VelocityAxis(ProbeMetric):
    """One world-frame velocity component (m/s): ``velocity_x``, ``velocity_y``, ``velocity_z``."""

    columns = ("velocity",)

    def __init__(self, axis: int):
        self.axis = axis
        self.name = f"velocity_{AXES[axis]}"

    def compute(self, record: Mapping[str, torch.Tensor]) -> torch.Tensor:
        return torch.as_tensor(record["velocity"])[..., self.axis].float()


@dataclass
class Speed(ProbeMetric):
    """The speed ``|v|`` (m/s)."""

    name: str = "speed"
    columns: tuple[str, ...] = ("velocity",)

    def compute(self, record: Mapping[str, torch.Tensor]) -> torch.Tensor:
        return torch.as_tensor(record["velocity"]).float().norm(dim=-1)


def probe_metrics() -> list[ProbeMetric]:
    """The four probe metrics the plugin registers."""
    return [VelocityAxis(axis) for axis in range(3)] + [Speed()]
