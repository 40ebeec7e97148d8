"""The velocity behavior: registration, probes, metrics, and a real simulator rollout."""

import pytest
import torch
from clae_velocity import VelocityBehavior, VelocityConfig, VelocityTracking
from clae_velocity.cbf import constraints

from clae_sdk.plugins import get_registry
from clae_sdk.policies.expert import ExpertPilot
from clae_sdk.sim.core import Simulator

ENVS, ROBOTS = 2, 8


@pytest.fixture(scope="module")
def episode():
    """One full 15 s episode of 2 envs x 8 robots flying v* (the slow part: a few seconds)."""
    torch.manual_seed(0)
    sim = Simulator(ENVS, ROBOTS, "o_random", noise=False, seed=21)
    behavior = VelocityBehavior()
    context = behavior.reset(sim.state, sim.world)
    pilot, obs = ExpertPilot(), sim.obs  # its cascaded controller flies v*
    slack, columns, checks = [], {"velocity": [], "reference_velocity": []}, []
    for step in range(sim.config.episode_steps):
        state = sim.state
        v_star = behavior.reference_velocity(state, context)
        rows = constraints(state.pos, state.obstacles, state.obstacle_radius,
                           behavior.config.cbf, max_rows=0)
        slack.append(float((rows.b - (rows.a * v_star[..., None, :]).sum(-1)).min()))
        slack.append(float(torch.cat([rows.hi - v_star, v_star - rows.lo], -1).min()))
        for name, value in behavior.record_columns(state, context).items():
            columns[name].append(value.clone())
        if step % 250 == 0:
            checks.append((state, v_star.clone(), behavior.head(state, context),
                           behavior.task_reward(state, context)))
        obs, _ = sim.step(pilot.track(obs, v_star))
    record = {k: torch.stack(v) for k, v in columns.items()}
    return sim, behavior, context, slack, record, checks


def test_registered_through_the_entry_point():
    registry = get_registry()
    behavior = registry.get("behaviors", "velocity")
    assert isinstance(behavior, VelocityBehavior)
    assert registry.entries["behaviors"]["velocity"].plugin == "velocity"
    assert (behavior.name, behavior.scenario, behavior.head_dim) == ("velocity", "o_random", 9)
    for name in behavior.probe_metrics:
        assert registry.entries["probe_metrics"][name].plugin == "velocity"
    assert isinstance(registry.get("reward_terms", "velocity_tracking"), VelocityTracking)


def test_probe_metrics_read_the_velocity_column():
    registry = get_registry()
    record = {"velocity": torch.tensor([[3.0, -4.0, 0.0], [1.0, 2.0, 2.0]])}
    values = {n: registry.get("probe_metrics", n).compute(record).tolist()
              for n in ("velocity_x", "velocity_y", "velocity_z", "speed")}
    assert values == {"velocity_x": [3.0, 1.0], "velocity_y": [-4.0, 2.0],
                      "velocity_z": [0.0, 2.0], "speed": [5.0, 3.0]}


def test_metrics_are_mean_velocity_errors():
    record = {"velocity": torch.tensor([[[1.0, 0.0, 0.0]], [[0.0, 3.0, 4.0]]]),
              "reference_velocity": torch.zeros(2, 1, 3)}
    out = VelocityBehavior().metrics(record)
    assert out == pytest.approx({"velocity_error": 3.0, "velocity_error_x": 0.5,
                                 "velocity_error_y": 1.5, "velocity_error_z": 2.0})


def test_reference_never_points_into_an_obstacle(episode):
    sim, _, _, slack, _, _ = episode
    assert min(slack) >= -1e-4  # every CBF row and the box hold for v* at every step
    assert int(sim.state.ep_obstacle_collisions.sum()) == 0
    assert int(sim.state.ep_drone_collisions.sum()) == 0


def test_flying_the_reference_profile_ends_at_the_goals(episode):
    # v* is the profile v_ref(t) (no position feedback): a tracker flying it open-loop drifts
    # only where the CBF bends v* around an obstacle or a neighbour
    sim, _, context, _, record, _ = episode
    assert float(context.plan.trajectory.end_time.max()) <= 11.0 + 1e-4
    assert float(sim.outcomes().success.float().mean()) >= 0.9
    assert float(record["reference_velocity"].norm(dim=-1).amax()) > 0.5  # it did move


def test_head_reward_and_metrics_on_the_rollout(episode):
    _, behavior, context, _, record, checks = episode
    for state, v_star, head, terms in checks:
        assert head.shape == (ENVS, ROBOTS, 9)
        assert torch.allclose(head, torch.cat([state.vel - v_star, state.pos, state.goals], -1))
        ((weight, term),) = terms
        assert weight == 2.0 and term.shape == (ENVS, ROBOTS)
        assert torch.allclose(weight * term, -2.0 * (state.vel - v_star).abs().sum(-1))
    out = behavior.metrics(record)
    err = record["velocity"] - record["reference_velocity"]
    assert out["velocity_error"] == pytest.approx(float(err.norm(dim=-1).mean()), rel=1e-6)
    assert out["velocity_error_z"] == pytest.approx(float(err[..., 2].abs().mean()), rel=1e-6)
    assert 0.0 < out["velocity_error"] < 0.2  # the expert controller tracks v* closely


def test_reference_velocity_is_cached_per_tick():
    sim = Simulator(1, 4, "o_random", noise=False, seed=2)
    behavior = VelocityBehavior()
    context = behavior.reset(sim.state, sim.world)
    first = behavior.reference_velocity(sim.state, context)
    assert behavior.reference_velocity(sim.state, context) is first
    sim.step(torch.zeros(1, 4, 4))
    assert behavior.reference_velocity(sim.state, context) is not first


def test_reference_velocity_is_a_target_without_gradient():
    """Through a differentiable step ``p`` and ``v`` carry the action's gradient, ``v*``
    none: the tracking reward's gradient is that of ``v`` alone (``v*`` held fixed)."""
    sim = Simulator(1, 4, "o_random", noise=False, seed=2)
    behavior = VelocityBehavior()
    context = behavior.reset(sim.state, sim.world)
    action = torch.full((1, 4, 4), 0.1, requires_grad=True)
    sim.step(action * 1.0)
    assert sim.state.pos.requires_grad and sim.state.vel.requires_grad
    v_star = behavior.reference_velocity(sim.state, context)
    assert not v_star.requires_grad
    reward = behavior.tracking.compute(sim.state, context).sum()
    (grad,) = torch.autograd.grad(reward, action, retain_graph=True)
    (by_v,) = torch.autograd.grad(-(sim.state.vel - v_star).abs().sum(), action)
    assert grad.abs().sum() > 0 and torch.equal(grad, by_v)


def test_reset_is_reproducible_and_reset_envs_replaces_only_those_envs():
    sim = Simulator(3, 8, "o_random", noise=False, seed=5)
    behavior = VelocityBehavior()
    behavior.seed(7)
    first = behavior.reset(sim.state, sim.world)
    behavior.seed(7)
    again = behavior.reset(sim.state, sim.world)
    assert torch.equal(first.plan.waypoints, again.plan.waypoints)
    sim.reset(env_ids=[1])
    mixed = behavior.reset_envs(sim.state, sim.world, first, [1])
    for env in (0, 2):
        assert torch.equal(mixed.plan.trajectory.coeffs[env], first.plan.trajectory.coeffs[env])
    assert torch.allclose(mixed.plan.waypoints[1, :, 0], sim.world.starts[1])
    assert torch.allclose(mixed.plan.waypoints[1, :, -1], sim.world.goals[1])
    assert not torch.allclose(mixed.plan.waypoints[1], first.plan.waypoints[1])
    start = (sim.world.goals - sim.world.starts).norm(dim=-1)
    assert torch.allclose(mixed.start_distance, start)
    assert not torch.allclose(first.start_distance[1], start[1])  # env 1 has a new start
    assert torch.equal(mixed.start_distance[0], first.start_distance[0])


def test_goal_term_is_the_share_of_the_start_distance_left_and_off_by_default():
    sim = Simulator(2, 8, "o_random", noise=False, seed=3)
    assert len(VelocityBehavior().task_reward(sim.state, VelocityBehavior().reset(
        sim.state, sim.world))) == 1  # tracking only
    behavior = VelocityBehavior(VelocityConfig(w_goal=0.5))
    context = behavior.reset(sim.state, sim.world)
    for _ in range(50):
        sim.step(torch.full((2, 8, 4), 0.3))
    state = sim.state
    (_, track), (weight, goal) = behavior.task_reward(state, context)
    assert torch.equal(track, VelocityBehavior().task_reward(state, context)[0][1])
    # by hand: the distance left over the distance at the start
    start = (sim.world.goals - sim.world.starts).norm(dim=-1)
    left = (state.goals - state.pos).norm(dim=-1)
    assert weight == 0.5 and torch.allclose(goal, -left / start)
    assert (goal < 0).all()



def test_acceleration_is_the_time_derivative_of_the_planned_velocity_and_0_after_the_end():
    sim = Simulator(2, 4, "o_random", noise=False, seed=3)
    plan = VelocityBehavior().reset(sim.state, sim.world).plan
    like, dt = torch.zeros(2, 4, 3), 3e-3  # float32: truncation and rounding both small
    for fraction in (0.1, 0.4, 0.7):  # of each env's shortest trajectory: all still running
        time = fraction * plan.trajectory.end_time.min(dim=1).values
        t = time[:, None].expand(2, 4)
        expected = (plan.trajectory.velocity(t + dt) - plan.trajectory.velocity(t - dt)) / (2 * dt)
        accel = plan.acceleration(time, like)
        assert accel.dtype == like.dtype and accel.abs().max() > 0.01
        assert torch.allclose(accel, expected, atol=1e-3), fraction
    after = plan.acceleration(plan.trajectory.end_time.max(dim=1).values + 0.01, like)
    assert torch.equal(after, torch.zeros_like(after))
