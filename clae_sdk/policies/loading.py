"""Resolving ``--policy`` values: a registered policy name or a checkpoint directory."""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from clae_sdk.errors import ClaeError


def load_policy_spec(spec: str, device: str | torch.device = "cpu", seed: int = 0) -> nn.Module:
    """The frozen module for a registered name (``base``, ``expert``...) or a checkpoint.

    ``seed`` seeds policies that draw random numbers (``random``)."""
    from clae_sdk.plugins import get_registry
    from clae_sdk.policies.checkpoint import load_policy

    registry = get_registry()
    if spec in registry.names("policies"):
        policy = registry.get("policies", spec)
        torch.manual_seed(seed)
        return policy.load(device)
    if Path(spec).is_dir():
        return load_policy(spec, device)
    accepted = ", ".join(registry.names("policies")) or "(none registered)"
    raise ClaeError(f"--policy {spec!r}: not a registered policy or checkpoint directory; "
                    f"accepted: {accepted}, or a directory written by 'clae base train'")
