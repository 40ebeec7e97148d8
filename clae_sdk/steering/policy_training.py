"""Training the navigation policy itself on a behavior's reward: the ``fine-tune`` and
``scratch`` ablations.

Both run in the steering environment's simulator with the same reward (the behavior's
task terms in the common template), but act on the thrusts at 100 Hz
(:class:`~clae_sdk.steering.thrust_control.ThrustControl`) with PPO training a
:class:`~clae_sdk.steering.policy_actor_critic.PolicyActorCritic`:

* ``fine-tune`` starts from the base policy's weights;
* ``scratch`` starts from a fresh initialisation of the same architecture (seeded by the
  run's seed), keeping the base policy's input standardisation (``obs_mean`` /
  ``obs_scale``, statistics of the observations, not learned behavior).

The trained policy is saved as a policy checkpoint and evaluated as method ``base`` with
``--policy DIR`` (``clae eval --method fine-tune --run DIR`` does that).
"""

from __future__ import annotations

import copy
from typing import Any

import torch

from clae_sdk.behavior import Behavior
from clae_sdk.errors import ClaeError, UnknownNameError
from clae_sdk.policies.attention import AttentionNavPolicy
from clae_sdk.rewards import RewardWeights
from clae_sdk.steering.env import BehaviorEnv, SteeringEnvConfig
from clae_sdk.steering.policy_actor_critic import PolicyActorCritic
from clae_sdk.steering.thrust_control import ThrustControl

TRAININGS: dict[str, str] = {"fine-tune": "the base policy's weights",
                             "scratch": "a fresh initialisation of the same architecture"}


def initial_policy(training: str, policy: str, seed: int,
                   device: torch.device | str = "cpu") -> AttentionNavPolicy:
    """The trainable policy ``training`` starts from, made of ``policy`` (a registered
    attention policy or a checkpoint directory)."""
    from clae_sdk.policies.loading import load_policy_spec

    if training not in TRAININGS:
        raise UnknownNameError("policy training", training, list(TRAININGS))
    base = load_policy_spec(policy, device)
    if not isinstance(base, AttentionNavPolicy):
        raise ClaeError(f"--policy {policy!r}: {training} trains an attention navigation "
                        f"policy, not a {type(base).__name__}")
    if training == "fine-tune":
        return copy.deepcopy(base)
    torch.manual_seed(seed)
    fresh = AttentionNavPolicy(base.cfg).to(device)
    fresh.obs_mean.copy_(base.obs_mean)
    fresh.obs_scale.copy_(base.obs_scale)
    return fresh


def build_policy_training(training: str, behavior: Behavior, policy: str = "base",
                          config: SteeringEnvConfig | None = None,
                          weights: RewardWeights | None = None, seed: int = 0,
                          hidden: int = 64, thrust_std: float = 0.1
                          ) -> tuple[BehaviorEnv, PolicyActorCritic]:
    """The thrust env of ``behavior`` and the model PPO trains (``action_repeat`` must be
    1: a navigation policy acts at every simulator step)."""
    from clae_sdk.device import resolve_device

    config = config or SteeringEnvConfig()
    if config.action_repeat != 1:
        raise ClaeError(f"{training}: action_repeat is {config.action_repeat}; a navigation "
                        "policy acts at every simulator step (accepted: 1)")
    device = resolve_device(config.device)
    env = BehaviorEnv(ThrustControl.build(behavior, device), behavior, config, weights)
    model = PolicyActorCritic(initial_policy(training, policy, seed, device), env.obs_dim,
                              env.action_low, env.action_high, hidden, thrust_std)
    return env, model


def training_record(env: BehaviorEnv, training: str, policy: str) -> dict[str, Any]:
    """What a policy-training run records in ``steer_config.json``: the env and reward
    settings, the training (``fine-tune`` / ``scratch``) and the policy it starts from."""
    from clae_sdk.steering.build import env_record

    return {**env_record(env), "training": training, "policy": policy}
