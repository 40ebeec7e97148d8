"""The signal check tells a reward with signal from one of pure noise."""

import dataclasses

import pytest
import torch
from steering_helpers import TargetEnv

from clae_sdk.steering import PPOConfig
from clae_sdk.steering.diagnose import NOISE, SIGNAL, TOTAL, diagnose

CFG = PPOConfig(num_steps=16, hidden=32, seed=0)


class PartsEnv(TargetEnv):
    """The toy env whose reward is ``aim`` (how close the action is to the target) plus
    ``noise`` (independent of everything), reported as reward parts; ``noise_only`` pays
    the noise alone."""

    def __init__(self, noise_only=False):
        super().__init__(restorable=False)
        self.noise_only = noise_only
        self.draws = torch.Generator().manual_seed(7)

    def step(self, actions):
        obs, aim, done = super().step(actions)
        noise = torch.randn(aim.shape, generator=self.draws)
        parts = {"noise": noise} if self.noise_only else {"aim": aim, "noise": noise}
        return obs, sum(parts.values()), done, {"reward_terms": parts}


def test_a_reward_that_depends_on_the_actions_has_signal_and_noise_has_none():
    result = diagnose(PartsEnv(), CFG, rollouts=4, shuffles=8)
    assert [p.name for p in result.parts] == ["aim", "noise", TOTAL]
    assert result.part("aim").verdict == SIGNAL and result.part("aim").ratio > 1.5
    assert result.part("noise").verdict == NOISE
    assert result.part("noise").ratio < 1.0 + 3 * result.part("noise").spread
    assert result.part(TOTAL).verdict != NOISE
    assert result.batch == 16 * 64


def test_pure_noise_is_called_noise_with_advice_to_change_the_reward_or_the_batch():
    result = diagnose(PartsEnv(noise_only=True), CFG, rollouts=4, shuffles=8)
    total = result.part(TOTAL)
    assert total.verdict == NOISE and total.batch_for_signal(result.batch) is None
    advice = " ".join(result.advice())
    assert "no signal is measurable at 1024 decisions per update" in advice
    assert abs(total.explained_variance) < 0.2  # nothing predicts noise
    assert "grad ratio" in result.table()


def test_the_parts_sum_to_the_reward_and_a_bad_shape_is_refused():
    env = PartsEnv()
    result = diagnose(env, dataclasses.replace(CFG, num_steps=4), rollouts=2, shuffles=2)
    means = {p.name: p.mean for p in result.parts}
    assert means["aim"] + means["noise"] == pytest.approx(means[TOTAL], abs=1e-5)
    with pytest.raises(ValueError, match="at least 2 rollouts"):
        diagnose(env, CFG, rollouts=1)


def test_a_steering_env_s_reward_parts_sum_to_its_reward():
    from steering_helpers import velocity_env

    env = velocity_env(num_envs=2, seconds=0.5)
    env.reset(seed=3)
    env.record_terms = True
    params = env.identity.expand(env.num_agents, -1).clone()
    params[:, 0] = 3.0  # a real edit of the first latent
    for _ in range(5):
        _, reward, _, info = env.step(params)
        parts = info["reward_terms"]
        assert set(parts) == {"velocity_tracking", "stability", "crash"}  # w_goal 0 by default
        assert torch.allclose(sum(parts.values()), reward, atol=1e-5)
    env.record_terms = False
    assert "reward_terms" not in env.step(params)[3]
