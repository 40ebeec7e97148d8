"""Relative geometry shared by collisions, downwash, neighbour selection and the SDF.

Batch-last layout: positions [3, N, E], pairs [3, N (i), N (j), E], obstacles [2, O, E].
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from clae_sdk.sim.vec import norm, sqrt


def pairwise(x: torch.Tensor) -> torch.Tensor:
    """[k, N, N, E] ``x_j - x_i`` at index ``[:, i, j]`` for [k, N, E] ``x``."""
    return x.unsqueeze(1) - x.unsqueeze(2)


class Relative(NamedTuple):
    """Relative geometry of one step: drone pairs and drone-to-obstacle-axis offsets."""

    dp: torch.Tensor  # [3, N, N, E] p_j - p_i
    dist: torch.Tensor  # [N, N, E]
    dx: torch.Tensor  # [N, O, E] x of p - c
    dy: torch.Tensor  # [N, O, E] y of p - c
    dist_xy: torch.Tensor  # [N, O, E]


def relative(pos: torch.Tensor, obstacles: torch.Tensor) -> Relative:
    """All relative geometry of [3, N, E] positions and [2, O, E] obstacle axes."""
    dp = pairwise(pos)
    dx = pos[0].unsqueeze(1) - obstacles[0].unsqueeze(0)
    dy = pos[1].unsqueeze(1) - obstacles[1].unsqueeze(0)
    return Relative(dp, norm(dp), dx, dy, sqrt(dx * dx + dy * dy))


def horizontal_axis(n: torch.Tensor) -> torch.Tensor:
    """``n x e_z`` for [3, ...] ``n``: the horizontal axis a side contact tumbles about."""
    return torch.stack([n[1], -n[0], torch.zeros_like(n[0])])


def body_frame(rot: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """World-frame [3, ...] vectors expressed in the body frame: ``R^T v``."""
    return (rot * v.unsqueeze(1)).sum(0)
