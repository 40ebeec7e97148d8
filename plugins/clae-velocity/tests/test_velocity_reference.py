"""Reference drawing: reproducibility, endpoints, timing, waypoint offsets, candidate choice."""

from dataclasses import replace

import pytest
import torch
from clae_velocity.minsnap import minimum_snap
from clae_velocity.reference import (
    ReferenceConfig,
    candidate_waypoints,
    clearance,
    plan_world,
    segment_durations,
)

from clae_sdk.sim.core import Simulator

CFG = ReferenceConfig()


@pytest.fixture(scope="module")
def world():
    return Simulator(6, 8, "o_random", noise=False, seed=11).world


def _plan(world, seed, cfg=CFG):
    return plan_world(world, cfg, torch.Generator().manual_seed(seed))


def test_reproducible_from_the_seed_and_different_for_another(world):
    a, b, c = _plan(world, 3), _plan(world, 3), _plan(world, 4)
    assert torch.equal(a.trajectory.coeffs, b.trajectory.coeffs)
    assert torch.equal(a.waypoints, b.waypoints) and torch.equal(a.speed, b.speed)
    assert not torch.allclose(a.waypoints, c.waypoints)
    assert not torch.allclose(a.speed, c.speed)


def test_trajectories_go_from_start_to_goal_in_time(world):
    plan = _plan(world, 0)
    traj = plan.trajectory
    assert torch.allclose(traj.position(torch.zeros(())), world.starts, atol=1e-5)
    assert torch.allclose(traj.position(traj.end_time), world.goals, atol=1e-4)
    assert float(traj.end_time.max()) <= CFG.max_duration + 1e-4
    low, high = CFG.speed_range
    capped = traj.end_time >= CFG.max_duration - 1e-3
    assert (plan.speed >= low - 1e-4).all()
    assert (plan.speed[~capped] <= high + 1e-4).all()  # faster only where the time is capped
    assert plan.speed.std() > 0.05  # the nominal speed varies between robots


def test_waypoints_are_offset_sideways_within_bounds(world):
    g = torch.Generator().manual_seed(5)
    chains = candidate_waypoints(world.starts, world.goals, CFG, g)  # [E, N, C, W + 2, 3]
    assert chains.shape == (6, 8, CFG.candidates, CFG.num_waypoints + 2, 3)
    start, goal = world.starts[:, :, None, None, :], world.goals[:, :, None, None, :]
    mid = chains[:, :, :, 1:-1]
    d = (goal - start)[..., :2]
    flat = d.norm(dim=-1)
    side = (mid[..., :2] - start[..., :2])
    lateral = (side[..., 0] * -d[..., 1] + side[..., 1] * d[..., 0]) / flat
    reach = (CFG.lateral_fraction * flat).clamp_max(CFG.lateral_max)
    assert (lateral.abs() <= reach + 1e-4).all()
    assert lateral.abs().max() > 0.3  # really off the straight line
    z = mid[..., 2]
    assert (z >= CFG.height_range[0]).all() and (z <= CFG.height_range[1]).all()
    assert torch.equal(chains[:, :, :, 0], start.squeeze(3).expand_as(chains[:, :, :, 0]))


def test_the_first_clear_candidate_is_chosen(world):
    cfg = replace(CFG, candidates=4)
    plan = _plan(world, 9, cfg)
    g = torch.Generator().manual_seed(9)  # replay the draws: speeds, then the candidates
    low, high = cfg.speed_range
    speed = low + (high - low) * torch.rand(world.starts.shape[:2], generator=g)
    chains = candidate_waypoints(world.starts, world.goals, cfg, g)
    scores = torch.stack([
        clearance(minimum_snap(chains[:, :, k], segment_durations(chains[:, :, k], speed, cfg)),
                  world.obstacles, world.obstacle_radius, cfg.clearance_samples)
        for k in range(cfg.candidates)], -1)
    good = scores >= cfg.clearance_goal
    expected = torch.where(good.any(-1), good.int().argmax(-1), scores.argmax(-1))
    chosen = chains.gather(2, expected[:, :, None, None, None].expand(6, 8, 1, 4, 3)).squeeze(2)
    assert torch.equal(plan.waypoints, chosen)


def test_command_is_reference_velocity_plus_position_feedback(world):
    plan = _plan(world, 1)
    time = torch.full((6,), 2.5)
    t = time[:, None].expand(6, 8)
    p_ref, v_ref = plan.trajectory.position(t), plan.trajectory.velocity(t)
    offset = torch.tensor([0.2, -0.1, 0.05])
    pos = p_ref + offset
    running = t < plan.trajectory.end_time
    assert running.any() and (~running).any()  # both kinds at 2.5 s
    u = plan.command(time, pos, 1.5, 0.7)
    gain = torch.where(running, 1.5, 0.7)[..., None]
    assert torch.allclose(u, v_ref - gain * offset, atol=1e-6)
    assert torch.allclose(plan.command(torch.zeros(6), world.starts, 1.0, 1.0), torch.zeros(()),
                          atol=1e-5)  # at rest on the reference at the start


def test_after_the_end_the_command_pulls_to_the_goal(world):
    plan = _plan(world, 1)
    late = torch.full((6,), 14.0)  # every trajectory ends within max_duration = 11 s
    pos = world.goals + torch.tensor([0.3, 0.0, -0.2])
    assert torch.allclose(plan.command(late, pos, 0.0, 1.0),
                          torch.tensor([-0.3, 0.0, 0.2]).expand(6, 8, 3), atol=1e-5)
    assert torch.allclose(plan.command(late, pos, 0.0, 0.0), torch.zeros(()), atol=1e-6)
