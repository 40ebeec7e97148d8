"""The steering environment: exact base-policy reproduction, reward, layout, resets, resume."""

import io

import pytest
import torch

from clae_sdk.edits import AffineEdit
from clae_sdk.errors import ClaeError
from clae_sdk.intervention import InterventionPoint
from clae_sdk.plugins import get_registry
from clae_sdk.sae import save_sae
from clae_sdk.sim.core import Simulator
from clae_sdk.steering import BatchedEnv, PPOConfig, RestorableEnv, train_ppo
from clae_sdk.steering.build import build_steering_env
from clae_sdk.steering.env import SteeringEnv, SteeringEnvConfig

ENVS, DRONES = 2, 8
LATENTS = [3, 0, 7]
POINT = InterventionPoint("fused")


def make_env(sae, policy, **config):
    settings = {"num_envs": ENVS, "num_drones": DRONES, "seed": 11, "episode_seconds": 0.05,
                **config}
    behavior = get_registry().get("behaviors", "velocity")
    return SteeringEnv(policy, POINT, sae, AffineEdit(), LATENTS, behavior,
                       SteeringEnvConfig(**settings))


def identity(env):
    return env.identity.expand(env.num_agents, -1).clone()


def plain_rollout(policy_fn, steps, seed=11, seconds=0.05):
    """Per step of a plain simulator driven by ``policy_fn``: positions [E, N, 3] reached
    by the step, and the observations [E, N, 40] of the next step (after a reset on done)."""
    sim = Simulator(ENVS, DRONES, "o_random", noise=True, seed=seed, episode_seconds=seconds)
    positions, observations = [], []
    with torch.no_grad():
        for _ in range(steps):
            _, info = sim.step(policy_fn(sim.obs))
            positions.append(sim.state.pos.clone())
            if bool(info["done"].all()):
                sim.reset()
            observations.append(sim.obs.clone())
    return positions, observations


def test_follows_the_protocol(sae, policy):
    env = make_env(sae, policy)
    assert isinstance(env, BatchedEnv) and isinstance(env, RestorableEnv)
    assert env.num_agents == ENVS * DRONES
    assert env.obs_dim == 9 + len(LATENTS) + 2 * len(LATENTS)
    assert torch.equal(env.action_low, torch.tensor([0.5] * 3 + [-0.1] * 3))
    assert torch.equal(env.action_high, torch.tensor([10.0] * 3 + [0.1] * 3))
    assert env.scenario == "o_random"


@pytest.mark.parametrize("splice", ["error_preserving", "reconstruction"])
def test_identity_edit_reproduces_the_unsteered_policy_exactly(sae, policy, splice):
    """error_preserving + identity is the base policy; reconstruction + identity is
    G(D(E(x))). Both bit-identical, across an episode reset (5-step episodes)."""
    env = make_env(sae, policy, splice=splice)
    if splice == "error_preserving":
        reference = policy
    else:
        def reference(obs):
            return POINT.run(policy, lambda x: sae.decode(sae.encode(x)), obs)
    steps = 8
    positions, observations = plain_rollout(reference, steps)
    obs = env.sim.obs
    params = identity(env).reshape(ENVS, DRONES, -1)
    with torch.no_grad():
        assert torch.equal(env.steer_step(obs, params), reference(obs))
        if splice == "reconstruction":  # the SAE really changes the actions
            assert not torch.equal(env.steer_step(obs, params), policy(obs))
        strong = env.action_high.expand_as(params)  # gains 10, offsets 0.1: a real edit
        assert not torch.allclose(env.steer_step(obs, strong), reference(obs), atol=1e-3)
    for t in range(steps):
        _, _, done, info = env.step(identity(env))
        # positions reached by the step (read from the head, also at the episode's end)
        reached = (info["final_obs"] if bool(done.all()) else env.observe())[:, 3:6]
        assert bool(done.all()) == (t == 4)
        assert torch.equal(reached, positions[t].reshape(-1, 3)), f"step {t}"
        assert torch.equal(env.sim.obs, observations[t]), f"step {t}"


def test_reward_is_the_template_with_a_forced_collision(sae, policy):
    env = make_env(sae, policy, episode_seconds=1.0)
    env.step(identity(env))
    pos = env.sim.state.pos.clone()
    pos[0, 1] = pos[0, 0] + torch.tensor([0.05, 0.0, 0.0])  # drones 0 and 1 of env 0 touch
    env.sim.set_state(pos=pos)
    env.sim.observe()
    params = torch.rand(env.num_agents, 6) * (env.action_high - env.action_low) + env.action_low
    _, reward, done, info = env.step(params)
    state = env.sim.state
    c = (state.new_drone_collision.int() + state.new_obstacle_collision.int()).float()
    assert c[0, 0] > 0 and c[0, 1] > 0
    v_star = env.behavior.reference_velocity(state, env.context)
    expected = (2.0 * -(state.vel - v_star).abs().sum(-1) - 2.0 * (c > 0).float() - 50.0 * c)
    assert torch.allclose(reward, expected.reshape(-1), atol=1e-6)
    assert reward[0] < -50 and reward[1] < -50
    assert torch.equal(info["collisions"], c.reshape(-1).int())
    assert not done.any()


def test_observation_layout_is_head_latents_unit_params_env_major(sae, policy):
    env = make_env(sae, policy, episode_seconds=1.0)
    obs = env.reset(seed=4)
    unit_identity = (env.identity - env.action_low) / (env.action_high - env.action_low)
    assert torch.allclose(obs[:, 12:], unit_identity.expand(env.num_agents, -1))
    params = torch.rand(env.num_agents, 6) * (env.action_high - env.action_low) + env.action_low
    params[2] = 100.0  # clamped to the upper bound
    params[5, 0] = float("nan")  # a non-finite row leaves that robot unedited (identity)
    obs, _, _, _ = env.step(params)
    state = env.sim.state
    with torch.no_grad():
        head = env.behavior.head(state, env.context)
        latents = sae.encode(POINT.read(policy, env.sim.obs))[..., LATENTS]
    assert torch.equal(obs[:, :9], head.reshape(-1, 9))
    assert torch.equal(obs[:, 9:12], latents.reshape(-1, 3))
    unit = (params - env.action_low) / (env.action_high - env.action_low)
    assert torch.allclose(obs[:, 12:][[0, 1, 3]], unit[[0, 1, 3]])
    assert torch.allclose(obs[2, 12:], torch.ones(6))
    assert torch.allclose(obs[5, 12:], unit_identity)
    for e in range(ENVS):  # agent a = env * num_drones + robot
        for n in (0, DRONES - 1):
            assert torch.equal(obs[e * DRONES + n, 3:6], state.pos[e, n])


def test_done_at_the_episode_end_then_fresh_episodes(sae, policy):
    env = make_env(sae, policy)  # 5-step episodes
    rewards = []
    for t in range(5):
        obs, reward, done, info = env.step(identity(env))
        rewards.append(reward)
        assert bool(done.all()) == (t == 4) and bool(done.any()) == (t == 4)
        assert torch.equal(info["truncated"], done)
    assert info["final_obs"].shape == (env.num_agents, env.obs_dim)
    assert not torch.equal(info["final_obs"], obs)
    assert torch.allclose(info["episodic_return"], torch.stack(rewards).sum(0))
    assert env.sim.episode == [1, 1] and int(env.sim.state.tick.max()) == 0
    fresh = Simulator(ENVS, DRONES, "o_random", noise=True, seed=11, episode_seconds=0.05)
    fresh.reset()  # episode 1 of the same seed
    assert torch.equal(env.sim.state.starts, fresh.state.starts)
    assert torch.equal(obs[:, 3:6], env.sim.state.pos.reshape(-1, 3))
    unit_identity = (env.identity - env.action_low) / (env.action_high - env.action_low)
    assert torch.allclose(obs[:, 12:], unit_identity.expand(env.num_agents, -1))
    _, _, done, info = env.step(identity(env))
    assert not done.any() and info["episodic_return"].numel() == 0


def test_state_dict_resumes_bit_identically(sae, policy):
    env = make_env(sae, policy)
    gen = torch.Generator().manual_seed(0)
    actions = [torch.rand(env.num_agents, 6, generator=gen) * 9 + 0.5 for _ in range(7)]
    for a in actions[:3]:
        env.step(a)
    buffer = io.BytesIO()
    torch.save(env.state_dict(), buffer)
    other = make_env(sae, policy, seed=99)
    buffer.seek(0)
    other.load_state_dict(torch.load(buffer, map_location="cpu", weights_only=False))
    assert torch.equal(other.observe(), env.observe())
    for a in actions[3:]:  # crosses the episode end at step 5
        one, two = env.step(a), other.step(a)
        for x, y in zip(one[:3], two[:3], strict=True):
            assert torch.equal(x, y)


def test_bad_inputs_are_clear(sae, policy, tmp_path):
    env = make_env(sae, policy)
    with pytest.raises(ValueError, match=r"shape \(16, 6\)"):
        env.step(torch.ones(16, 4))
    save_sae(sae, tmp_path / "sae")
    config = SteeringEnvConfig(num_envs=1, episode_seconds=0.05)
    with pytest.raises(ClaeError, match="--latents: latent index 60 out of range.*d_sae=60"):
        build_steering_env(tmp_path / "sae", [1, 60], config=config)
    with pytest.raises(ClaeError, match="unknown edit form 'nope'; available: affine"):
        build_steering_env(tmp_path / "sae", [1], edit="nope", config=config)
    with pytest.raises(ClaeError, match="unknown behavior 'nope'; available: .*velocity"):
        build_steering_env(tmp_path / "sae", [1], behavior="nope", config=config)
    built = build_steering_env(tmp_path / "sae", [1, 2], config=config)
    assert built.obs_dim == 9 + 2 + 4 and built.num_agents == 8


class Interrupt(Exception):
    pass


def test_ppo_resume_through_the_env_state_is_bit_identical(sae, policy, tmp_path):
    """Training 3 updates equals training 2, dying, and resuming from the checkpoint."""
    cfg = PPOConfig(total_steps=3 * 8 * ENVS * DRONES, num_steps=8, num_minibatches=4,
                    update_epochs=2, checkpoint_every=1, seed=5)
    full = train_ppo(make_env(sae, policy), cfg, tmp_path / "full", progress=False)

    def die(row, model):
        if row["update"] == 1:
            raise Interrupt

    with pytest.raises(Interrupt):
        train_ppo(make_env(sae, policy), cfg, tmp_path / "cut", progress=False, callbacks=[die])
    resumed = train_ppo(make_env(sae, policy, seed=77), cfg, tmp_path / "cut", resume=True,
                        progress=False)
    full_state, resumed_state = full.model.state_dict(), resumed.model.state_dict()
    assert all(torch.equal(full_state[k], resumed_state[k]) for k in full_state)
    strip = [{k: v for k, v in row.items() if k != "sps"} for row in full.history]
    assert strip == [{k: v for k, v in row.items() if k != "sps"} for row in resumed.history]
