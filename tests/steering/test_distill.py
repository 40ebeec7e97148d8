"""Distillation: edits fitted to a teacher's thrusts, and the steering policy fitted to them."""

import dataclasses

import pytest
import torch
from steering_helpers import TargetEnv, velocity_env

from clae_sdk.errors import ClaeError
from clae_sdk.policies.expert import ExpertPilot
from clae_sdk.steering import ActorCritic, PPOConfig, train_ppo
from clae_sdk.steering.distill import (
    DISTILL_FILE,
    HeldSteps,
    _objective,
    distill,
    fit_edit,
    thrust_distance,
)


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


def test_the_held_steps_are_every_step_an_edit_flew_for_every_agent_in_order():
    held_env, step_env = velocity_env(), velocity_env()
    step_env.config = dataclasses.replace(step_env.config, action_repeat=1)
    held = HeldSteps(held_env)
    held_env.before_sim_step = held
    edit = held_env.identity.expand(held_env.num_agents, -1).clone()
    edit[:, len(held_env.observation.latents):] = 0.05  # an edit that moves the drones
    held_env.reset(seed=3)
    step_env.reset(seed=3)
    for _ in range(2):  # two decisions: the second starts where the first's hold ended
        held_env.step(edit)
        obs, thrusts = held.take()
        assert obs.shape == (16, 10, 40) and thrusts.shape == (16, 10, 4)
        for step in range(10):  # one simulator step at a time, the same edit
            sim = step_env.sim
            wanted = step_env.behavior.teacher_thrusts(sim.state, sim.obs, step_env.context)
            assert torch.equal(obs[:, step], sim.obs.reshape(16, 40))
            assert torch.equal(thrusts[:, step], wanted.reshape(16, 4))
            step_env.step(edit)
    assert held.steps == []


def test_the_hold_s_thrusts_loss_is_the_mean_over_the_held_steps():
    env = velocity_env()
    env.before_sim_step = held = HeldSteps(env)
    env.reset(seed=1)
    env.step(env.identity.expand(env.num_agents, -1))
    obs, thrusts = held.take()
    torch.manual_seed(0)
    model = ActorCritic(env.obs_dim, env.action_low, env.action_high, start=env.identity,
                        start_concentration=8.0)
    inputs = env.observe()
    dist = model.distribution(inputs)
    params = dist.to_action(dist.deterministic()).detach()
    per_step = thrust_distance(env.observation, obs.transpose(0, 1),
                               params.expand(10, *params.shape), thrusts.transpose(0, 1))
    objective = _objective("thrusts", env.observation, None, obs, thrusts,
                           torch.Generator().manual_seed(0))
    everyone = torch.arange(env.num_agents)
    drawn = torch.stack([objective(everyone, dist).detach() for _ in range(400)])
    held_mean = pytest.approx(float(per_step.mean()), rel=0.04)
    assert float(drawn.mean()) == held_mean  # every held step, not only the decision's
    assert float(per_step[0].mean()) != held_mean  # measured 0.117 against 0.133


def test_the_regression_s_learning_rate_steps_down_to_its_end_in_the_last_episode(
        monkeypatch):
    seen = []

    def regress(model, optimizer, inputs, objective, epochs, generator):
        seen.append(optimizer.param_groups[0]["lr"])
        return 0.0

    monkeypatch.setattr("clae_sdk.steering.distill._regress", regress)
    env = velocity_env()
    model = ActorCritic(env.obs_dim, env.action_low, env.action_high, start=env.identity)
    for end, wanted in ((1e-5, [1e-3, 1e-4, 1e-5]), (None, [1e-3] * 3)):
        seen.clear()
        distill(env, model, episodes=3, iters=2, lr=0.02, epochs=1, loss="thrusts",
                progress=False, actor_lr=1e-3, actor_lr_end=end)
        assert seen == pytest.approx(wanted)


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
    with pytest.raises(ClaeError, match="distill_actor_lr > 0, got 60, 4, 0.02 and 0.0"):
        train_ppo(velocity_env(), dataclasses.replace(cfg, distill_actor_lr=0.0),
                  progress=False)
    with pytest.raises(ClaeError, match=r"distill_actor_lr_end must be > 0 \(or left out\), "
                                        "got 0.0"):
        train_ppo(velocity_env(), dataclasses.replace(cfg, distill_actor_lr_end=0.0),
                  progress=False)
    with pytest.raises(ClaeError, match="distill_loss must be one of edits, thrusts, got 'x'"):
        train_ppo(velocity_env(), dataclasses.replace(cfg, distill_loss="x"), progress=False)
    with pytest.raises(ClaeError, match='distill_hold needs steer.distill_loss = "thrusts", '
                                        "got 'edits'"):
        train_ppo(velocity_env(), dataclasses.replace(cfg, distill_hold=True), progress=False)
