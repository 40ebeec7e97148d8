"""The steering policy: PPO with bounded action heads over a batched torch env."""

from clae_sdk.steering.actor_critic import ActorCritic
from clae_sdk.steering.checkpoint import load_actor, save_actor
from clae_sdk.steering.env_protocol import BatchedEnv, RestorableEnv
from clae_sdk.steering.heads import HEADS, BoxDistribution, make_head
from clae_sdk.steering.ppo import PPOConfig, PPOResult, train_ppo

__all__ = ["HEADS", "ActorCritic", "BatchedEnv", "BoxDistribution", "PPOConfig", "PPOResult",
           "RestorableEnv", "load_actor", "make_head", "save_actor", "train_ppo"]
