"""Collision detection, responses, episode flags and success."""

import pytest
import torch
from sim_helpers import Fixed

from clae_sdk.sim.collisions import wall_contacts
from clae_sdk.sim.core import Simulator
from clae_sdk.sim.params import CrazyflieParams

HOVER = 2 * CrazyflieParams().hover_u - 1


def hover(sim: Simulator, steps: int) -> list[dict]:
    """Hover for ``steps``; each info also keeps the velocities after its step."""
    infos = []
    for _ in range(steps):
        _, info = sim.step(torch.full((sim.num_envs, sim.num_drones, 4), HOVER))
        infos.append({**info, "vel": sim.state.vel.clone()})
    return infos


def test_drone_drone_collision_counts_once_and_bounces():
    sim = Simulator(1, 2, Fixed([[0, 0, 2], [0.3, 0, 2]]), noise=False)
    sim.set_state(vel=torch.tensor([[[1.0, 0, 0], [-1.0, 0, 0]]]))
    infos = hover(sim, 30)
    hits = torch.stack([i["new_drone_collision"][0] for i in infos])  # [T, N]
    assert hits.sum(0).tolist() == [1, 1]
    step = int(hits[:, 0].nonzero()[0])
    # contact starts when the centre distance drops below 2 arm = 0.0919 m (0.02 m per step)
    assert 0.0919 - 0.02 < 0.3 - 0.02 * (step + 1) <= 0.0919 + 1e-6
    vel = infos[step]["vel"][0]  # exchanged normal components, decayed by 0.5 without noise
    assert torch.allclose(vel[:, 0], torch.tensor([-0.5, 0.5]), atol=1e-3)
    assert sim.state.ep_drone_collisions[0].tolist() == [1, 1]
    assert not bool(sim.state.collision_free[0])


def test_drone_obstacle_collision_redirects_along_normal():
    sim = Simulator(1, 1, Fixed([[0.6, 0, 2]], obstacles=[[1.0, 0.0]]), noise=False)
    sim.set_state(vel=torch.tensor([[[1.0, 0, 0]]]))
    infos = hover(sim, 20)
    hits = torch.stack([i["new_obstacle_collision"][0, 0] for i in infos])
    assert int(hits.sum()) == 1
    step = int(hits.nonzero()[0])
    assert 1.0 - (0.6 + 0.01 * (step + 1)) <= 0.3460 + 1e-6  # xy distance <= arm + r
    assert 1.0 - (0.6 + 0.01 * step) > 0.3460
    vel = infos[step]["vel"][0, 0]  # |v| along the outward normal, decayed by 0.5
    assert torch.allclose(vel[:2], torch.tensor([-0.5, 0.0]), atol=1e-3)
    assert int(sim.state.ep_obstacle_collisions[0, 0]) == 1


def test_wall_contact_is_not_a_collision():
    sim = Simulator(1, 1, Fixed([[4.95, 0, 2]]), noise=False)
    sim.set_state(vel=torch.tensor([[[2.0, 0, 0]]]))
    infos = hover(sim, 10)
    hits = torch.stack([i["new_wall_contact"][0, 0] for i in infos])
    assert int(hits.sum()) == 1
    vel = infos[int(hits.nonzero()[0])]["vel"][0, 0]
    # noise off: speed 0.5 |v| = 1 m/s along unit(inward normal, -0.75)
    assert torch.allclose(vel, torch.tensor([-0.8, 0.0, -0.6]), atol=1e-2)
    assert bool(sim.state.collision_free[0]) and int(sim.state.ep_wall_contacts[0, 0]) == 1


@pytest.mark.parametrize(("start", "vel"), [
    ([4.95, 0, 2], [2.0, 0, 0]), ([-4.95, 0, 2], [-2.0, 0, 0]),
    ([0, 4.95, 2], [0, 2.0, 0]), ([0, -4.95, 2], [0, -2.0, 0]),
    ([0, 0, 9.95], [0, 0, 2.0])], ids=["+x", "-x", "+y", "-y", "ceiling"])
def test_every_wall_and_the_ceiling_register_a_contact(start, vel):
    sim = Simulator(1, 1, Fixed([start]), noise=False)
    sim.set_state(vel=torch.tensor([[vel]]))
    infos = hover(sim, 10)
    assert int(sum(i["new_wall_contact"][0, 0] for i in infos)) == 1
    assert int(sim.state.ep_wall_contacts[0, 0]) == 1


def test_wall_contacts_at_the_bound_itself_and_not_inside():
    low, high = torch.tensor([-5.0, -5.0, 0.0]), torch.tensor([5.0, 5.0, 10.0])
    # [3, E] positions: exactly on each x/y bound and the ceiling, then just inside each
    pos = torch.tensor([[-5.0, 5.0, 0.0, 0.0, 0.0, -4.999, 4.999, 0.0, 0.0, 0.0],
                        [0.0, 0.0, -5.0, 5.0, 0.0, 0.0, 0.0, -4.999, 4.999, 0.0],
                        [2.0, 2.0, 2.0, 2.0, 10.0, 2.0, 2.0, 2.0, 2.0, 9.999]])
    hit = wall_contacts(pos, low.view(3, 1), high.view(3, 1))
    assert hit.tolist() == [True] * 5 + [False] * 5
    assert not bool(wall_contacts(torch.tensor([[0.0], [0.0], [0.0]]), low.view(3, 1),
                                  high.view(3, 1)))  # the floor is not a wall


def test_floor_landing_stops_the_drone_once():
    sim = Simulator(1, 1, Fixed([[0, 0, 0.3]]), noise=False)
    sim.set_state(motor=torch.zeros(1, 1, 4))
    infos = [sim.step(-torch.ones(1, 1, 4))[1] for _ in range(60)]
    assert int(sum(i["new_floor_contact"][0, 0] for i in infos)) == 1
    state = sim.state
    assert bool(state.on_floor[0, 0]) and 0 <= float(state.pos[0, 0, 2]) <= 0.05
    assert float(state.vel.norm()) < 1e-6 and float(state.omega.norm()) < 1e-6
    assert bool(state.collision_free[0])


def test_success_needs_goal_and_no_collision():
    starts = [[0, 0, 2], [2, 0, 2]]
    sim = Simulator(2, 2, Fixed(starts, goals=[[0.5, 0, 2], [2, 1.0, 2]]), noise=False,
                    episode_seconds=0.2)
    sim.set_state(pos=torch.tensor([[[0, 0, 2], [2, 0, 2]], [[0, 0, 2], [0.05, 0, 2]]]))
    infos = hover(sim, sim.config.episode_steps)
    assert bool(infos[-1]["done"].all()) and not bool(infos[-2]["done"].any())
    out = sim.outcomes()
    assert out.collision_free.tolist() == [True, False]
    assert out.success.tolist() == [[True, False], [False, False]]  # 0.5 m and 1.0 m away
