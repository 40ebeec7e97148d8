"""The stealth behavior on the real simulator, and the cameras scenario it flies in."""

import pytest
import torch
from clae_scenarios.cameras import HIDDEN_MARGIN
from clae_stealth import StealthBehavior

from clae_sdk.plugins import get_registry
from clae_sdk.sim.cameras import zone_distance
from clae_sdk.sim.core import Simulator


def test_registered_through_the_entry_point():
    registry = get_registry()
    behavior = registry.get("behaviors", "stealth")
    assert isinstance(behavior, StealthBehavior)
    assert (behavior.scenario, behavior.head_dim) == ("cameras", 18)
    for name in behavior.probe_metrics:
        assert registry.entries["probe_metrics"][name].plugin == "stealth"
    for name in ("camera_zone", "camera_margin"):
        assert registry.entries["reward_terms"][name].plugin == "stealth"


def test_cameras_scenario_starts_and_goals_are_out_of_sight():
    sim = Simulator(16, 8, "cameras", noise=False, seed=3)
    world = sim.world
    assert world.cameras.shape == (16, 3, 4) and world.camera_radius == 2.5
    for points in (world.starts, world.goals):
        d = zone_distance(points[..., :2], world.cameras, world.camera_radius).amin(-1)
        assert bool((d > HIDDEN_MARGIN).all())
    cells = torch.cat([world.starts[..., :2], world.goals[..., :2], world.obstacles], 1)
    assert all(len(set(map(tuple, c.tolist()))) == 8 + 8 + 12 for c in cells)  # distinct


def test_head_and_rewards_on_a_rollout():
    sim = Simulator(2, 8, "cameras", noise=False, seed=5)
    behavior = StealthBehavior()
    context = behavior.reset(sim.state, sim.world)
    for _ in range(5):
        sim.step(torch.zeros(2, 8, 4))
        turn = behavior.record_columns(sim.state, context)["turn_rate"]
    state = sim.state
    head = behavior.head(state, context)
    assert head.shape == (2, 8, 18) and bool(torch.isfinite(head).all())
    assert torch.equal(head[..., :3], state.pos) and torch.equal(head[..., 3:6], state.vel)
    centre = zone_distance(state.pos[..., :2], state.cameras, 2.5).amin(-1)
    assert torch.allclose(head[..., 13], centre)  # the grid's middle point is the robot
    terms = behavior.task_reward(state, context)
    assert [w for w, _ in terms] == [0.5, 1.0, 0.2]
    assert all(t.shape == (2, 8) and bool(torch.isfinite(t).all()) for _, t in terms)
    assert bool((terms[0][1] == 0).all())  # nobody has left its hidden start yet
    assert turn.shape == (2, 8)


def test_a_world_without_cameras_is_refused():
    sim = Simulator(1, 8, "o_random", noise=False, seed=0)
    with pytest.raises(ValueError, match="cameras"):
        StealthBehavior().reset(sim.state, sim.world)
