"""PettingZoo and Gymnasium views of the simulator."""

import numpy as np
from pettingzoo.test import parallel_api_test, parallel_seed_test

from clae_sdk.sim.gym_vector_env import SwarmVectorEnv
from clae_sdk.sim.pettingzoo_env import SwarmParallelEnv


def test_pettingzoo_parallel_api():
    env = SwarmParallelEnv("o_random", noise=True, seed=0)
    assert env.possible_agents == [f"cf{i}" for i in range(8)]
    parallel_api_test(env, num_cycles=40)


def test_pettingzoo_seed_reproducibility():
    parallel_seed_test(lambda: SwarmParallelEnv("o_random", noise=True, max_cycles=30),
                       num_cycles=30)


def test_pettingzoo_episode_truncates_after_episode_length():
    env = SwarmParallelEnv("o_random", noise=False, episode_seconds=0.05)
    obs, _ = env.reset(seed=1)
    assert obs["cf0"].shape == (40,) and obs["cf0"].dtype == np.float32
    for _ in range(5):
        obs, rew, term, trunc, info = env.step({a: np.zeros(4) for a in env.agents})
    assert all(trunc.values()) and not any(term.values()) and env.agents == []


def test_gym_vector_env_one_sub_env_per_drone_with_next_step_autoreset():
    env = SwarmVectorEnv(num_worlds=2, num_drones=8, noise=False, episode_seconds=0.03)
    obs, _ = env.reset(seed=0)
    assert env.num_envs == 16 and obs.shape == (16, 40)
    assert env.single_action_space.shape == (4,) and env.action_space.shape == (16, 4)
    actions = env.action_space.sample()
    for _ in range(3):
        obs, rew, term, trunc, _ = env.step(actions)
        assert obs.shape == (16, 40) and rew.shape == (16,) and not term.any()
    assert trunc.all()
    obs, rew, term, trunc, _ = env.step(actions)  # the reset step
    assert not trunc.any() and np.all(rew == 0)
    assert np.allclose(obs[:, 3:6], 0)  # at rest again
    assert env.sim.episode == [1, 1]
