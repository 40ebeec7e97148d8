"""Registers the built-in policies and the base policy's ``fused`` intervention point."""

from __future__ import annotations

import torch
from torch import nn

from clae_sdk.errors import ClaeError
from clae_sdk.hookspecs import hookimpl
from clae_sdk.intervention import InterventionPoint
from clae_sdk.policies.base import Policy, freeze


class ShippedBasePolicy(Policy):
    """The attention navigation policy shipped in ``clae_sdk/artifacts/base_policy``."""

    name = "base"
    intervention_point = "fused"

    def load(self, device: str | torch.device = "cpu") -> nn.Module:
        from clae_sdk.policies.checkpoint import CONFIG_FILE, SHIPPED_DIR, load_policy

        if not (SHIPPED_DIR / CONFIG_FILE).is_file():
            raise ClaeError(f"no shipped base policy in {SHIPPED_DIR}; train one with "
                            "'clae base train --ship' or pass a checkpoint directory")
        return load_policy(SHIPPED_DIR, device)


class ExpertPolicy(Policy):
    """The reactive expert pilot the base policy imitates (no network, no weights)."""

    name = "expert"

    def load(self, device: str | torch.device = "cpu") -> nn.Module:
        from clae_sdk.policies.expert import ExpertPilot

        return freeze(_FunctionModule(ExpertPilot()).to(device))


class _FunctionModule(nn.Module):
    def __init__(self, fn):
        super().__init__()
        self.fn = fn

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.fn(obs)


class HoverPolicy(Policy):
    """Every motor at the thrust that balances gravity."""

    name = "hover"

    def load(self, device: str | torch.device = "cpu") -> nn.Module:
        from clae_sdk.sim.simple_policies import hover_policy

        return _FunctionModule(hover_policy())


class RandomPolicy(Policy):
    """Independent uniform actions in [-1, 1], seeded from the torch global seed."""

    name = "random"

    def load(self, device: str | torch.device = "cpu") -> nn.Module:
        from clae_sdk.sim.simple_policies import random_policy

        return _FunctionModule(random_policy(int(torch.randint(0, 2**31, ()))))


@hookimpl
def clae_register_policies(register):
    register(name="base", item=ShippedBasePolicy(), description="shipped attention policy")
    register(name="expert", item=ExpertPolicy(), description="reactive expert pilot")
    register(name="hover", item=HoverPolicy(), description="constant hover thrust")
    register(name="random", item=RandomPolicy(), description="uniform random actions")


@hookimpl
def clae_register_intervention_points(register):
    register(name="fused", item=InterventionPoint("fused"),
             description="30-d post-attention activation of the base policy")
