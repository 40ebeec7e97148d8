"""TopK SAE: keep the ``k`` largest pre-activations per input, no L1 penalty."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from clae_sdk.sae.base import SAEBasis, SAEConfig


@dataclass
class TopKSAEConfig(SAEConfig):
    """``k`` latents stay active per input."""

    k: int = 4


class TopKSAE(SAEBasis):
    """``l = TopK_k(ReLU((x - b_dec) @ W_enc + b_enc))``; loss is the squared error."""

    architecture = "topk"
    config_class = TopKSAEConfig

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        pre = torch.relu(self.sae_in(x) @ self.W_enc + self.b_enc)
        top = torch.topk(pre, min(self.cfg.k, self.d_sae), dim=-1)
        return torch.zeros_like(pre).scatter(-1, top.indices, top.values)

    def training_loss(self, x: torch.Tensor, l1_scale: float = 1.0) -> dict[str, torch.Tensor]:
        latents = self.encode(x)
        mse = (self.decode(latents) - x).pow(2).sum(-1).mean()
        return {"loss": mse, "mse": mse, "latents": latents}
