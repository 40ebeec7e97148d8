"""The policy interface: a named, loadable, frozen torch policy."""

from __future__ import annotations

from abc import ABC, abstractmethod

import torch
from torch import nn


class Policy(ABC):
    """A policy the SDK can load by name (``--policy NAME``).

    A plugin author sets ``name``, ``obs_dim``, ``action_dim`` and ``intervention_point``
    (the name of a registered intervention point, e.g. ``"fused"``), and implements
    ``load``, which returns a module mapping ``... x obs_dim`` observations to
    ``... x action_dim`` actions in ``[-1, 1]``. The SDK never changes its weights.
    """

    name: str
    obs_dim: int = 40
    action_dim: int = 4
    intervention_point: str = ""

    @abstractmethod
    def load(self, device: str | torch.device = "cpu") -> nn.Module:
        """The policy module, in eval mode, with gradients off."""


def freeze(module: nn.Module) -> nn.Module:
    """Eval mode and ``requires_grad_(False)``: how every loaded policy is handed out."""
    module.eval()
    for p in module.parameters():
        p.requires_grad_(False)
    return module
