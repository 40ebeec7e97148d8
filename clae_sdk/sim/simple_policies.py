"""Built-in reference policies for smoke tests and pictures: ``random`` and ``hover``."""

from __future__ import annotations

from collections.abc import Callable

import torch

from clae_sdk.sim.params import CrazyflieParams

PolicyFn = Callable[[torch.Tensor], torch.Tensor]


def hover_policy(params: CrazyflieParams | None = None) -> PolicyFn:
    """Constant action giving ``u = m g / (4 thrust_max)`` on every motor."""
    action = 2.0 * (params or CrazyflieParams()).hover_u - 1.0

    def policy(obs: torch.Tensor) -> torch.Tensor:
        return torch.full((*obs.shape[:-1], 4), action, device=obs.device)

    return policy


def random_policy(seed: int = 0) -> PolicyFn:
    """Independent U(-1, 1) actions from its own seeded generator."""
    generator = torch.Generator().manual_seed(seed)

    def policy(obs: torch.Tensor) -> torch.Tensor:
        return (2 * torch.rand((*obs.shape[:-1], 4), generator=generator) - 1).to(obs.device)

    return policy


SIMPLE_POLICIES: dict[str, Callable[[int], PolicyFn]] = {
    "random": random_policy,
    "hover": lambda seed: hover_policy(),
}


def make_simple_policy(name: str, seed: int = 0) -> PolicyFn:
    """The built-in policy ``name``; ``ValueError`` lists the accepted names."""
    if name not in SIMPLE_POLICIES:
        raise ValueError(f"unknown policy {name!r}; accepted: {', '.join(SIMPLE_POLICIES)}")
    return SIMPLE_POLICIES[name](seed)
