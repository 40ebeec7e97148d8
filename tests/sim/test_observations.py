"""Observation layout, SDF values and neighbour selection against hand-computed cases."""

import math

import torch
from sim_helpers import Fixed

from clae_sdk.sim.core import Simulator
from clae_sdk.sim.neighbors import neighbor_order
from clae_sdk.sim.sdf import grid_offsets, sdf_grid


def test_sdf_grid_matches_hand_values():
    # one drone at (1, 0); obstacles of radius 0.3 at (0, 0) and (3, 0); batch-last [N, O, E]
    dx = torch.tensor([[[1.0], [-2.0]]])
    dy = torch.tensor([[[0.0], [0.0]]])
    sdf = sdf_grid(dx, dy, grid_offsets(0.1), 0.3)[:, 0, 0]
    points = [(1 + ox, oy) for ox in (-0.1, 0, 0.1) for oy in (-0.1, 0, 0.1)]  # x outer
    expected = [min(math.hypot(x, y), math.hypot(x - 3, y)) - 0.3 for x, y in points]
    assert torch.allclose(sdf, torch.tensor(expected), atol=1e-6)
    assert math.isclose(float(sdf[4]), 0.7, abs_tol=1e-6)  # centre
    assert math.isclose(float(sdf[1]), 0.6, abs_tol=1e-6)  # (-0.1, 0)


def test_observation_layout():
    starts = [[1.0, 0.0, 2.0], [3.0, 1.0, 2.5]]
    goals = [[0.0, 0.0, 1.0], [3.0, 3.0, 2.0]]
    sim = Simulator(1, 2, Fixed(starts, goals, obstacles=[[0.0, 0.0]]), noise=False)
    obs = sim.obs[0]
    assert obs.shape == (2, 40)
    assert torch.allclose(obs[0, 0:3], torch.tensor([1.0, 0.0, 1.0]))  # p - g
    assert torch.allclose(obs[0, 3:6], torch.zeros(3))  # v
    yaw = math.atan2(-0.0, -1.0)  # starts face the origin
    rot = torch.tensor([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0],
                        [0, 0, 1]])
    assert torch.allclose(obs[0, 6:15], rot.flatten(), atol=1e-6)  # R row-major
    assert torch.allclose(obs[0, 15:18], torch.zeros(3))  # omega
    assert float(obs[0, 18]) == 2.0  # z
    assert torch.allclose(obs[0, 19:25], torch.tensor([2.0, 1.0, 0.5, 0, 0, 0]))  # neighbour
    assert torch.all(obs[0, 25:31] == 0)  # no second neighbour
    assert math.isclose(float(obs[0, 35]), 0.7, abs_tol=1e-6)  # SDF centre


def test_neighbour_order_uses_closing_velocity():
    # drone 0 at the origin; 1 at x=1 receding at 2 m/s; 2 at y=1.5 closing at 1 m/s;
    # 3 at x=-2 at rest. Keys |dp| + dp.dv/|dp|: 1 -> 3.0, 2 -> 0.5, 3 -> 2.0
    starts = [[0, 0, 2], [1, 0, 2], [0, 1.5, 2], [-2, 0, 2]]
    sim = Simulator(1, 4, Fixed(starts), noise=False)
    sim.set_state(vel=torch.tensor([[[0, 0, 0], [2, 0, 0], [0, -1, 0], [0, 0, 0]]]))
    obs = sim.observe()[0, 0]
    assert torch.allclose(obs[19:25], torch.tensor([0, 1.5, 0, 0, -1, 0]))
    assert torch.allclose(obs[25:31], torch.tensor([-2.0, 0, 0, 0, 0, 0]))


def test_neighbour_distance_floor_and_clipping():
    pos = torch.tensor([[0.0, 0.0, 0.0], [0.001, 0.0, 0.0], [12.0, 0.0, 0.0]]).T  # [3, N]
    vel = torch.tensor([[0.0, 0.0, 0.0], [-0.05, 0.0, 0.0], [8.0, 0.0, 0.0]]).T
    dp = (pos.unsqueeze(1) - pos.unsqueeze(2)).unsqueeze(-1)  # [3, N, N, E=1]
    dv = (vel.unsqueeze(1) - vel.unsqueeze(2)).unsqueeze(-1)
    dist = (dp * dp).sum(0).sqrt()
    eye = torch.eye(3, dtype=torch.bool).unsqueeze(-1)
    # pair (0, 1): key = max(0.001, 0.01) + (1 * -0.05) = -0.04 -> drone 1 ranks first
    order = neighbor_order(dp, dist, dv, eye, 2)
    assert order[0, :, 0].tolist() == [1, 2]
    sim = Simulator(1, 3, Fixed([[0, 0, 2], [0.5, 0, 2], [-4.9, 4.9, 2]]), noise=False)
    sim.set_state(pos=torch.tensor([[[4.9, -4.9, 2], [0.5, 0, 2], [-4.9, 4.9, 2]]]),
                  vel=torch.tensor([[[0, 0, 0], [0, 0, 0], [-7.0, 0, 0]]]))
    far = sim.observe()[0, 0, 25:31]  # second neighbour: dp = (-9.8, 9.8, 0), dv = (-7, 0, 0)
    assert torch.allclose(far, torch.tensor([-9.8, 9.8, 0, -6.0, 0, 0]), atol=1e-5)
    sim.set_state(pos=torch.tensor([[[-5, -5, 2], [0.5, 0, 2], [5.0, 5.0, 2]]]))
    assert torch.allclose(sim.observe()[0, 0, 25:28], torch.tensor([10.0, 10.0, 0.0]))
