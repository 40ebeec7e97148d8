"""A toy batched env for the PPO tests (reach a random target in a box), and a small
steering env on the shipped velocity SAE and latents."""

import torch


def velocity_env(num_envs=2, seconds=1.0):
    """A noise-free velocity steering env of ``num_envs`` worlds and ``seconds`` episodes
    on the shipped SAE and latent set, edits held for 10 steps (the shipped run's)."""
    from clae_sdk.shipping import shipped_dir
    from clae_sdk.steering.build import build_steering_env, probe_latents
    from clae_sdk.steering.env import SteeringEnvConfig

    shipped = shipped_dir("velocity") / "clae"
    config = SteeringEnvConfig(num_envs=num_envs, noise=False, episode_seconds=seconds,
                               splice="error_preserving", action_repeat=10)
    return build_steering_env(shipped / "sae", probe_latents(shipped / "probe.json"),
                              "velocity", "affine", config=config)


class TargetEnv:
    """Each agent sees a target in the unit box and must output it (scaled to the box).

    Reward ``-sum_i |a_i - target_i| / (high_i - low_i)``; episodes last ``horizon`` steps
    with one target each, then auto-reset. Fully restorable (``state_dict``)."""

    def __init__(self, num_agents=64, horizon=4, low=(0.5, -0.1), high=(10.0, 0.1),
                 restorable=True, truncate=False):
        self.num_agents, self.horizon, self.truncate = num_agents, horizon, truncate
        self.action_low = torch.tensor(low)
        self.action_high = torch.tensor(high)
        self.obs_dim = len(low) + 1
        self.gen = torch.Generator().manual_seed(0)
        self.target = torch.zeros(num_agents, len(low))
        self.t = torch.zeros(num_agents, dtype=torch.long)
        if restorable:
            self.state_dict = self._state_dict
            self.load_state_dict = self._load_state_dict

    def _obs(self):
        phase = self.t.float().unsqueeze(1) / self.horizon
        return torch.cat([self.target, phase], 1)

    def reset(self, seed=None):
        if seed is not None:
            self.gen.manual_seed(seed)
        self.target = torch.rand(self.target.shape, generator=self.gen)
        self.t.zero_()
        return self._obs()

    def step(self, actions):
        assert bool((actions >= self.action_low).all() and (actions <= self.action_high).all())
        unit = (actions - self.action_low) / (self.action_high - self.action_low)
        reward = -(unit - self.target).abs().sum(1)
        self.t += 1
        done = self.t >= self.horizon
        final = self._obs()
        fresh = torch.rand(self.target.shape, generator=self.gen)
        self.target = torch.where(done.unsqueeze(1), fresh, self.target)
        self.t = torch.where(done, torch.zeros_like(self.t), self.t)
        if self.truncate:
            return self._obs(), reward, done, {"truncated": done.clone(), "final_obs": final}
        return self._obs(), reward, done

    def _state_dict(self):
        return {"gen": self.gen.get_state(), "target": self.target.clone(), "t": self.t.clone()}

    def _load_state_dict(self, state):
        self.gen.set_state(state["gen"])
        self.target, self.t = state["target"].clone(), state["t"].clone()
