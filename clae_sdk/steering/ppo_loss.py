"""PPO's arithmetic as plain functions: GAE, the time-limit bootstrap, advantage
normalisation and the clipped policy and value losses (CleanRL's formulas).

:func:`~clae_sdk.steering.ppo.train_ppo` calls these; each is tested against
hand-computed values.
"""

from __future__ import annotations

from typing import NamedTuple

import torch


def gae(rewards: torch.Tensor, values: torch.Tensor, dones: torch.Tensor,
        next_value: torch.Tensor, gamma: float, lam: float) -> torch.Tensor:
    """GAE advantages of ``[T, A]`` rollouts; ``dones[t]`` ends the episode after step ``t``."""
    advantages = torch.zeros_like(rewards)
    last = torch.zeros_like(next_value)
    for t in reversed(range(rewards.shape[0])):
        following = next_value if t == rewards.shape[0] - 1 else values[t + 1]
        live = 1.0 - dones[t].float()
        delta = rewards[t] + gamma * following * live - values[t]
        last = delta + gamma * lam * live * last
        advantages[t] = last
    return advantages


def bootstrap_truncated(reward: torch.Tensor, final_value: torch.Tensor,
                        truncated: torch.Tensor, gamma: float) -> torch.Tensor:
    """``reward + gamma * V(s_final)`` where an episode was cut by its time limit (not
    ended by the task): GAE then treats the step as terminal without losing its future."""
    return reward + gamma * final_value * truncated.float()


def normalize_advantages(adv: torch.Tensor) -> torch.Tensor:
    """Zero mean, unit standard deviation (a minibatch's advantages)."""
    return (adv - adv.mean()) / (adv.std() + 1e-8)


def policy_loss(adv: torch.Tensor, ratio: torch.Tensor, clip_coef: float) -> torch.Tensor:
    """The clipped surrogate ``mean(max(-A r, -A clip(r, 1 - eps, 1 + eps)))``."""
    return torch.max(-adv * ratio, -adv * ratio.clamp(1 - clip_coef, 1 + clip_coef)).mean()


def value_loss(new_value: torch.Tensor, old_value: torch.Tensor, returns: torch.Tensor,
               clip_coef: float | None) -> torch.Tensor:
    """``0.5 mean((V - R)^2)``; with ``clip_coef`` the larger of that and the error of the
    value moved at most ``clip_coef`` from ``old_value``."""
    unclipped = (new_value - returns) ** 2
    if clip_coef is None:
        return 0.5 * unclipped.mean()
    clipped = old_value + (new_value - old_value).clamp(-clip_coef, clip_coef)
    return 0.5 * torch.max(unclipped, (clipped - returns) ** 2).mean()


def approx_kl(log_ratio: torch.Tensor) -> torch.Tensor:
    """The low-variance KL estimate ``mean((r - 1) - log r)`` (Schulman's k3)."""
    return (log_ratio.exp() - 1 - log_ratio).mean()


def clip_fraction(ratio: torch.Tensor, clip_coef: float) -> torch.Tensor:
    """The share of samples whose ratio is outside ``[1 - eps, 1 + eps]``."""
    return ((ratio - 1.0).abs() > clip_coef).float().mean()


class MinibatchLosses(NamedTuple):
    """One minibatch's losses (with gradients) and diagnostics (without)."""

    policy: torch.Tensor
    value: torch.Tensor
    approx_kl: torch.Tensor
    clipfrac: torch.Tensor


def minibatch_losses(new_logp: torch.Tensor, old_logp: torch.Tensor, adv: torch.Tensor,
                     new_value: torch.Tensor, old_value: torch.Tensor, returns: torch.Tensor,
                     clip_coef: float, norm_adv: bool, clip_vloss: bool) -> MinibatchLosses:
    """PPO's losses of one minibatch from the log-probabilities and values before and after
    the update so far (``norm_adv``: the advantages normalised first; ``clip_vloss``: the
    value loss clipped with ``clip_coef`` too)."""
    log_ratio = new_logp - old_logp
    ratio = log_ratio.exp()
    with torch.no_grad():
        kl, clipped = approx_kl(log_ratio), clip_fraction(ratio, clip_coef)
    adv = normalize_advantages(adv) if norm_adv else adv
    return MinibatchLosses(policy_loss(adv, ratio, clip_coef),
                           value_loss(new_value, old_value, returns,
                                      clip_coef if clip_vloss else None),
                           kl, clipped)
