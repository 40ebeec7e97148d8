"""The fine-tune and from-scratch ablations: the thrust env and where training starts."""

import pytest
import torch

from clae_sdk.errors import ClaeError
from clae_sdk.plugins import get_registry
from clae_sdk.sim.core import Simulator
from clae_sdk.steering.env import SteeringEnvConfig
from clae_sdk.steering.policy_training import build_policy_training

ENVS, DRONES = 2, 8


@pytest.fixture(scope="module")
def formation():
    return get_registry().get("behaviors", "formation")


def _build(training, formation, **config):
    settings = {"num_envs": ENVS, "num_drones": DRONES, "seed": 5, "episode_seconds": 0.1,
                **config}
    return build_policy_training(training, formation, config=SteeringEnvConfig(**settings),
                                 seed=3)


def test_the_thrust_env_flies_its_actions_and_shows_the_task(formation, policy):
    """Stepping with the base policy's own thrusts is the plain simulator driven by the
    base policy, step for step; the observation is the policy's input, then the head."""
    env, _ = _build("fine-tune", formation)
    sim = Simulator(ENVS, DRONES, "square_to_square", noise=True, seed=5, episode_seconds=0.1)
    obs = env.reset(seed=5)
    assert obs.shape == (ENVS * DRONES, 40 + formation.head_dim) == (16, 65)
    for _ in range(6):
        raw = obs[:, :40].reshape(ENVS, DRONES, 40)
        assert torch.equal(raw, sim.obs)
        assert torch.equal(obs[:, 40:], formation.head(env.sim.state, env.context)
                           .reshape(16, -1).float())
        with torch.no_grad():
            thrusts = policy(raw)
        obs, reward, done, info = env.step(thrusts.reshape(16, 4))
        sim.step(thrusts)
        assert torch.equal(env.sim.state.pos, sim.state.pos)
        assert reward.shape == (16,) and bool(reward.isfinite().all())
    bad = torch.full((16, 4), float("nan"))
    assert torch.equal(env.observation.thrusts(None, bad.reshape(2, 8, 4)),
                       torch.zeros(2, 8, 4))
    assert float(env.observation.thrusts(None, torch.full((2, 8, 4), 3.0)).max()) == 1.0


def test_fine_tune_starts_at_the_base_policy_and_scratch_afresh(formation, policy):
    env, tuned = _build("fine-tune", formation)
    _, fresh = _build("scratch", formation)
    _, again = _build("scratch", formation)
    obs = env.reset(seed=5)
    base = policy(obs[:, :40])
    assert torch.equal(tuned.distribution(obs).deterministic(), base)
    assert torch.allclose(tuned.log_std.exp(), torch.full((4,), 0.1))
    start = fresh.distribution(obs).deterministic()
    assert not torch.allclose(start, base, atol=1e-2)
    assert torch.equal(start, again.distribution(obs).deterministic())  # seeded
    assert torch.equal(fresh.policy.obs_mean, policy.obs_mean)
    assert torch.equal(fresh.policy.obs_scale, policy.obs_scale)
    assert all(p.requires_grad for p in tuned.policy.parameters())
    assert not any(p.requires_grad for p in policy.parameters())  # the base stays frozen
    with pytest.raises(ClaeError, match="action_repeat is 10.*accepted: 1"):
        _build("fine-tune", formation, action_repeat=10)
