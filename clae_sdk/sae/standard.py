"""The standard ReLU SAE with an L1 penalty weighted by decoder-row norms (SAELens style)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from clae_sdk.sae.base import SAEBasis, SAEConfig


@dataclass
class StandardSAEConfig(SAEConfig):
    """``l1_coefficient`` weighs ``sum_j l_j ||W_dec[j]||`` against the squared error."""

    l1_coefficient: float = 1e-3


class StandardSAE(SAEBasis):
    """``l = ReLU((x - b_dec) @ W_enc + b_enc)``; loss ``||x - x_hat||^2 + lambda L1``."""

    architecture = "standard"
    config_class = StandardSAEConfig

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(self.sae_in(x) @ self.W_enc + self.b_enc)

    def training_loss(self, x: torch.Tensor, l1_scale: float = 1.0) -> dict[str, torch.Tensor]:
        latents = self.encode(x)
        x_hat = self.decode(latents)
        mse = (x_hat - x).pow(2).sum(-1).mean()
        l1 = (latents * self.W_dec.norm(dim=1)).sum(-1).mean()
        loss = mse + l1_scale * self.cfg.l1_coefficient * l1
        return {"loss": loss, "mse": mse, "l1": l1, "latents": latents}
