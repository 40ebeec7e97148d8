"""CBF safety filter: constraint rows, exact QP solution, safety on random states."""

import pytest
import torch
from clae_velocity.cbf import (
    CBFConfig,
    constraints,
    robot_rows,
    safety_filter,
    solve,
    toward_zero,
)

RADIUS = 0.3
CFG = CBFConfig()


def _random_safe_states(envs=24, robots=8, seed=0):
    """Positions outside every margin, 12 cylinders on the 1 m grid, random references."""
    g = torch.Generator().manual_seed(seed)
    centres = torch.stack(torch.meshgrid(torch.arange(8.0) - 3.5, torch.arange(8.0) - 3.5,
                                         indexing="ij"), -1).reshape(-1, 2)
    obstacles = torch.stack([centres[torch.randperm(64, generator=g)[:12]] for _ in range(envs)])
    pos = torch.zeros(envs, robots, 3)
    for e in range(envs):
        placed = []
        while len(placed) < robots:
            xy, z = torch.rand(2, generator=g) * 9 - 4.5, torch.rand(1, generator=g) * 3 + 0.6
            p = torch.cat([xy, z])
            near_obstacle = ((p[:2] - obstacles[e]).norm(dim=-1) < RADIUS + CFG.robot_radius + 0.01)
            near_robot = any((p - q).norm() < CFG.safety_distance + 0.01 for q in placed)
            if not near_obstacle.any() and not near_robot:
                placed.append(p)
        pos[e] = torch.stack(placed)
    u_ref = 0.9 * torch.randn(envs, robots, 3, generator=g)
    return pos, obstacles, u_ref


def test_no_binding_constraint_returns_the_reference():
    pos = torch.tensor([[[0.0, 0.0, 2.0], [3.0, 3.0, 2.0]]])
    obstacles = torch.tensor([[[2.0, -2.0]]])
    u_ref = torch.tensor([[[0.3, -0.2, 0.1], [-0.4, 0.5, 0.0]]])
    sol = solve(u_ref, constraints(pos, obstacles, RADIUS, CFG))
    assert torch.equal(sol.u, u_ref)
    assert sol.certified.all() and (sol.lam == 0).all()


def test_single_cylinder_matches_the_closed_form():
    cfg = CBFConfig(max_speed_xy=10.0, max_speed_z=10.0)
    pos = torch.tensor([[[0.8, 0.1, 2.0]]])
    obstacles = torch.tensor([[[0.0, 0.0]]])
    u_ref = torch.tensor([[[-0.9, 0.2, 0.3]]])
    rel = pos[0, 0, :2] - obstacles[0, 0]
    a = torch.cat([-2 * rel, torch.zeros(1)])
    b = cfg.gamma_obstacle * (rel.pow(2).sum() - (RADIUS + cfg.robot_radius) ** 2)
    expected = u_ref[0, 0] - torch.clamp((a @ u_ref[0, 0] - b) / (a @ a), min=0) * a
    assert float(a @ u_ref[0, 0]) > float(b)  # the row binds
    u = safety_filter(u_ref, pos, obstacles, RADIUS, cfg)
    assert torch.allclose(u[0, 0], expected, atol=1e-6)
    assert float(a @ u[0, 0]) == pytest.approx(float(b), abs=1e-5)


def test_floor_row_and_speed_bound_clip_the_box():
    pos = torch.tensor([[[0.0, 0.0, CFG.floor_margin + 0.2]]])
    u_ref = torch.tensor([[[5.0, -0.3, -1.0]]])
    u = safety_filter(u_ref, pos, torch.zeros(1, 0, 2), RADIUS, CFG)
    expected = torch.tensor([CFG.max_speed_xy, -0.3, -CFG.gamma_wall * 0.2])
    assert torch.allclose(u[0, 0], expected, atol=1e-6)


def test_random_states_satisfy_every_constraint():
    pos, obstacles, u_ref = _random_safe_states()
    full = constraints(pos, obstacles, RADIUS, CFG, max_rows=0)  # every row, none dropped
    sol = solve(u_ref, constraints(pos, obstacles, RADIUS, CFG))
    assert sol.certified.all()
    assert float(full.violation(sol.u).max()) <= 1e-4
    assert float(full.violation(u_ref).max()) > 0.1  # the test does exercise the filter
    everything = solve(u_ref, full)  # dropping implied rows does not change the optimum
    assert torch.allclose(everything.u, sol.u, atol=1e-5)


def test_solution_satisfies_the_kkt_conditions():
    pos, obstacles, u_ref = _random_safe_states(seed=1)
    c = constraints(pos, obstacles, RADIUS, CFG)
    sol = solve(u_ref, c)
    a, b = c.as_rows()
    residual = sol.u - u_ref + (a * sol.lam.unsqueeze(-1)).sum(-2)
    slack = b - (a * sol.u.unsqueeze(-2)).sum(-1)
    assert (sol.lam >= 0).all()
    assert float(residual.abs().max()) <= 1e-4  # stationarity
    assert float((sol.lam * slack).abs().max()) <= 1e-4  # complementary slackness
    assert (sol.lam > 0).sum() > 20  # many active rows


def test_each_robot_takes_half_of_the_pair_constraint():
    pos = torch.tensor([[[0.0, 0.0, 2.0], [0.6, 0.0, 2.0]]])
    u_ref = torch.tensor([[[0.8, 0.0, 0.0], [-0.8, 0.0, 0.0]]])
    a, b = robot_rows(pos, CFG)
    h = 0.6**2 - CFG.safety_distance**2
    assert float(b[0, 0, 1]) == pytest.approx(0.5 * CFG.gamma_robot * h)
    u = safety_filter(u_ref, pos, torch.zeros(1, 0, 2), RADIUS, CFG)
    dp = pos[0, 0] - pos[0, 1]
    pair = float(-2 * dp @ (u[0, 0] - u[0, 1]))
    assert pair == pytest.approx(CFG.gamma_robot * h, abs=1e-5)  # the full pair row binds
    assert torch.allclose(u[0, 0], -u[0, 1], atol=1e-6)  # symmetric shares


def test_inside_a_margin_the_robot_is_sent_out_at_bounded_speed():
    pos = torch.tensor([[[0.37, 0.0, 2.0]]])  # inside r + r_d = 0.4 of the cylinder axis
    u = safety_filter(torch.tensor([[[-0.5, 0.0, 0.0]]]), pos, torch.zeros(1, 1, 2), RADIUS, CFG)
    assert torch.isfinite(u).all()
    assert 0.0 < float(u[0, 0, 0]) <= CFG.escape_speed + 1e-6


def test_fallback_scales_toward_zero_until_safe():
    a = torch.tensor([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    b = torch.tensor([[0.5, 2.0]])
    u = toward_zero(torch.tensor([[1.0, 1.0, 1.0]]), a, b)
    assert torch.allclose(u, torch.tensor([[0.5, 0.5, 0.5]]))
