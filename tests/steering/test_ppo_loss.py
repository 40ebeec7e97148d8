"""PPO's arithmetic against hand-computed values, and train_ppo's use of it."""

import dataclasses

import pytest
import torch
from steering_helpers import TargetEnv

from clae_sdk.steering import PPOConfig, train_ppo
from clae_sdk.steering.actor_critic import ActorCritic
from clae_sdk.steering.ppo_loss import (
    approx_kl,
    bootstrap_truncated,
    clip_fraction,
    gae,
    minibatch_losses,
    normalize_advantages,
    policy_loss,
    value_loss,
)


def test_the_surrogate_is_clipped_outside_the_range_and_not_inside():
    adv = torch.tensor([2.0, -1.0, 3.0, -4.0])
    ratio = torch.tensor([1.5, 0.5, 1.1, 1.3], requires_grad=True)
    loss = policy_loss(adv, ratio, clip_coef=0.2)
    # max(-A r, -A clip(r)): 1.5 -> 1.2 for A > 0; 0.5 -> 0.8 for A < 0; 1.1 inside;
    # A < 0 at 1.3: the unclipped -A r = 5.2 is the larger, so it stays
    expected = (-2.0 * 1.2 + 1.0 * 0.8 - 3.0 * 1.1 + 4.0 * 1.3) / 4
    assert float(loss.detach()) == pytest.approx(expected, rel=1e-5)
    loss.backward()
    # a clipped sample gives no gradient; an unclipped one -A / n
    assert torch.allclose(ratio.grad, torch.tensor([0.0, 0.0, -0.75, 1.0]))


def test_normalised_advantages_have_zero_mean_and_unit_std():
    adv = torch.tensor([1.0, 2.0, 3.0, 10.0])
    out = normalize_advantages(adv)
    assert float(out.mean()) == pytest.approx(0.0, abs=1e-6)
    assert float(out.std()) == pytest.approx(1.0, rel=1e-6)
    assert torch.allclose(out, (adv - 4.0) / adv.std())


@pytest.mark.parametrize("norm_adv", [True, False])
def test_minibatch_losses_normalise_the_advantages_only_when_asked(norm_adv):
    adv = torch.tensor([1.0, 2.0, 3.0, 10.0])
    old = torch.log(torch.tensor([0.2, 0.3, 0.4, 0.5]))
    new = old.clone().requires_grad_(True)  # ratio 1: inside the clip range
    value = torch.zeros(4)
    losses = minibatch_losses(new, old, adv, value, value, value, clip_coef=0.2,
                              norm_adv=norm_adv, clip_vloss=True)
    losses.policy.backward()
    used = (adv - adv.mean()) / adv.std() if norm_adv else adv
    assert torch.allclose(new.grad, -used / 4)  # d(-mean(A r))/d log p = -A r / n
    assert float(losses.approx_kl) == 0.0 and float(losses.clipfrac) == 0.0


def test_minibatch_losses_clip_the_policy_ratio():
    old = torch.zeros(2)
    new = torch.log(torch.tensor([2.0, 1.0]))  # ratio 2 (clipped to 1.2) and 1
    adv = torch.tensor([1.0, 1.0])
    value = torch.zeros(2)
    losses = minibatch_losses(new, old, adv, value, value, value, 0.2, False, False)
    assert float(losses.policy) == pytest.approx(-(1.2 + 1.0) / 2)
    assert float(losses.clipfrac) == 0.5
    assert float(losses.approx_kl) == pytest.approx((1.0 - torch.log(torch.tensor(2.0))) / 2)


def test_the_value_loss_clips_the_move_from_the_old_value():
    old, returns = torch.tensor([0.0, 0.0]), torch.tensor([1.0, -1.0])
    new = torch.tensor([0.5, -2.0])
    assert float(value_loss(new, old, returns, None)) == pytest.approx(0.5 * (0.25 + 1.0) / 2)
    # clipped to [-0.2, 0.2]: 0.2 (error 0.8 beats 0.5) and -0.2 (error 0.8 against 1.0)
    assert float(value_loss(new, old, returns, 0.2)) == pytest.approx(
        0.5 * (0.64 + 1.0) / 2)
    # far below the old value: the clip holds the value at -0.2, whose error is the larger
    low = value_loss(torch.tensor([-2.5]), torch.tensor([0.0]), torch.tensor([-3.0]), 0.2)
    assert float(low) == pytest.approx(0.5 * 2.8 ** 2)
    value = torch.zeros(2)
    losses = minibatch_losses(value, value, value, new, old, returns, 0.2, False, True)
    assert float(losses.value) == pytest.approx(0.5 * (0.64 + 1.0) / 2)
    losses = minibatch_losses(value, value, value, new, old, returns, 0.2, False, False)
    assert float(losses.value) == pytest.approx(0.5 * (0.25 + 1.0) / 2)


def test_kl_estimate_and_clip_fraction():
    log_ratio = torch.log(torch.tensor([0.5, 1.0, 2.0]))
    kl = ((0.5 - 1) - log_ratio[0] + (2.0 - 1) - log_ratio[2]) / 3
    assert float(approx_kl(log_ratio)) == pytest.approx(float(kl))
    assert float(clip_fraction(torch.tensor([0.5, 1.0, 1.19, 1.21]), 0.2)) == 0.5
    # exactly at the edge of the range is inside it
    assert float(clip_fraction(torch.tensor([0.5, 1.5, 1.0, 2.0]), 0.5)) == 0.25


def test_a_truncated_step_is_bootstrapped_with_the_final_value():
    reward = torch.tensor([1.0, 1.0, 1.0])
    out = bootstrap_truncated(reward, torch.tensor([10.0, 10.0, 10.0]),
                              torch.tensor([True, False, False]), gamma=0.9)
    assert torch.allclose(out, torch.tensor([10.0, 1.0, 1.0]))


def test_gae_of_one_live_agent_is_the_discounted_sum_of_deltas():
    rewards = torch.tensor([[1.0], [0.0], [2.0]])
    values = torch.tensor([[2.0], [3.0], [7.0]])
    adv = gae(rewards, values, torch.zeros(3, 1, dtype=torch.bool), torch.tensor([5.0]),
              gamma=0.5, lam=0.5)
    d2 = 2.0 + 0.5 * 5.0 - 7.0
    d1 = 0.0 + 0.5 * 7.0 - 3.0
    d0 = 1.0 + 0.5 * 3.0 - 2.0
    assert torch.allclose(adv, torch.tensor([[d0 + 0.25 * (d1 + 0.25 * d2)],
                                             [d1 + 0.25 * d2], [d2]]))


class AliveEnv(TargetEnv):
    """Reward 0 every step; every 4th step ends the episode, as a time limit or not."""

    def step(self, actions):
        obs, reward, done, *info = super().step(actions)
        return (obs, torch.zeros_like(reward), done, *info)


def _constant_critic_model(env, value):
    model = ActorCritic(env.obs_dim, env.action_low, env.action_high, "beta", 8)
    last = model.critic[-1]
    torch.nn.init.zeros_(last.weight)
    torch.nn.init.constant_(last.bias, value)
    return model


@pytest.mark.parametrize("truncate", [True, False])
def test_train_ppo_bootstraps_a_time_limit_and_not_a_terminal_step(truncate):
    # a critic fixed at V = 2 and reward 0: each live step's TD error is (gamma - 1) V; the
    # episode's last step's is gamma V - V when it was truncated, -V when it ended
    env = AliveEnv(truncate=truncate)
    cfg = PPOConfig(total_steps=64 * 8, num_steps=8, num_minibatches=1, update_epochs=1,
                    lr=0.0, anneal_lr=False, gamma=0.5, gae_lambda=1.0, norm_obs=False)
    model = _constant_critic_model(env, 2.0)
    row = train_ppo(env, cfg, progress=False, model=model).history[0]
    dones = torch.tensor([False, False, False, True] * 2).unsqueeze(1)
    live = torch.full((8, 1), (0.5 - 1.0) * 2.0)
    deltas = torch.where(dones, torch.tensor(0.5 * 2.0 - 2.0 if truncate else -2.0), live)
    adv = gae(deltas, torch.zeros(8, 1), dones, torch.tensor([0.0]), 0.5, 1.0)
    # lr 0: values never move, so the value loss of the one minibatch is 0.5 mean(A^2)
    assert row["value_loss"] == pytest.approx(float(0.5 * (adv ** 2).mean()), rel=1e-5)


def test_train_ppo_normalises_advantages_only_when_asked():
    env = TargetEnv(restorable=False)
    cfg = PPOConfig(total_steps=64 * 8, num_steps=8, num_minibatches=1, update_epochs=1,
                    lr=0.0, anneal_lr=False, norm_obs=False)
    plain = train_ppo(env, dataclasses.replace(cfg, norm_adv=False), progress=False).history
    normed = train_ppo(TargetEnv(restorable=False), cfg, progress=False).history
    # at ratio 1 the surrogate is -mean(A): 0 for normalised advantages, the raw mean else
    assert normed[0]["policy_loss"] == pytest.approx(0.0, abs=1e-6)
    assert abs(plain[0]["policy_loss"]) > 0.01
