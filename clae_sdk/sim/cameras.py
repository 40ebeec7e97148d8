"""Surveillance cameras of a world: what a camera sees, and the signed distance to its zone.

A camera row is ``(x, y, facing_x, facing_y)`` (a unit facing vector) with a
surveillance radius ``R``. Its zone is the disc of radius ``R`` about the camera
intersected with the half-plane in front of it, ``(q - c) . f > 0``. A robot is
**exposed** to a camera when its xy position lies in that zone.

The signed distance to a zone is ``max(|q - c| - R, -(q - c) . f)`` (negative inside,
positive outside): the exact distance inside the zone and wherever the nearest zone
point is on the arc or on the straight edge, a lower bound of it behind the camera
beyond the disc. The distance to the nearest surveillance boundary of several cameras is
the minimum over them (the union of their zones).
"""

from __future__ import annotations

import torch


def zone_distance(xy: torch.Tensor, cameras: torch.Tensor, radius: float) -> torch.Tensor:
    """[E, ..., C] signed distance (m) of points [E, ..., 2] to every camera's zone
    (cameras [E, C, 4]); negative inside the zone."""
    shape = (cameras.shape[0],) + (1,) * (xy.dim() - 2) + cameras.shape[1:]
    cam = cameras.view(shape)  # [E, 1.., C, 4]
    rel = xy.unsqueeze(-2) - cam[..., :2]  # [E, ..., C, 2]
    ahead = (rel * cam[..., 2:]).sum(-1)
    return torch.maximum(rel.norm(dim=-1) - radius, -ahead)


def exposure(pos: torch.Tensor, cameras: torch.Tensor, radius: float) -> torch.Tensor:
    """[E, N, C] bool: robot inside the camera's radius **and** in front of it."""
    rel = pos[..., None, :2] - cameras[:, None, :, :2]
    ahead = (rel * cameras[:, None, :, 2:]).sum(-1) > 0
    return ahead & (rel.norm(dim=-1) < radius)
