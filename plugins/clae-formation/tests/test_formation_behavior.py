"""The formation behavior on the real simulator: registration, head, rewards, metrics."""

import math

import pytest
import torch
from clae_formation import FormationBehavior, FormationShape

from clae_sdk.plugins import get_registry
from clae_sdk.sim.core import Simulator


def test_registered_through_the_entry_point():
    registry = get_registry()
    behavior = registry.get("behaviors", "formation")
    assert isinstance(behavior, FormationBehavior)
    assert registry.entries["behaviors"]["formation"].plugin == "formation"
    assert (behavior.scenario, behavior.head_dim) == ("square_to_square", 25)
    for name in behavior.probe_metrics:
        assert registry.entries["probe_metrics"][name].plugin == "formation"
    assert isinstance(registry.get("reward_terms", "formation_shape"), FormationShape)


@pytest.mark.parametrize("scenario", ["square_to_square", "random_to_square"])
def test_head_rewards_and_metrics_on_a_rollout(scenario):
    sim = Simulator(2, 8, scenario, noise=False, seed=4)
    behavior = FormationBehavior()
    context = behavior.reset(sim.state, sim.world)
    columns = {}
    for _ in range(20):
        sim.step(torch.zeros(2, 8, 4))
        for name, value in behavior.record_columns(sim.state, context).items():
            columns.setdefault(name, []).append(value.clone())
    state = sim.state
    head = behavior.head(state, context)
    assert head.shape == (2, 8, 25) and bool(torch.isfinite(head).all())
    assert torch.equal(head[..., :3], state.vel) and torch.equal(head[..., 6:9], state.pos)
    assert torch.allclose(head[..., 3:6], state.goals - state.pos)
    assert bool((head[..., -1] == 0.5).all())
    # phi_1 of robot 0: its nearest teammate (group 0 is robots 0-3)
    rel = state.pos[0, 1:4, :2] - state.pos[0, 0, :2]
    nearest = int(rel.norm(dim=-1).argmin())
    assert float(head[0, 0, 9]) == pytest.approx(float(rel[nearest].norm()), abs=1e-6)
    assert torch.allclose(head[0, 0, 10:12], rel[nearest], atol=1e-6)
    dv = state.vel[0, 1 + nearest, :2] - state.vel[0, 0, :2]
    assert torch.allclose(head[0, 0, 12:14], dv, atol=1e-6)
    (w_shape, shape), (w_goal, goal) = behavior.task_reward(state, context)
    assert (w_shape, w_goal) == (1.0, 1.0) and shape.shape == goal.shape == (2, 8)
    assert torch.allclose(shape, -behavior.record_columns(state, context)["shape_error"])
    start = (sim.world.goals - sim.world.starts).norm(dim=-1)
    assert torch.allclose(goal, -(state.goals - state.pos).norm(dim=-1) / start, atol=1e-5)
    record = {name: torch.stack(v).flatten(0, 2) for name, v in columns.items()}
    metrics = behavior.metrics(record)
    assert metrics["formation_error"] == pytest.approx(float(record["group_error"].mean()))
    if scenario == "square_to_square":  # falling from square starts keeps the squares
        assert metrics["formation_error"] < 0.05
    else:
        assert metrics["formation_error"] > 0.5


def test_a_world_without_groups_is_refused():
    sim = Simulator(1, 8, "o_random", noise=False, seed=0)
    with pytest.raises(ValueError, match="square_to_square or random_to_square"):
        FormationBehavior().reset(sim.state, sim.world)


def test_probe_metrics_read_their_columns():
    registry = get_registry()
    record = {"group_error": torch.tensor([0.0, 0.25]),
              "teammate_spacing": torch.tensor([0.5, math.sqrt(2.0)])}
    assert registry.get("probe_metrics", "square_error").compute(record).tolist() == [0.0, 0.25]
    spacing = registry.get("probe_metrics", "teammate_spacing").compute(record)
    assert spacing.tolist() == pytest.approx([0.5, math.sqrt(2.0)])
