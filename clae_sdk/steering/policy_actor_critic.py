"""PPO's model when the navigation policy itself is trained (the fine-tune and
from-scratch ablations).

The actor is the attention navigation policy: the mean thrusts are ``policy(o)`` of the
first 40 observation values (:mod:`~clae_sdk.steering.thrust_control`), with a learned
state-independent log-std (CleanRL's continuous-action Gaussian) starting at
``log(init_std)``; the env action is the sample clipped into ``[-1, 1]``. The policy
standardises its input with its own fixed buffers, so ``obs_norm`` feeds only the critic,
a 64-64 tanh MLP over the whole observation (the policy's input and the behavior's head).
Saved, the trained policy is an ordinary policy checkpoint (``--policy DIR``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import torch
from torch import nn

from clae_sdk.policies.attention import OBS_DIM, AttentionNavPolicy
from clae_sdk.policies.checkpoint import save_policy
from clae_sdk.steering.actor_critic import PPOModel, value_mlp
from clae_sdk.steering.heads import GaussianDistribution
from clae_sdk.steering.obs_norm import RunningNorm


class PolicyActorCritic(PPOModel):
    """A trainable :class:`AttentionNavPolicy` as the Gaussian actor's mean, and a critic."""

    artifact = "policy"

    def __init__(self, policy: AttentionNavPolicy, obs_dim: int, low: torch.Tensor,
                 high: torch.Tensor, hidden: int = 64, init_std: float = 0.1):
        super().__init__()
        self.policy = policy.train().requires_grad_(True)
        self.obs_dim, self.hidden = int(obs_dim), int(hidden)
        self.obs_norm = RunningNorm(self.obs_dim)
        self.critic = value_mlp(self.obs_dim, self.hidden)
        self.log_std = nn.Parameter(torch.full((policy.cfg.action_dim,), math.log(init_std)))
        self.register_buffer("low", torch.as_tensor(low, dtype=torch.float32).clone())
        self.register_buffer("high", torch.as_tensor(high, dtype=torch.float32).clone())

    @property
    def action_dim(self) -> int:
        return self.policy.cfg.action_dim

    def get_value(self, obs: torch.Tensor) -> torch.Tensor:
        return self.critic(self.obs_norm(obs)).squeeze(-1)

    def distribution(self, obs: torch.Tensor) -> GaussianDistribution:
        mean = self.policy(obs[..., :OBS_DIM])
        return GaussianDistribution(mean, self.log_std.expand_as(mean), self.low, self.high)

    def save(self, path: Path, extra: dict[str, Any] | None = None) -> Path:
        """The trained policy as a checkpoint directory
        (:func:`~clae_sdk.policies.checkpoint.save_policy`; the critic is not kept)."""
        return save_policy(self.policy, path, {"thrust_std": self.log_std.exp().tolist(),
                                               **(extra or {})})
