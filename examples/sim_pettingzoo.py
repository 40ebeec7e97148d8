"""Fly one simulated swarm through the PettingZoo parallel API with hover actions.

    python examples/sim_pettingzoo.py
"""

import numpy as np

from clae_sdk.sim.params import CrazyflieParams
from clae_sdk.sim.pettingzoo_env import SwarmParallelEnv


def main() -> None:
    env = SwarmParallelEnv("o_random", num_drones=8, noise=False, episode_seconds=2.0)
    observations, infos = env.reset(seed=0)
    hover = np.full(4, 2 * CrazyflieParams().hover_u - 1, dtype=np.float32)
    total = dict.fromkeys(env.possible_agents, 0.0)
    while env.agents:
        actions = {agent: hover for agent in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)
        for agent, reward in rewards.items():
            total[agent] += reward
    print("return per agent:", {agent: round(value, 3) for agent, value in total.items()})
    print("goal distance of cf0 (m):", float(np.linalg.norm(observations["cf0"][0:3])))


if __name__ == "__main__":
    main()
