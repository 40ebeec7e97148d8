"""The proximity penalty: hand-computed gaps to teammates and obstacles, and its gradient."""

import pytest
import torch

from clae_sdk.sim.core import Simulator

MARGIN = 0.1


def _sim_with(pos, obstacles=None):
    """One env of two drones at ``pos`` [2, 3], every obstacle far away unless given."""
    sim = Simulator(1, 2, "o_random", noise=False, seed=0)
    far = torch.full_like(sim.state.obstacles, 50.0)
    if obstacles is not None:
        far[0, : len(obstacles)] = torch.as_tensor(obstacles)
    sim.set_state(pos=pos.unsqueeze(0), obstacles=far)
    return sim


def test_penalty_is_the_squared_shortfall_of_each_gap_under_the_margin():
    sim = Simulator(1, 2, "o_random", noise=False, seed=0)
    arm, radius = sim.params.arm, sim.batch.obstacle_radius
    pos = torch.tensor([[0.0, 0.0, 1.0], [2 * arm + 0.05, 0.0, 1.0]])
    # one teammate gap of 0.05: (0.05 / 0.1)^2 = 0.25 for each drone
    assert torch.allclose(_sim_with(pos).proximity_penalty(MARGIN), torch.tensor([[0.25, 0.25]]))
    # an obstacle 0.025 beyond drone 0's contact distance (xy): + (0.075 / 0.1)^2
    obstacle = [[-(arm + radius + 0.025), 0.0]]  # on the far side from drone 1
    near = _sim_with(pos, obstacle).proximity_penalty(MARGIN)
    assert torch.allclose(near, torch.tensor([[0.25 + 0.5625, 0.25]]))
    apart = torch.tensor([[0.0, 0.0, 1.0], [2 * arm + MARGIN, 0.0, 3.0]])
    assert torch.equal(_sim_with(apart).proximity_penalty(MARGIN), torch.zeros(1, 2))


def test_its_gradient_pushes_the_drones_apart():
    sim = Simulator(1, 2, "o_random", noise=False, seed=0)
    arm = sim.params.arm
    pos = torch.tensor([[0.0, 0.0, 1.0], [2 * arm + 0.05, 0.0, 1.0]], requires_grad=True)
    _sim_with(pos).proximity_penalty(MARGIN).sum().backward()
    assert pos.grad[0, 0] > 0 and pos.grad[1, 0] < 0  # moving closer costs more
    assert torch.isfinite(pos.grad).all()


def test_lookahead_reads_the_gaps_of_the_drones_moved_on_by_their_velocity():
    sim = Simulator(1, 2, "o_random", noise=False, seed=0)
    arm = sim.params.arm
    pos = torch.tensor([[0.0, 0.0, 1.0], [2 * arm + 0.3, 0.0, 1.0]])  # far apart now
    closing = torch.tensor([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])  # 2 m/s towards each other
    sim = _sim_with(pos)
    sim.set_state(vel=closing.unsqueeze(0))
    assert torch.equal(sim.proximity_penalty(MARGIN), torch.zeros(1, 2))
    # 0.1 s ahead the gap is 0.3 - 0.2 = 0.1: at the margin; 0.125 s ahead 0.05: (0.5)^2
    assert torch.allclose(sim.proximity_penalty(MARGIN, 0.1), torch.zeros(1, 2), atol=1e-6)
    assert torch.allclose(sim.proximity_penalty(MARGIN, 0.125), torch.tensor([[0.25, 0.25]]))
    sim.set_state(vel=torch.tensor([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]).unsqueeze(0))
    assert torch.equal(sim.proximity_penalty(MARGIN, 0.125), torch.zeros(1, 2))  # alongside
    with pytest.raises(ValueError, match="lookahead must be >= 0"):
        sim.proximity_penalty(MARGIN, -0.1)


def test_margin_must_be_positive():
    with pytest.raises(ValueError, match="margin must be > 0"):
        Simulator(1, 2, "o_random", noise=False, seed=0).proximity_penalty(0.0)
