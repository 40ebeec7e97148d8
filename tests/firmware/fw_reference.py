"""Torch references for the firmware tests: the SDK's own modules on the same inputs."""

from __future__ import annotations

from functools import cache

import numpy as np
import torch

from clae_sdk.edits import EditTarget
from clae_sdk.intervention import InterventionPoint

TOL = 1e-5  # absolute, C float32 vs torch float32
POINT = InterventionPoint("fused")


def max_err(c: np.ndarray, t: torch.Tensor | np.ndarray) -> float:
    """Largest absolute difference (NaN where exactly one side is NaN counts as inf)."""
    t = t.detach().numpy() if isinstance(t, torch.Tensor) else np.asarray(t)
    c = np.asarray(c, dtype=np.float64)
    t = t.astype(np.float64)
    if np.any(np.isnan(c) != np.isnan(t)):
        return float("inf")
    both = ~np.isnan(c)
    return float(np.abs(c[both] - t[both]).max()) if both.any() else 0.0


def observations(recording, n_recorded: int = 5000, n_random: int = 5000,
                 seed: int = 0) -> torch.Tensor:
    """[n_recorded + n_random, 40]: recorded base-policy observations, then random ones
    drawn around them (twice the recorded spread per feature)."""
    recorded = recording.obs.reshape(-1, 40)[:n_recorded]
    gen = torch.Generator().manual_seed(seed)
    spread = 2.0 * recorded.std(0).clamp_min(0.05)
    random = recorded.mean(0) + spread * torch.randn(n_random, 40, generator=gen)
    return torch.cat([recorded, random])


def edit_target(bundle) -> EditTarget:
    return EditTarget(bundle.sae, bundle.steer.latents, bundle.steer.splice)


def edit_form(bundle):
    from clae_sdk.plugins import get

    return get("edit_forms", bundle.steer.edit)


def random_params(bundle, n: int, seed: int = 0) -> torch.Tensor:
    """[n, P] params spread 20 % beyond the edit bounds on both sides, every 37th row NaN
    in one entry and every 41st +inf (those rows must stay unedited)."""
    k = len(bundle.steer.latents)
    low, high = edit_form(bundle).bounds(k)
    gen = torch.Generator().manual_seed(seed)
    u = -0.2 + 1.4 * torch.rand(n, low.numel(), generator=gen)
    params = low + u * (high - low)
    params[::37, 0] = float("nan")
    params[::41, -1] = float("inf")
    return params


@cache
def recorded_heads(behavior_name: str, steps: int = 160, seed: int = 11) -> torch.Tensor:
    """[steps x 4 x 8, head_dim] the SDK's heads of a behavior along a base-policy rollout
    of its scenario (4 envs x 8 drones, noise off)."""
    from clae_sdk.behavior import behavior_generator, reset_behavior
    from clae_sdk.plugins import get
    from clae_sdk.policies.checkpoint import SHIPPED_DIR, load_policy
    from clae_sdk.sim.core import Simulator

    policy = load_policy(SHIPPED_DIR)
    behavior = get("behaviors", behavior_name)
    sim = Simulator(4, 8, behavior.scenario, noise=False, seed=seed)
    context = reset_behavior(behavior, sim.state, sim.world, behavior_generator(seed))
    heads = []
    with torch.no_grad():
        for _ in range(steps):
            heads.append(behavior.head(sim.state, context).reshape(-1, behavior.head_dim))
            sim.step(policy(sim.obs))
    return torch.cat(heads).float()


def behavior_heads(behavior_name: str, n: int, seed: int = 0) -> torch.Tensor:
    """[n, head_dim]: recorded heads (recorded_heads), then random ones drawn around them
    (twice the recorded spread per feature) for the remaining rows."""
    recorded = recorded_heads(behavior_name)[:n]
    extra = n - len(recorded)
    if extra <= 0:
        return recorded
    gen = torch.Generator().manual_seed(seed)
    spread = 2.0 * recorded.std(0).clamp_min(0.05)
    random = recorded.mean(0) + spread * torch.randn(extra, recorded.shape[1], generator=gen)
    return torch.cat([recorded, random])


@torch.no_grad()
def steering_obs(bundle, recording, latents: torch.Tensor, seed: int = 0) -> torch.Tensor:
    """[len(latents), obs_dim]: the heads of the bundle's behavior (velocity: [v - v*, p, g]
    of the recorded states, then of random states for the remaining rows; the others:
    behavior_heads); the given selected latents; unit-box params in [-0.1, 1.1]."""
    n = len(latents)
    gen = torch.Generator().manual_seed(seed)
    if bundle.steer.behavior != "velocity":
        unit = -0.1 + 1.2 * torch.rand(n, bundle.steer.actor.action_dim, generator=gen)
        return torch.cat([behavior_heads(bundle.steer.behavior, n, seed), latents, unit], -1)
    vel, pos = recording.vel.reshape(-1, 3), recording.pos.reshape(-1, 3)
    goals = recording.goals.unsqueeze(0).expand(recording.pos.shape).reshape(-1, 3)
    v_ref = recording.v_ref.reshape(-1, 3)
    extra = n - len(vel)
    if extra > 0:
        def draw(scale: float, shift: float = 0.0) -> torch.Tensor:
            return shift + scale * (2 * torch.rand(extra, 3, generator=gen) - 1)

        vel, pos = torch.cat([vel, draw(1.5)]), torch.cat([pos, draw(4.0, 1.0)])
        goals, v_ref = torch.cat([goals, draw(4.0, 1.0)]), torch.cat([v_ref, draw(1.0)])
    unit = -0.1 + 1.2 * torch.rand(n, bundle.steer.actor.action_dim, generator=gen)
    return torch.cat([vel[:n] - v_ref[:n], pos[:n], goals[:n], latents, unit], -1)
