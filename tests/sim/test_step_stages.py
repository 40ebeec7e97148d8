"""The control step's stages against hand-computed values: action sanitising, OU thrust
noise, landing, contacts kept while they last, downwash, sensor noise, response noise."""

import dataclasses

import pytest
import torch
from sim_helpers import Fixed

from clae_sdk.sim.collisions import drone_contacts, obstacle_contacts
from clae_sdk.sim.core import Simulator
from clae_sdk.sim.dynamics import motor_filter, substep
from clae_sdk.sim.params import CrazyflieParams
from clae_sdk.sim.step import Stages, control_step, integrate, observation, sanitize
from clae_sdk.sim.vec import sqrt

HOVER = 2 * CrazyflieParams().hover_u - 1
ARM = CrazyflieParams().arm


def _hover(sim: Simulator) -> torch.Tensor:
    return torch.full((sim.num_envs, sim.num_drones, 4), HOVER)


def _batch_last(actions: torch.Tensor) -> torch.Tensor:
    return actions.permute(2, 1, 0).contiguous()


def test_sanitize_clips_to_the_unit_thrust_and_turns_non_finite_entries_off():
    actions = torch.tensor([-5.0, 5.0, float("nan"), 0.5, -1.0, float("inf")]).view(6, 1, 1)
    u, nonfinite = sanitize(actions)
    assert u.flatten().tolist() == [0.0, 1.0, 0.0, 0.75, 0.0, 0.0]
    assert nonfinite.tolist() == [[2]]


def test_the_ou_thrust_noise_is_one_ou_step_and_scales_the_command():
    sim = Simulator(1, 2, Fixed([[0, 0, 2], [1, 0, 2]]), noise=True, seed=3)
    sim.set_state(thrust_noise=torch.full((1, 2, 4), 0.2))
    ctx, batch = sim.ctx, sim.batch
    draws = sim._noise.draw()
    actions = _batch_last(_hover(sim) + 0.1)
    motion = integrate(batch, actions, draws, ctx)
    noise = (1.0 - ctx.ou_theta) * batch.thrust_noise + ctx.ou_sigma * draws.thrust
    assert torch.allclose(motion.thrust_noise, noise)
    u = (actions + 1.0) / 2
    pos, vel, rot, omega, motor = batch.pos, batch.vel, batch.rot, batch.omega, batch.motor
    for _ in range(ctx.substeps):
        motor, thrust = motor_filter(motor, sqrt(u), ctx.tau, u * noise)
        pos, vel, rot, omega = substep(pos, vel, rot, omega, thrust, ctx.frame, ctx.dt,
                                       ctx.low, ctx.high)
    assert torch.allclose(motion.vel, vel) and torch.allclose(motion.motor, motor)
    # the step keeps the new noise in the state for the next one
    state, _, _ = control_step(batch, actions, draws, ctx)
    assert torch.allclose(state.thrust_noise, noise)


@pytest.mark.parametrize(("start", "vel", "axis", "bound"), [
    ([4.99, 0, 2], [3.0, 0, 0], 0, 5.0), ([-4.99, 0, 2], [-3.0, 0, 0], 0, -5.0),
    ([0, 0, 9.99], [0, 0, 3.0], 2, 10.0)])
def test_positions_are_clipped_to_the_room(start, vel, axis, bound):
    sim = Simulator(1, 1, Fixed([start]), noise=False)
    sim.set_state(vel=torch.tensor([[vel]]))
    sim.step(_hover(sim))
    assert float(sim.state.pos[0, 0, axis]) == bound


def test_the_attitude_follows_the_body_rates():
    sim = Simulator(1, 1, Fixed([[0, 0, 2]]), noise=False)
    sim.set_state(omega=torch.tensor([[[0.0, 0.0, 2.0]]]))  # yawing at 2 rad/s
    start = sim.state.rot[0, 0].clone()
    for _ in range(10):
        sim.step(_hover(sim))
    turn = start.T @ sim.state.rot[0, 0]  # the rotation since the start, in the body frame
    yaw = float(torch.atan2(turn[1, 0], turn[0, 0]))
    assert 0.1 < yaw < 0.25  # about 0.2 rad, less what the yaw torque took back


def test_control_step_binds_eager_stages_itself():
    sim = Simulator(1, 2, Fixed([[0, 0, 2], [1, 0, 2]]), noise=False)
    draws = sim._noise.draw()
    actions = _batch_last(_hover(sim))
    own, obs, _ = control_step(sim.batch, actions, draws, sim.ctx)
    bound, bound_obs, _ = control_step(sim.batch, actions, draws, sim.ctx, Stages.bind(sim.ctx))
    assert torch.equal(own.pos, bound.pos) and torch.equal(obs, bound_obs)


def test_a_drone_resting_at_floor_height_registers_the_floor_once():
    sim = Simulator(1, 1, Fixed([[0, 0, ARM]]), noise=False)
    sim.set_state(motor=torch.zeros(1, 1, 4))
    infos = [sim.step(-torch.ones(1, 1, 4))[1] for _ in range(5)]
    assert [bool(i["new_floor_contact"][0, 0]) for i in infos] == [True] + [False] * 4
    assert int(sim.state.ep_floor_contacts[0, 0]) == 1


def test_landing_levels_the_drone_and_stops_its_rates_and_motors():
    sim = Simulator(1, 1, Fixed([[0, 0, 0.2]]), noise=False)
    tilt = torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.8, -0.6], [0.0, 0.6, 0.8]])
    sim.set_state(motor=torch.full((1, 1, 4), 0.05), rot=tilt.view(1, 1, 3, 3),
                  omega=torch.tensor([[[0.0, 3.0, 0.0]]]))
    for _ in range(100):
        _, info = sim.step(torch.full((1, 1, 4), -0.9))
        if bool(info["new_floor_contact"][0, 0]):
            break
    else:
        pytest.fail("the drone never reached the floor")
    state = sim.state  # the landing step's own response
    assert float(state.omega.norm()) == 0.0 and float(state.vel.norm()) == 0.0
    assert float(state.rot[0, 0, 2, 2]) == pytest.approx(1.0)  # level: body z is world z
    assert float(state.motor.abs().max()) == 0.0
    assert int(state.ep_floor_contacts[0, 0]) == 1


def test_a_drone_held_against_a_wall_is_one_contact_while_it_stays():
    sim = Simulator(1, 1, Fixed([[4.99, 0, 2]]), noise=False)
    hits = 0
    for _ in range(10):
        sim.set_state(vel=torch.tensor([[[3.0, 0.0, 0.0]]]))  # pushed outward every step
        _, info = sim.step(_hover(sim))
        hits += int(info["new_wall_contact"][0, 0])
    assert hits == 1 and int(sim.state.ep_wall_contacts[0, 0]) == 1


@pytest.mark.parametrize("downwash", [True, False])
def test_a_drone_below_another_is_pushed_down_only_with_downwash(downwash):
    # 0.5 m below: a = (6 / 17)(7 - 10 * 0.5) = 12 / 17 m/s^2 along -z for one 0.01 s step
    stacked = Simulator(1, 2, Fixed([[0, 0, 2.0], [0, 0, 1.5]]), noise=False,
                        downwash=downwash)
    alone = Simulator(1, 2, Fixed([[0, 0, 2.0], [3, 0, 1.5]]), noise=False, downwash=downwash)
    stacked.step(_hover(stacked))
    alone.step(_hover(alone))
    dv = float(stacked.state.vel[0, 1, 2] - alone.state.vel[0, 1, 2])
    expected = -(12 / 17) * stacked.config.control_dt if downwash else 0.0
    assert dv == pytest.approx(expected, abs=2e-5)
    assert float(stacked.state.vel[0, 0, 2] - alone.state.vel[0, 0, 2]) == pytest.approx(
        0.0, abs=1e-7)


def test_sensor_noise_reaches_the_observation_only_when_noise_is_on():
    sim = Simulator(1, 2, Fixed([[0, 0, 2], [1, 0, 2]]), noise=True, seed=1)
    draws = sim._noise.draw()
    quiet = draws._replace(sensor=torch.zeros_like(draws.sensor))
    noisy_obs = observation(sim.batch, sim.ctx, draws)
    assert not torch.allclose(noisy_obs, observation(sim.batch, sim.ctx, quiet))
    off = dataclasses.replace(sim.ctx, noise=False)
    assert torch.equal(observation(sim.batch, off, draws), observation(sim.batch, off, quiet))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_collision_response_draws_its_own_noise(seed):
    # noise-free, two drones meeting head-on swap their x velocities (decayed) and keep
    # y and z near 0; the response's noise kicks them sideways by tenths of a m/s
    sim = Simulator(1, 2, Fixed([[0, 0, 2], [0.2, 0, 2]]), noise=True, seed=seed)
    sim.set_state(pos=torch.tensor([[[0.0, 0, 2], [0.2, 0, 2]]]),  # starts are jittered
                  vel=torch.tensor([[[1.0, 0, 0], [-1.0, 0, 0]]]))
    for _ in range(10):
        _, info = sim.step(_hover(sim))
        if bool(info["new_drone_collision"][0, 0]):
            break
    else:
        pytest.fail("no collision")
    sideways = sim.state.vel[0, :, 1:].norm(dim=-1)
    assert float(sideways.max()) > 0.1


def test_contact_distances_count_at_the_limit_itself():
    eye = torch.eye(2, dtype=torch.bool).unsqueeze(-1)
    dist = torch.tensor([[0.0, 2.0 * ARM], [2.0 * ARM, 0.0]]).unsqueeze(-1)
    assert drone_contacts(dist, ARM, eye)[:, :, 0].tolist() == [[False, True], [True, False]]
    assert not bool(drone_contacts(dist + 1e-4, ARM, eye).any())
    at, beyond = torch.tensor([ARM + 0.3]), torch.tensor([ARM + 0.3 + 1e-4])
    assert bool(obstacle_contacts(at, ARM, 0.3)) and not bool(obstacle_contacts(beyond, ARM, 0.3))
