"""SAE quality metrics: explained variance, L0, dead latents, spliced action error."""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from clae_sdk.intervention import InterventionPoint
from clae_sdk.sae.base import SAEBasis


@torch.no_grad()
def explained_variance(sae: SAEBasis, x: torch.Tensor) -> float:
    """``1 - mean ||x_hat - x||^2 / mean ||x - mean(x)||^2`` over the batch."""
    x = x.reshape(-1, x.shape[-1])
    err = (sae(x) - x).pow(2).sum(-1).mean()
    var = (x - x.mean(0)).pow(2).sum(-1).mean()
    return float(1 - err / var)


@torch.no_grad()
def l0(sae: SAEBasis, x: torch.Tensor) -> float:
    """Mean number of non-zero latents per activation."""
    return float((sae.encode(x) > 0).sum(-1).float().mean())


@torch.no_grad()
def dead_latents(sae: SAEBasis, x: torch.Tensor) -> int:
    """Latents that never fire on ``x``."""
    latents = sae.encode(x.reshape(-1, x.shape[-1]))
    return int((~(latents > 0).any(0)).sum())


@torch.no_grad()
def spliced_action_error(
    sae: SAEBasis, policy: nn.Module, point: InterventionPoint, *inputs: Any
) -> float:
    """Mean squared difference of the policy's output with the SAE reconstruction spliced in."""
    plain = policy(*inputs)
    spliced = point.run(policy, sae, *inputs)
    return float((spliced - plain).pow(2).mean())


def sae_report(sae: SAEBasis, x: torch.Tensor) -> dict[str, float]:
    """The metrics ``clae sae eval`` prints."""
    return {
        "explained_variance": explained_variance(sae, x),
        "l0": l0(sae, x),
        "dead_latents": dead_latents(sae, x),
        "d_sae": sae.d_sae,
    }
