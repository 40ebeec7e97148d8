"""Fixed scalar SAE steering: ``x' = x + alpha d_j`` with the same step for every robot.

``d_j`` is row ``j`` of the SAE decoder ``W_dec`` (``d_sae x d_in``), **unit-normalised**
(``normalize=True``, the default), so ``alpha`` is the length of the step in activation
units whatever the decoder's row norms are; ``normalize=False`` uses the raw row. ``j`` is
``latent``, or the first of the edit target's latents when ``latent`` is None (the top
latent of a probe result). The form takes no per-robot parameters; ``alpha = 0`` returns
``x`` exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import torch

from clae_sdk.edits import EditForm, EditTarget
from clae_sdk.errors import ClaeError


@dataclass
class FixedScalarEdit(EditForm):
    """``x' = x + alpha d_j`` (module doc); configured by ``alpha`` and ``latent``."""

    name: ClassVar[str] = "fixed_scalar"
    alpha: float = 0.0
    latent: int | None = None
    normalize: bool = True

    def num_params(self, num_latents: int) -> int:
        return 0

    def bounds(self, num_latents: int) -> tuple[torch.Tensor, torch.Tensor]:
        return torch.zeros(0), torch.zeros(0)

    def identity(self, num_latents: int) -> torch.Tensor:
        return torch.zeros(0)

    def latent_index(self, target: EditTarget) -> int:
        """``j``: ``latent``, or the target's first latent."""
        if self.latent is not None:
            return int(self.latent)
        if not len(target.latents):
            raise ClaeError("edit form 'fixed_scalar' needs a latent: set latent= or give "
                            "the edit target at least one latent")
        return int(target.latents[0])

    def direction(self, target: EditTarget) -> torch.Tensor:
        """``d_j`` (``d_in``), unit-normalised unless ``normalize`` is False."""
        if target.sae is None:
            raise ClaeError("edit form 'fixed_scalar' needs an SAE basis")
        j = self.latent_index(target)
        if not 0 <= j < target.sae.d_sae:
            raise ClaeError(f"fixed_scalar latent {j} out of range [0, {target.sae.d_sae})")
        row = target.sae.W_dec[j].detach()
        return row / row.norm().clamp_min(1e-12) if self.normalize else row

    def edit(self, x: torch.Tensor, params: torch.Tensor, target: EditTarget) -> torch.Tensor:
        return x + self.alpha * self.direction(target).to(x)
