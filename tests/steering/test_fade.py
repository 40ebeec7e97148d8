"""The edit faded out near cylinders: its weight, the env and evaluation flying it, and
the run record that carries it."""

import dataclasses

import pytest
import torch

from clae_sdk.edits import AffineEdit
from clae_sdk.errors import ClaeError
from clae_sdk.intervention import InterventionPoint
from clae_sdk.sim.observations import SDF_CENTER
from clae_sdk.steering import ActorCritic
from clae_sdk.steering.build import steer_record
from clae_sdk.steering.env import SteeringEnv, SteeringEnvConfig
from clae_sdk.steering.fade import EditFade, fade_from_record
from clae_sdk.steering.methods import ClosedLoopMethod

LATENTS = [3, 0, 7]
POINT = InterventionPoint("fused")


def test_the_weight_falls_from_the_whole_edit_far_out_to_none_near_a_cylinder():
    fade = EditFade(0.2, 0.5)
    obs = torch.zeros(5, 40)
    obs[:, SDF_CENTER] = torch.tensor([0.1, 0.2, 0.35, 0.5, 2.0])
    assert torch.allclose(fade.weight(obs)[:, 0], torch.tensor([0.0, 0.0, 0.5, 1.0, 1.0]))
    identity, params = torch.tensor([1.0, 0.0]), torch.tensor([3.0, -2.0]).expand(5, 2)
    flown = fade.apply(params, identity, obs)
    assert torch.equal(flown[0], identity) and torch.equal(flown[4], params[4])
    assert torch.allclose(flown[2], torch.tensor([2.0, -1.0]))


def test_bad_fades_are_refused_and_zero_is_none():
    assert EditFade.from_settings(0.0, 0.0) is None
    for near, far in ((0.5, 0.2), (0.3, 0.3), (-0.1, 0.2), (0.2, 0.0)):
        with pytest.raises(ClaeError, match="0 <= fade_near < fade_far"):
            EditFade.from_settings(near, far)
    assert fade_from_record({"fade": [0.2, 0.5]}, "x.json") == EditFade(0.2, 0.5)
    assert fade_from_record({}, "x.json") is None
    with pytest.raises(ClaeError, match=r"x.json: field .fade. is \[0.2\]; accepted: \[near"):
        fade_from_record({"fade": [0.2]}, "x.json")


def _env(sae, policy, velocity, fade=(0.0, 0.0)):
    return SteeringEnv(policy, POINT, sae, AffineEdit(), LATENTS, velocity,
                       SteeringEnvConfig(num_envs=2, noise=False, seed=5, episode_seconds=0.3,
                                         splice="error_preserving", fade_near=fade[0],
                                         fade_far=fade[1]))


def test_the_env_flies_the_base_policy_near_a_cylinder_and_the_edit_further_out(
        sae, policy, velocity):
    plain = _env(sae, policy, velocity)
    plain.reset(seed=5)
    obs = plain.sim.obs
    d = obs[..., SDF_CENTER]
    near, far = 0.8, 1.5  # the starts are 0.7, 1.11, 1.7 and 1.94 m from a cylinder
    faded = _env(sae, policy, velocity, (near, far))
    faded.reset(seed=5)
    assert torch.equal(faded.sim.obs, obs)
    torch.manual_seed(1)
    params = plain.action_low + torch.rand(plain.num_agents, plain.num_params) * (
        plain.action_high - plain.action_low)
    params = params.reshape(2, 8, -1)
    edited = plain.steer_step(obs, params)
    base = plain.steer_step(obs, plain.observation.identity.expand_as(params))
    flown = faded.steer_step(obs, params)
    inside, outside = d <= near, d >= far
    assert inside.any() and outside.any() and not torch.allclose(edited, base)
    assert torch.allclose(flown[inside], base[inside], atol=1e-6)
    assert torch.allclose(flown[outside], edited[outside], atol=1e-6)
    between = ~inside & ~outside
    assert not torch.allclose(flown[between], edited[between])
    # the run records the fade, and the evaluation of its policy flies it as the env does
    assert steer_record(faded, "sae", "affine", "base")["fade"] == [near, far]
    assert "fade" not in steer_record(plain, "sae", "affine", "base")
    actor = ActorCritic(faded.obs_dim, faded.action_low, faded.action_high, "beta")
    method = ClosedLoopMethod("clae", actor, policy, POINT, AffineEdit(), faded.target,
                              velocity, fade=EditFade(near, far))
    method.start(faded.sim, velocity, faded.context)
    got = method.actions(faded.sim.obs, faded.sim.state, faded.context)
    assert torch.equal(got, faded.steer_step(obs, method.held))
    assert method.config()["fade"] == [near, far]
    unfaded = dataclasses.replace(method.observation, fade=None)
    assert not torch.allclose(got, unfaded.thrusts(obs, method.held))


def test_the_distillation_fits_the_teacher_where_the_fade_takes_the_edit_away():
    from steering_helpers import velocity_env

    from clae_sdk.steering.distill import distill, thrust_distance

    plain, faded = velocity_env(), velocity_env()
    faded.observation = dataclasses.replace(faded.observation, fade=EditFade(8.0, 9.0))
    faded.reset(seed=0)
    assert float(faded.observation.fade.weight(faded.sim.obs).max()) == 0.0  # no edit flown

    def distance(model):  # the policy's own edits against the teacher, on plain flight
        obs, total = plain.reset(seed=0), 0.0
        for _ in range(plain.episode_steps // plain.config.action_repeat):
            sim = plain.sim
            thrusts = plain.behavior.teacher_thrusts(sim.state, sim.obs, plain.context)
            action = model.act(obs)
            total += float(thrust_distance(plain.observation, sim.obs,
                                           action.reshape(*sim.obs.shape[:-1], -1),
                                           thrusts).mean())
            obs = plain.step(action)[0]
        return total

    torch.manual_seed(0)
    model = ActorCritic(faded.obs_dim, faded.action_low, faded.action_high,
                        start=faded.identity, start_concentration=8.0)
    before = distance(model)
    distill(faded, model, episodes=2, iters=30, lr=0.02, epochs=100, loss="thrusts", seed=0,
            progress=False)
    # measured 2.71 -> 1.58; fitted through the fade the policy would stay at 2.71
    assert distance(model) < 0.7 * before
