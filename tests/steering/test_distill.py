"""Distillation: edits fitted to a teacher's thrusts, and the steering policy fitted to them."""

import dataclasses

import pytest
import torch
from steering_helpers import TargetEnv, velocity_env

from clae_sdk.errors import ClaeError
from clae_sdk.policies.expert import ExpertPilot
from clae_sdk.steering import ActorCritic, PPOConfig, train_ppo
from clae_sdk.steering.distill import DISTILL_FILE, distill, fit_edit, thrust_distance


def _teacher_distance(env, model, seed):
    """Mean squared distance of the thrusts of the policy's edits to the teacher's, flown by
    the policy for one episode."""
    obs, total = env.reset(seed=seed), 0.0
    decisions = env.episode_steps // env.config.action_repeat
    for _ in range(decisions):
        sim = env.sim
        thrusts = env.behavior.teacher_thrusts(sim.state, sim.obs, env.context)
        action = model.act(obs)
        total += float(thrust_distance(env.observation, sim.obs,
                                       action.reshape(*sim.obs.shape[:-1], -1), thrusts).mean())
        obs = env.step(action)[0]
    return total / decisions


def test_a_fitted_edit_brings_the_thrusts_to_those_of_a_known_edit():
    env = velocity_env()
    env.reset(seed=3)
    box, obs = env.observation, env.sim.obs
    known = box.identity.expand(*obs.shape[:-1], -1).clone()
    k = len(box.latents)
    known[..., k:] = 0.06 * torch.tensor([1.0, -1.0] * (k // 2))  # offsets inside the box
    wanted = box.thrusts(obs, known)
    start = float((box.thrusts(obs, box.initial_params(2, 8)) - wanted).square().sum(-1).mean())
    params, error = fit_edit(box, obs, wanted, iters=100, lr=0.02)
    assert error.shape == obs.shape[:-1] and params.shape == known.shape
    assert ((params >= box.low) & (params <= box.high)).all()
    assert float(error.mean()) < start / 20  # measured 0.023 -> 0.0002


def test_the_velocity_teacher_is_the_expert_pilot_pushed_past_v_star():
    env = velocity_env(seconds=2.0)
    env.reset(seed=2)
    for _ in range(8):  # 0.8 s: off the floor, moving
        env.step(env.identity.expand(env.num_agents, -1))
    sim, behavior = env.sim, env.behavior
    v_star = behavior.reference_velocity(sim.state, env.context)
    pilot = ExpertPilot()
    taught = behavior.teacher_thrusts(sim.state, sim.obs, env.context)  # K = 1
    assert torch.allclose(taught, pilot.track(sim.obs, 2 * v_star - sim.state.vel))
    assert (sim.state.vel - v_star).norm(dim=-1).mean() > 0.05  # a tracking error to push
    assert not torch.allclose(taught, pilot.track(sim.obs, v_star), atol=1e-3)


@pytest.mark.parametrize("loss", ["edits", "thrusts"])
def test_distillation_brings_the_policy_s_thrusts_to_the_teacher_s(tmp_path, loss):
    env = velocity_env()
    torch.manual_seed(0)
    model = ActorCritic(env.obs_dim, env.action_low, env.action_high, start=env.identity,
                        start_concentration=8.0)
    before = _teacher_distance(env, model, seed=0)
    rows = distill(env, model, episodes=3, iters=30, lr=0.02, epochs=150, loss=loss, seed=0,
                   run_dir=tmp_path, progress=False)
    assert [r["episode"] for r in rows] == [0, 1, 2] and rows[-1]["samples"] == 3 * 10 * 16
    assert (tmp_path / DISTILL_FILE).read_text().startswith("episode,samples,flown_error,loss")
    after = _teacher_distance(env, model, seed=0)  # the first worlds, now flown by the policy
    assert after < 0.6 * before  # measured 0.271 -> 0.111 (thrusts)


def test_distillation_needs_a_behavior_with_a_teacher():
    cfg = PPOConfig(total_steps=64 * 8, num_steps=8, num_minibatches=4, distill_episodes=1)
    with pytest.raises(ClaeError, match=r"teacher_thrusts\(\); TargetEnv \(no behavior\)"):
        train_ppo(TargetEnv(), cfg, progress=False)
    env = TargetEnv()
    env.behavior = type("Plain", (), {"name": "plain"})()
    with pytest.raises(ClaeError, match=r"teacher_thrusts\(\); behavior 'plain' has none"):
        train_ppo(env, cfg, progress=False)
    with pytest.raises(ClaeError, match="distill_iters and distill_epochs must be >= 1"):
        train_ppo(velocity_env(), dataclasses.replace(cfg, distill_iters=0), progress=False)
    with pytest.raises(ClaeError, match="distill_loss must be one of edits, thrusts, got 'x'"):
        train_ppo(velocity_env(), dataclasses.replace(cfg, distill_loss="x"), progress=False)
