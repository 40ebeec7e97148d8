"""The velocity behavior's evaluation metrics, from an episode record."""

from __future__ import annotations

from collections.abc import Mapping

import torch


def velocity_errors(record: Mapping[str, torch.Tensor]) -> dict[str, float]:
    """Mean velocity error (m/s) over every recorded step and robot: ``velocity_error``
    is the mean of ``|v - v*|_2``, ``velocity_error_{x,y,z}`` the mean per-axis ``|.|``."""
    v = torch.as_tensor(record["velocity"]).double()
    ref = torch.as_tensor(record["reference_velocity"]).double()
    err = (v - ref).reshape(-1, 3)
    out = {"velocity_error": float(err.norm(dim=-1).mean())}
    for k, axis in enumerate("xyz"):
        out[f"velocity_error_{axis}"] = float(err[:, k].abs().mean())
    return out
