"""Step 4 worlds x 8 drones (32 sub-environments) through the Gymnasium vector API.

    python examples/sim_gym_vector.py
"""

import numpy as np

from clae_sdk.sim.gym_vector_env import SwarmVectorEnv


def main() -> None:
    envs = SwarmVectorEnv(num_worlds=4, num_drones=8, noise=True, seed=0, episode_seconds=1.0)
    observations, infos = envs.reset(seed=0)
    envs.action_space.seed(0)
    returns = np.zeros(envs.num_envs)
    for _ in range(150):  # past one 1 s episode: NEXT_STEP autoreset starts the next
        actions = envs.action_space.sample()
        observations, rewards, terminations, truncations, infos = envs.step(actions)
        returns += rewards
        if truncations.any():
            print(f"{int(truncations.sum())} sub-envs truncated; mean return "
                  f"{returns[truncations].mean():.3f}")
            returns[truncations] = 0.0
    print("observations:", observations.shape, "episodes per world:", envs.sim.episode)
    envs.close()


if __name__ == "__main__":
    main()
