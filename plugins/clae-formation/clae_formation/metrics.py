"""The formation behavior's evaluation metrics, from an episode record."""

from __future__ import annotations

from collections.abc import Mapping

import torch


def formation_errors(record: Mapping[str, torch.Tensor]) -> dict[str, float]:
    """Means over every recorded step and robot (m): ``formation_error`` is the group
    square error ``E_G`` (every group counts once per step: groups are equal-sized),
    ``neighbor_error``, ``radial_error`` and ``shape_error`` the others."""
    out = {"formation_error": float(torch.as_tensor(record["group_error"]).double().mean())}
    for name in ("neighbor_error", "radial_error", "shape_error"):
        out[name] = float(torch.as_tensor(record[name]).double().mean())
    return out
