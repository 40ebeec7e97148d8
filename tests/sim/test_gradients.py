"""Gradients through the simulator: finite from a drone at rest on the floor, through the
drone-drone distances (a drone's zero distance to itself) and every physics substep."""

import torch

from clae_sdk.sim.core import Simulator
from clae_sdk.sim.vec import sqrt


def test_sqrt_has_the_values_of_torch_sqrt_and_a_zero_gradient_at_zero():
    x = torch.tensor([0.0, 1e-30, 2.25, 4.0, 0.0], requires_grad=True)
    root = sqrt(x)
    assert torch.equal(root.detach(), x.detach().sqrt())
    root.sum().backward()
    assert x.grad[0] == 0 and x.grad[-1] == 0
    assert torch.allclose(x.grad[2:4], torch.tensor([1 / 3, 0.25]))
    assert torch.isfinite(x.grad).all()
    with torch.no_grad():
        assert torch.equal(sqrt(x), x.sqrt())


def test_a_rollout_from_rest_has_finite_nonzero_gradients_for_its_actions():
    sim = Simulator(2, 8, "o_random", noise=False, seed=3)
    assert float(sim.state.vel.abs().max()) == 0.0  # at rest on the floor
    actions = torch.full((30, 2, 8, 4), 0.2, requires_grad=True)
    for step in actions:
        sim.step(step)
    height = sim.state.pos[..., 2].sum()
    height.backward()
    grad = actions.grad
    assert torch.isfinite(grad).all()
    # more thrust, earlier, lifts every drone higher
    assert (grad[:20].sum(-1) > 0).all()


def test_sqrt_of_an_input_without_gradient_is_the_plain_root():
    x = torch.tensor([0.0, 4.0])
    assert sqrt(x).grad_fn is None and torch.equal(sqrt(x), x.sqrt())
