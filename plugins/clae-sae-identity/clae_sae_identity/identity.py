"""The identity basis: latents are the raw activation, for the no-SAE ablation.

``E(x) = x`` and ``D(l) = l`` (``d_sae = d_in``), so an affine edit of the selected
"latents" is a per-dimension affine edit of the activation itself,
``x'_j = m_j x_j + c_j``, at the same intervention point and with the same bounds as
CLAE. Nothing is learned: its training loss is a constant zero (the SAE stage only saves
it). Unlike a trained SAE's latents, its "latents" may be negative.
"""

from __future__ import annotations

import torch

from clae_sdk.errors import ClaeError
from clae_sdk.sae.base import SAEBasis, SAEConfig


class IdentityBasis(SAEBasis):
    """``E(x) = x``, ``D(l) = l``; ``d_sae`` must equal ``d_in``."""

    architecture = "identity"

    def __init__(self, cfg: SAEConfig):
        if cfg.d_sae != cfg.d_in:
            raise ClaeError(f"the identity basis needs d_sae = d_in = {cfg.d_in} (the raw "
                            f"activation's width), got d_sae = {cfg.d_sae}")
        super().__init__(cfg)
        with torch.no_grad():
            self.W_dec.copy_(torch.eye(cfg.d_in))
            self.W_enc.copy_(torch.eye(cfg.d_in))
            self.b_enc.zero_()
            self.b_dec.zero_()

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        return x

    def decode(self, latents: torch.Tensor) -> torch.Tensor:
        return latents

    def fold_W_dec_norm(self) -> None:
        """Nothing to fold: the decoder is the identity."""

    def training_loss(self, x: torch.Tensor, l1_scale: float = 1.0) -> dict[str, torch.Tensor]:
        zero = 0.0 * sum(p.sum() for p in self.parameters())
        return {"loss": zero, "mse": zero.detach(), "latents": x}
