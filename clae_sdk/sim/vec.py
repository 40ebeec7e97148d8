"""3-vector algebra over a leading component axis (the batch-last layout of the simulator).

Written out by component: on CPU these are much faster than ``Tensor.norm(dim=0)`` or
``torch.linalg.cross(dim=0)``, and they compile into plain vectorized loops.
"""

from __future__ import annotations

import torch


def dot(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Sum over axis 0 of ``a * b``."""
    return (a * b).sum(0)


class _Sqrt(torch.autograd.Function):
    """``x.sqrt()`` whose backward is 0 where the root is 0 (instead of infinite)."""

    @staticmethod
    def forward(ctx, x: torch.Tensor) -> torch.Tensor:
        root = x.sqrt()
        ctx.save_for_backward(root)
        return root

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> torch.Tensor:
        (root,) = ctx.saved_tensors
        return torch.where(root > 0, grad / (2.0 * root).clamp_min(1e-30), 0.0)


def sqrt(x: torch.Tensor) -> torch.Tensor:
    """``x.sqrt()`` (the same values) whose gradient at 0 is 0 instead of infinite, so that
    gradients through the simulator stay finite for a drone at rest or a drone's zero
    distance to itself."""
    return _Sqrt.apply(x) if torch.is_grad_enabled() and x.requires_grad else x.sqrt()


def norm(v: torch.Tensor) -> torch.Tensor:
    """Euclidean norm over axis 0 (gradient 0 at the zero vector)."""
    return sqrt((v * v).sum(0))


def unit(v: torch.Tensor, eps: float = 1e-9) -> torch.Tensor:
    """``v / |v|`` over axis 0; a zero vector stays zero."""
    return v / norm(v).clamp_min(eps)


def cross(a: torch.Tensor, b: torch.Tensor, dim: int = 0) -> torch.Tensor:
    """Cross product of 3-vectors laid out along ``dim``."""
    a0, a1, a2 = a.unbind(dim)
    b0, b1, b2 = b.unbind(dim)
    return torch.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], dim)
