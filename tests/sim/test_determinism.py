"""Seeds: identical trajectories and worlds for the same seed, different for another."""

import torch

from clae_sdk.sim.core import Simulator


def trajectory(seed: int, steps: int = 60) -> list[torch.Tensor]:
    sim = Simulator(3, 8, "o_random", noise=True, seed=seed)
    gen = torch.Generator().manual_seed(7)
    out = [sim.obs.clone()]
    for _ in range(steps):
        obs, _ = sim.step(2 * torch.rand(3, 8, 4, generator=gen) - 1)
        out += [obs.clone(), sim.state.pos.clone(), sim.state.omega.clone()]
    return out


def test_same_seed_is_bit_identical_and_other_seed_differs():
    a, b, c = trajectory(11), trajectory(11), trajectory(12)
    assert all(torch.equal(x, y) for x, y in zip(a, b, strict=True))
    assert not torch.equal(a[-2], c[-2])


def test_world_of_an_env_depends_only_on_seed_episode_and_index():
    small = Simulator(2, 8, "o_random", noise=False, seed=5)
    large = Simulator(5, 8, "o_random", noise=False, seed=5)
    assert torch.equal(small.world.obstacles[1], large.world.obstacles[1])
    assert torch.equal(small.world.goals, large.world.goals[:2])
    first = small.world.obstacles.clone()
    small.reset()  # next episode
    assert not torch.equal(first, small.world.obstacles)
    small.reset(seed=5)  # back to episode 0
    assert torch.equal(first, small.world.obstacles)


def test_partial_reset_touches_only_those_envs():
    sim = Simulator(3, 8, "o_random", noise=False, seed=1)
    for _ in range(5):
        sim.step(torch.zeros(3, 8, 4))
    before = sim.state.pos.clone()
    sim.reset(env_ids=[1])
    after = sim.state
    assert torch.equal(after.pos[[0, 2]], before[[0, 2]])
    assert torch.equal(after.pos[1], after.starts[1])
    assert after.tick.tolist() == [5, 0, 5] and sim.episode == [0, 1, 0]
