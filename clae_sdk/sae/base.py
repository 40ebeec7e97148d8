"""The SAE basis interface: ``l = E(x)``, ``x_hat = l @ W_dec + b_dec``.

Conventions follow SAELens: ``W_enc`` is ``(d_in, d_sae)``, decoder directions are the
rows of ``W_dec`` ``(d_sae, d_in)``, and ``b_dec`` is subtracted from the input when
``apply_b_dec_to_input`` is set.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import torch
from torch import nn

from clae_sdk.errors import ClaeError


@dataclass
class SAEConfig:
    """Fields every SAE basis has; subclasses add their own hyper-parameters."""

    d_in: int
    d_sae: int
    apply_b_dec_to_input: bool = True
    metadata: dict[str, Any] = field(default_factory=dict)

    def to_dict(self, architecture: str) -> dict[str, Any]:
        return {"architecture": architecture, **dataclasses.asdict(self)}

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "cfg.json") -> SAEConfig:
        known = {f.name for f in dataclasses.fields(cls)}
        extra = sorted(set(data) - known - {"architecture"})
        if extra:
            raise ClaeError(f"{source}: unknown field(s) {', '.join(extra)} for {cls.__name__}")
        missing = sorted(f.name for f in dataclasses.fields(cls) if f.name not in data
                         and f.default is dataclasses.MISSING
                         and f.default_factory is dataclasses.MISSING)
        if missing:
            raise ClaeError(f"{source}: missing field(s) {', '.join(missing)}")
        return cls(**{k: v for k, v in data.items() if k in known})


class SAEBasis(nn.Module, ABC):
    """A sparse dictionary for one activation: encode to latents, decode back.

    A plugin author subclasses this, sets ``architecture`` (the ``cfg.json`` key) and
    ``config_class``, and implements ``encode`` and ``training_loss``; ``decode``, the
    parameter layout and decoder-norm folding are shared. Register the class with
    ``clae_register_sae_bases``: ``register(name=MySAE.architecture, item=MySAE)``.
    """

    architecture: ClassVar[str]
    config_class: ClassVar[type[SAEConfig]] = SAEConfig

    def __init__(self, cfg: SAEConfig):
        super().__init__()
        self.cfg = cfg
        w_dec = torch.empty(cfg.d_sae, cfg.d_in)
        nn.init.kaiming_uniform_(w_dec)
        w_dec = 0.1 * w_dec / w_dec.norm(dim=1, keepdim=True)
        self.W_dec = nn.Parameter(w_dec)
        self.W_enc = nn.Parameter(w_dec.T.clone())
        self.b_enc = nn.Parameter(torch.zeros(cfg.d_sae))
        self.b_dec = nn.Parameter(torch.zeros(cfg.d_in))

    @property
    def d_sae(self) -> int:
        return self.cfg.d_sae

    def sae_in(self, x: torch.Tensor) -> torch.Tensor:
        return x - self.b_dec if self.cfg.apply_b_dec_to_input else x

    @abstractmethod
    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Latents ``l`` (``... d_sae``), non-negative, for activations ``x`` (``... d_in``)."""

    def decode(self, latents: torch.Tensor) -> torch.Tensor:
        """``x_hat = l @ W_dec + b_dec``."""
        return latents @ self.W_dec + self.b_dec

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decode(self.encode(x))

    @abstractmethod
    def training_loss(self, x: torch.Tensor, l1_scale: float = 1.0) -> dict[str, torch.Tensor]:
        """A dict with a scalar ``loss`` to minimise plus any terms worth logging."""

    @torch.no_grad()
    def fold_W_dec_norm(self) -> None:
        """Make decoder rows unit-norm, rescaling the encoder so outputs are unchanged."""
        norms = self.W_dec.norm(dim=1).clamp_min(1e-12)
        self.W_dec /= norms[:, None]
        self.W_enc *= norms[None, :]
        self.b_enc *= norms

    def config_dict(self) -> dict[str, Any]:
        return self.cfg.to_dict(self.architecture)
