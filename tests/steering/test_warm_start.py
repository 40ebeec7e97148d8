"""The warm start: gradients through the steering env, and training on them before PPO."""

import dataclasses

import pytest
import torch
from steering_helpers import TargetEnv, velocity_env

from clae_sdk.errors import ClaeError
from clae_sdk.steering import ActorCritic, PPOConfig, train_ppo
from clae_sdk.steering.warm_start import WARM_START_FILE, warm_start


class DifferentiableTargetEnv(TargetEnv):
    """The toy env's step is torch code: differentiable in its actions as it stands."""

    def advance(self, actions):
        return self.step(actions)

    def detach(self):
        pass


class WalledTargetEnv(DifferentiableTargetEnv):
    """The toy env with a "wall" at 0.6 of the first action's range: its proximity
    penalty grows as the last action passes ``0.6 - margin`` there (``0.6 - margin -
    lookahead`` when read ahead: the toy's stand-in for a drone moving on)."""

    def step(self, actions):
        self.unit = (actions - self.action_low) / (self.action_high - self.action_low)
        return super().step(actions)

    def proximity_penalty(self, margin, lookahead=0.0):
        return ((self.unit[:, 0] + lookahead - (0.6 - margin)).clamp_min(0) / margin).square()


def _deterministic_return(env, model, seed):
    obs, total = env.reset(seed=seed), 0.0
    for _ in range(env.episode_steps // env.config.action_repeat):
        obs, reward, _, _ = env.step(model.act(obs))
        total += float(reward.mean())
    return total


def test_advance_is_step_with_the_reward_gradient_back_to_the_edits():
    stepped, advanced = velocity_env(), velocity_env()
    stepped.reset(seed=4)
    advanced.reset(seed=4)
    edits = stepped.identity.expand(stepped.num_agents, -1).clone()
    edits[:, -1] = 0.05  # an offset on the last latent: the policy flies differently
    _, reward, _, _ = stepped.step(edits)
    assert not reward.requires_grad
    first = edits.clone().requires_grad_(True)
    _, graded, _, _ = advanced.advance(first)
    assert torch.equal(graded.detach(), reward)
    _, later, _, _ = advanced.advance(edits)  # the next decision's reward
    later.sum().backward()
    # through the simulator state, one decision later
    assert torch.isfinite(first.grad).all() and first.grad.abs().sum() > 0


def test_detach_cuts_the_graph_between_windows():
    env = velocity_env()
    env.reset(seed=1)
    edits = env.identity.expand(env.num_agents, -1).clone().requires_grad_(True)
    env.advance(edits)
    env.detach()
    _, reward, _, _ = env.advance(env.identity.expand(env.num_agents, -1))
    assert not reward.requires_grad  # nothing since the cut needs a gradient


def test_warm_start_drives_the_deterministic_action_to_the_optimum_of_a_toy_env(tmp_path):
    env = DifferentiableTargetEnv(num_agents=64, horizon=4)
    cfg = PPOConfig(total_steps=64 * 8, num_steps=8, num_minibatches=4, update_epochs=1,
                    warm_start_episodes=30, warm_start_window=4, warm_start_lr=3e-2)
    torch.manual_seed(0)
    model = ActorCritic(env.obs_dim, env.action_low, env.action_high)

    def error(model):
        obs = env.reset(seed=9)
        unit = (model.act(obs) - env.action_low) / (env.action_high - env.action_low)
        return float((unit - env.target).abs().sum(1).mean())

    before = error(model)
    rows = warm_start(env, model, cfg.warm_start_episodes, cfg.warm_start_window,
                      cfg.warm_start_lr, cfg.max_grad_norm, run_dir=tmp_path, progress=False)
    assert len(rows) == 30 and rows[-1]["episodes"] == 30
    assert (tmp_path / WARM_START_FILE).read_text().startswith("window,episodes,reward,")
    after = error(model)
    assert before > 0.4 and after < 0.2  # the optimum is 0, the start (a fixed action) 0.5
    assert rows[-1]["reward"] > rows[0]["reward"] + 0.25  # per step: -0.51 -> -0.12


def test_train_ppo_warm_starts_then_trains_on(tmp_path):
    cfg = PPOConfig(total_steps=64 * 8 * 2, num_steps=8, num_minibatches=4, update_epochs=1,
                    warm_start_episodes=8, warm_start_window=4, warm_start_lr=3e-2)
    result = train_ppo(DifferentiableTargetEnv(), cfg, tmp_path, progress=False)
    assert (tmp_path / WARM_START_FILE).is_file() and len(result.history) == 2
    plain = train_ppo(DifferentiableTargetEnv(), dataclasses.replace(cfg, warm_start_episodes=0),
                      progress=False)
    # the warm-started run starts PPO from a much better policy
    assert result.history[0]["episodic_return"] > plain.history[0]["episodic_return"] + 0.3


def test_warm_start_needs_a_differentiable_env():
    cfg = PPOConfig(total_steps=64 * 8, num_steps=8, num_minibatches=4, warm_start_episodes=1)
    with pytest.raises(ClaeError, match=r"advance\(\) and detach\(\).*TargetEnv has no"):
        train_ppo(TargetEnv(), cfg, progress=False)
    near = dataclasses.replace(cfg, warm_start_clearance=1.0)
    with pytest.raises(ClaeError, match=r"has no proximity_penalty\(\)"):
        train_ppo(DifferentiableTargetEnv(), near, progress=False)


def test_the_clearance_term_keeps_the_warm_started_action_off_the_wall(tmp_path):
    def warm(clearance, lookahead=0.0):
        env = WalledTargetEnv(num_agents=64, horizon=4)
        torch.manual_seed(0)
        model = ActorCritic(env.obs_dim, env.action_low, env.action_high)
        rows = warm_start(env, model, 30, 4, 3e-2, 0.5, run_dir=tmp_path, progress=False,
                          clearance=clearance, margin=0.1, lookahead=lookahead)
        obs = env.reset(seed=9)
        unit = (model.act(obs) - env.action_low) / (env.action_high - env.action_low)
        beyond = env.target[:, 0] > 0.8  # targets behind the wall
        return float(unit[beyond, 0].mean()), rows

    free, plain_rows = warm(0.0)
    kept, rows = warm(5.0)
    assert free > 0.7 and kept < 0.62  # the plain warm start goes to the targets
    # the penalty is recorded either way: the plain warm start ends deep in it
    assert plain_rows[-1]["proximity"] > 1.0 > 0.1 > rows[-1]["proximity"]
    assert "proximity" in (tmp_path / WARM_START_FILE).read_text().splitlines()[0]
    ahead, _ = warm(5.0, lookahead=0.1)  # the penalty read ahead keeps it further off
    assert ahead < kept - 0.05 and ahead < 0.42  # the wall read 0.1 ahead: from 0.4 on


def test_warm_start_raises_the_velocity_return_of_the_deterministic_edit():
    env = velocity_env()
    torch.manual_seed(0)
    model = ActorCritic(env.obs_dim, env.action_low, env.action_high, start=env.identity,
                        start_concentration=8.0)
    before = _deterministic_return(env, model, seed=0)
    warm_start(env, model, episodes=3, window=5, lr=1e-2, max_grad_norm=0.5, seed=0,
               progress=False)
    assert _deterministic_return(env, model, seed=0) > before
