"""Edit forms: how a steering action changes the activation at the intervention point.

An SAE edit encodes ``l = E(x)``, changes the selected latents ``S`` and decodes:
``x' = D(l')`` (``splice="reconstruction"``) or ``x' = x + (D(l') - D(l))``
(``splice="error_preserving"``, exactly ``x`` when nothing changes).
Parameters are clamped to the form's bounds; a robot whose parameters are not finite
gets its activation back unedited, and is counted in ``EditResult.dropped``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, Literal

import torch

from clae_sdk.errors import ClaeError
from clae_sdk.sae.base import SAEBasis

Splice = Literal["reconstruction", "error_preserving"]
SPLICES: tuple[str, ...] = ("reconstruction", "error_preserving")


@dataclass
class EditTarget:
    """What an edit acts on: the SAE basis, the selected latent indices, the splice."""

    sae: SAEBasis | None
    latents: torch.Tensor
    splice: Splice = "reconstruction"

    def __post_init__(self) -> None:
        if self.splice not in SPLICES:
            raise ClaeError(f"splice must be one of {', '.join(SPLICES)}, got {self.splice!r}")
        self.latents = torch.as_tensor(self.latents, dtype=torch.long)
        if self.sae is not None and len(self.latents):
            bad = [int(i) for i in self.latents if not 0 <= int(i) < self.sae.d_sae]
            if bad:
                raise ClaeError(f"latent index {bad[0]} out of range [0, {self.sae.d_sae})")


@dataclass
class EditResult:
    """The edited activation and how many robots had their non-finite edit dropped."""

    x: torch.Tensor
    dropped: torch.Tensor


class EditForm(ABC):
    """A family of edits parameterised by a vector per robot and step.

    A plugin author sets ``name`` and implements ``num_params``, ``bounds`` (the box the
    steering policy acts in), ``identity`` (parameters that change nothing) and ``edit``.
    Callers use ``apply``, which clamps to the bounds and drops non-finite parameters.
    """

    name: ClassVar[str]

    @abstractmethod
    def num_params(self, num_latents: int) -> int:
        """Parameters per robot for a latent set of this size."""

    @abstractmethod
    def bounds(self, num_latents: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Lower and upper bound of every parameter."""

    @abstractmethod
    def identity(self, num_latents: int) -> torch.Tensor:
        """Parameters that leave the latents unchanged."""

    @abstractmethod
    def edit(self, x: torch.Tensor, params: torch.Tensor, target: EditTarget) -> torch.Tensor:
        """The edited activation (``... d_in``) for finite, in-bounds ``params`` (``... P``)."""

    def apply(self, x: torch.Tensor, params: torch.Tensor, target: EditTarget) -> EditResult:
        """Clamp, edit, and fall back to the unedited ``x`` where params are not finite."""
        k = len(target.latents)
        if params.shape[-1] != self.num_params(k):
            raise ClaeError(f"edit form {self.name!r} takes {self.num_params(k)} parameters "
                            f"for {k} latents, got {params.shape[-1]}")
        low, high = (b.to(params) for b in self.bounds(k))
        finite = params.isfinite().all(-1, keepdim=True)
        safe = torch.where(finite, params, self.identity(k).to(params))
        edited = self.edit(x, torch.clamp(safe, low, high), target)
        return EditResult(torch.where(finite, edited, x), (~finite).sum())


class LatentEditForm(EditForm):
    """An SAE edit: subclasses only say how the selected latents change."""

    @abstractmethod
    def edit_latents(self, selected: torch.Tensor, params: torch.Tensor) -> torch.Tensor:
        """New values of the selected latents (``... k``)."""

    def edit(self, x: torch.Tensor, params: torch.Tensor, target: EditTarget) -> torch.Tensor:
        if target.sae is None:
            raise ClaeError(f"edit form {self.name!r} needs an SAE basis")
        latents = target.sae.encode(x)
        idx = target.latents.to(latents.device)
        new = latents.clone()
        new[..., idx] = self.edit_latents(latents[..., idx], params)
        decoded = target.sae.decode(new)
        if target.splice == "error_preserving":
            return x + (decoded - target.sae.decode(latents))
        return decoded


@dataclass
class AffineEdit(LatentEditForm):
    """``l'_j = m_j l_j + c_j`` on the selected set; params are ``[m_1..m_k, c_1..c_k]``."""

    name: ClassVar[str] = "affine"
    gain: tuple[float, float] = (0.5, 10.0)
    offset: tuple[float, float] = (-0.1, 0.1)

    def num_params(self, num_latents: int) -> int:
        return 2 * num_latents

    def bounds(self, num_latents: int) -> tuple[torch.Tensor, torch.Tensor]:
        low = torch.tensor([self.gain[0]] * num_latents + [self.offset[0]] * num_latents)
        high = torch.tensor([self.gain[1]] * num_latents + [self.offset[1]] * num_latents)
        return low, high

    def identity(self, num_latents: int) -> torch.Tensor:
        return torch.tensor([1.0] * num_latents + [0.0] * num_latents)

    def edit_latents(self, selected: torch.Tensor, params: torch.Tensor) -> torch.Tensor:
        k = selected.shape[-1]
        return params[..., :k] * selected + params[..., k:]


@dataclass
class MultiplicativeEdit(LatentEditForm):
    """``l'_j = m_j l_j`` on the selected set; params are ``[m_1..m_k]``."""

    name: ClassVar[str] = "multiplicative"
    gain: tuple[float, float] = (0.5, 10.0)

    def num_params(self, num_latents: int) -> int:
        return num_latents

    def bounds(self, num_latents: int) -> tuple[torch.Tensor, torch.Tensor]:
        return torch.full((num_latents,), self.gain[0]), torch.full((num_latents,), self.gain[1])

    def identity(self, num_latents: int) -> torch.Tensor:
        return torch.ones(num_latents)

    def edit_latents(self, selected: torch.Tensor, params: torch.Tensor) -> torch.Tensor:
        return params * selected
