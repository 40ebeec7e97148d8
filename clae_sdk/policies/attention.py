"""The attention navigation network (Huang et al. 2024, the small model CLAE edits).

Self (19), neighbor (12, one token) and obstacle (9, one token) encoders of width ``H``;
single-head attention over the [neighbor, obstacle] tokens with a residual and
LayerNorm; concatenation with the self embedding gives the ``3H``-dimensional fused
activation (30 for ``H = 10``), exposed as the module ``fused``; a tanh feed-forward
layer and a 4-thrust head with tanh outputs in ``[-1, 1]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

SELF_DIM, NEIGHBOR_DIM, OBSTACLE_DIM = 19, 12, 9
OBS_DIM = SELF_DIM + NEIGHBOR_DIM + OBSTACLE_DIM


@dataclass
class AttentionPolicyConfig:
    """Width ``hidden`` (H) of every encoder; the fused activation has ``3 * hidden`` values.

    ``feed_forward`` is the width of the tanh layer between the fused activation and the
    thrust head."""

    hidden: int = 10
    action_dim: int = 4
    feed_forward: int = 128


def _encoder(d_in: int, hidden: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(d_in, hidden), nn.Tanh(), nn.Linear(hidden, hidden), nn.Tanh())


class TokenAttention(nn.Module):
    """Single-head self-attention over a few tokens, residual connection, then LayerNorm."""

    def __init__(self, hidden: int):
        super().__init__()
        self.q = nn.Linear(hidden, hidden, bias=False)
        self.k = nn.Linear(hidden, hidden, bias=False)
        self.v = nn.Linear(hidden, hidden, bias=False)
        self.norm = nn.LayerNorm(hidden, eps=1e-6)
        self.scale = 1.0 / math.sqrt(hidden)

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        weights = torch.softmax(self.q(tokens) @ self.k(tokens).transpose(-1, -2) * self.scale, -1)
        return self.norm(tokens + weights @ self.v(tokens))


class AttentionNavPolicy(nn.Module):
    """``obs (..., 40) -> thrusts (..., 4)``; the fused activation is module ``fused``.

    Observations are first standardised with fixed buffers ``obs_mean`` and ``obs_scale``
    (set once from training data by ``set_normalization``; identity until then).
    """

    def __init__(self, cfg: AttentionPolicyConfig = AttentionPolicyConfig()):
        super().__init__()
        h = cfg.hidden
        self.cfg = cfg
        self.register_buffer("obs_mean", torch.zeros(OBS_DIM))
        self.register_buffer("obs_scale", torch.ones(OBS_DIM))
        self.self_encoder = _encoder(SELF_DIM, h)
        self.neighbor_encoder = _encoder(NEIGHBOR_DIM, h)
        self.obstacle_encoder = _encoder(OBSTACLE_DIM, h)
        self.attention = TokenAttention(h)
        self.fused = nn.Identity()
        self.feed_forward = nn.Sequential(nn.Linear(3 * h, cfg.feed_forward), nn.Tanh())
        self.head = nn.Linear(cfg.feed_forward, cfg.action_dim)

    @torch.no_grad()
    def set_normalization(self, obs: torch.Tensor) -> None:
        """Fix the input standardisation from a batch of observations (``N x 40``)."""
        self.obs_mean.copy_(obs.mean(0))
        self.obs_scale.copy_(1.0 / obs.std(0).clamp_min(1e-3))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        obs = (obs - self.obs_mean) * self.obs_scale
        own, neighbors, obstacles = obs.split([SELF_DIM, NEIGHBOR_DIM, OBSTACLE_DIM], dim=-1)
        tokens = torch.stack(
            [self.neighbor_encoder(neighbors), self.obstacle_encoder(obstacles)], dim=-2
        )
        attended = self.attention(tokens).flatten(-2)
        fused = self.fused(torch.cat([self.self_encoder(own), attended], dim=-1))
        return torch.tanh(self.head(self.feed_forward(fused)))
