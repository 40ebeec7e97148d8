"""Rotation helpers for batch-last rotations ``rot[i, j, ...]`` (body-to-world, R_ij)."""

from __future__ import annotations

import torch

from clae_sdk.sim.vec import cross, norm


def rotate_body(rot: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """``R @ exp([w]x)`` for [3, 3, ...] ``R`` and a [3, ...] body rotation vector ``w``.

    Rodrigues' formula, equivalent to QuadSwarm's ``exp([R w]x) @ R``: each row ``r`` of
    ``R`` maps to ``r + a (r x w) + b ((r x w) x w)``, ``a = sin t / t``,
    ``b = (1 - cos t) / t^2``.
    """
    theta = norm(angle).clamp_min(1e-12)
    a = torch.sin(theta) / theta  # exactly 1 for tiny angles in float32
    b = 2.0 * (torch.sin(0.5 * theta) / theta) ** 2  # (1 - cos t) / t^2 without cancellation
    w = angle.unsqueeze(0)
    rw = cross(rot, w, dim=1)
    rww = cross(rw, w, dim=1)
    return rot + a * rw + b * rww


def orthonormalize(rot: torch.Tensor, iterations: int = 2) -> torch.Tensor:
    """Nearest rotation (the polar factor, SVD's ``U V^T``) by Newton steps
    ``X <- 1.5 X - 0.5 X X^T X``; quadratically convergent for near-orthonormal ``X``."""
    for _ in range(iterations):
        gram = torch.einsum("ik...,jk...->ij...", rot, rot)
        rot = 1.5 * rot - 0.5 * torch.einsum("ik...,kj...->ij...", gram, rot)
    return rot


def yaw_matrix(yaw: torch.Tensor) -> torch.Tensor:
    """[3, 3, ...] rotations about world z by ``yaw`` (rad)."""
    c, s = torch.cos(yaw), torch.sin(yaw)
    zero, one = torch.zeros_like(yaw), torch.ones_like(yaw)
    return torch.stack([torch.stack([c, -s, zero]), torch.stack([s, c, zero]),
                        torch.stack([zero, zero, one])])


def yaw_of(rot: torch.Tensor) -> torch.Tensor:
    """Heading (rad) of body x projected on the world xy plane."""
    return torch.atan2(rot[1, 0], rot[0, 0])
