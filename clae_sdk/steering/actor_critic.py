"""The models PPO trains: what every one offers (:class:`PPOModel`) and the steering
policy network (:class:`ActorCritic`: separate actor and critic MLPs and an action head)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any

import torch
from torch import nn

from clae_sdk.steering.heads import START_CONCENTRATION, BoxDistribution, make_head
from clae_sdk.steering.obs_norm import RunningNorm


def layer_init(layer: nn.Linear, std: float = math.sqrt(2), bias: float = 0.0) -> nn.Linear:
    """Orthogonal weights with gain ``std``, constant bias (CleanRL)."""
    nn.init.orthogonal_(layer.weight, std)
    nn.init.constant_(layer.bias, bias)
    return layer


def value_mlp(obs_dim: int, hidden: int) -> nn.Sequential:
    """The critic: a ``hidden``-``hidden`` tanh MLP with one output (CleanRL's init)."""
    return nn.Sequential(
        layer_init(nn.Linear(obs_dim, hidden)), nn.Tanh(),
        layer_init(nn.Linear(hidden, hidden)), nn.Tanh(),
        layer_init(nn.Linear(hidden, 1), std=1.0))


class PPOModel(nn.Module, ABC):
    """What :func:`~clae_sdk.steering.ppo.train_ppo` trains: an action distribution and a
    value per observation, running observation statistics ``obs_norm`` (a
    :class:`RunningNorm` PPO updates) and a way to save itself into a run directory (as
    ``artifact``)."""

    obs_norm: RunningNorm
    artifact: str = "actor"

    @property
    @abstractmethod
    def action_dim(self) -> int: ...

    @abstractmethod
    def get_value(self, obs: torch.Tensor) -> torch.Tensor:
        """``V(obs)``, shape ``[A]``."""

    @abstractmethod
    def distribution(self, obs: torch.Tensor) -> BoxDistribution:
        """The action distribution at ``obs``."""

    @abstractmethod
    def save(self, path: Path, extra: dict[str, Any] | None = None) -> Path:
        """Write the trained model into directory ``path``."""

    def get_action_and_value(self, obs: torch.Tensor, u: torch.Tensor | None = None
                             ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(u, log_prob(u), entropy, value)``; samples ``u`` when not given."""
        dist = self.distribution(obs)
        if u is None:
            u = dist.sample()
        return u, dist.log_prob(u), dist.entropy(), self.get_value(obs)

    @torch.no_grad()
    def act(self, obs: torch.Tensor, deterministic: bool = True) -> torch.Tensor:
        """Env actions in the box: the deterministic action, or a sample."""
        dist = self.distribution(obs)
        return dist.to_action(dist.deterministic() if deterministic else dist.sample())


class ActorCritic(PPOModel):
    """Separate 64-64 tanh MLPs for the value and for the actor's features, and a head,
    both reading the observation standardised by ``obs_norm`` (a :class:`RunningNorm`,
    updated by PPO during training; the identity until then).

    ``start`` (an action in the box) sets the head's bias so that the deterministic action
    is ``start`` at initialisation (the output weights are small), with a Beta head's start
    distribution as narrow as ``start_concentration`` says."""

    def __init__(self, obs_dim: int, action_low: torch.Tensor, action_high: torch.Tensor,
                 head: str = "beta", hidden: int = 64, start: torch.Tensor | None = None,
                 start_concentration: float = START_CONCENTRATION):
        super().__init__()
        self.obs_dim, self.head_name, self.hidden = int(obs_dim), head, int(hidden)
        self.obs_norm = RunningNorm(self.obs_dim)
        self.critic = value_mlp(obs_dim, hidden)
        self.actor = nn.Sequential(
            layer_init(nn.Linear(obs_dim, hidden)), nn.Tanh(),
            layer_init(nn.Linear(hidden, hidden)), nn.Tanh())
        low = torch.as_tensor(action_low, dtype=torch.float32).detach().cpu().flatten()
        high = torch.as_tensor(action_high, dtype=torch.float32).detach().cpu().flatten()
        self.head = make_head(head, hidden, low, high, action_dim=low.numel())
        if start is not None:  # e.g. the identity edit: training starts at the base policy
            self.head.start_at(start, start_concentration)

    @property
    def action_dim(self) -> int:
        return self.head.action_dim

    def get_value(self, obs: torch.Tensor) -> torch.Tensor:
        """``V(obs)``, shape ``[A]``."""
        return self.critic(self.obs_norm(obs)).squeeze(-1)

    def distribution(self, obs: torch.Tensor) -> BoxDistribution:
        """The action distribution at ``obs``."""
        return self.head(self.actor(self.obs_norm(obs)))

    def save(self, path: Path, extra: dict[str, Any] | None = None) -> Path:
        """The steering policy directory (:func:`~clae_sdk.steering.checkpoint.save_actor`)."""
        from clae_sdk.steering.checkpoint import save_actor

        return save_actor(self, path, extra)

    def config(self) -> dict[str, Any]:
        """The constructor arguments, JSON-serialisable."""
        return {"obs_dim": self.obs_dim, "action_dim": self.action_dim, "head": self.head_name,
                "hidden": self.hidden, "action_low": self.head.low.tolist(),
                "action_high": self.head.high.tolist()}
