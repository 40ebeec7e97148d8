"""Physics: hover, free fall, motor lag, torque signs, energy, orthonormality."""

import math

import torch
from sim_helpers import Fixed

from clae_sdk.sim.core import Simulator
from clae_sdk.sim.dynamics import motor_filter
from clae_sdk.sim.params import CrazyflieParams

P = CrazyflieParams()
HOVER_ACTION = 2 * P.hover_u - 1


def one_drone(z=5.0, **kw) -> Simulator:
    return Simulator(1, 1, Fixed([[0.0, 1.0, z]]), noise=False, seed=0, **kw)


def test_crazyflie_constants():
    assert math.isclose(P.thrust_max, 0.1305, rel_tol=1e-3)
    assert math.isclose(P.arm, 0.04596, rel_tol=1e-3)
    assert math.isclose(4 * P.hover_u * P.thrust_max, P.mass * P.gravity, rel_tol=1e-9)


def test_hover_stays_within_a_millimetre_for_one_second():
    sim = one_drone(z=2.0)
    start = sim.state.pos.clone()
    for _ in range(100):
        sim.step(torch.full((1, 1, 4), HOVER_ACTION))
        assert (sim.state.pos - start).norm() < 1e-3


def test_free_fall_matches_gravity():
    sim = one_drone(z=8.0)
    sim.set_state(motor=torch.zeros(1, 1, 4))
    steps = 100  # 1 s, 200 substeps
    for _ in range(steps):
        sim.step(-torch.ones(1, 1, 4))
    n, dt, g = 2 * steps, sim.config.dt, P.gravity
    z = float(sim.state.pos[0, 0, 2])
    euler = 8.0 - g * dt * dt * n * (n - 1) / 2  # p += dt v_old; v += dt a
    exact = 8.0 - g * (n * dt) ** 2 / 2
    assert abs(z - euler) < 1e-4
    assert abs(z - exact) <= g * dt * (n * dt) / 2 + 1e-4


def test_motor_step_response_time_constant():
    tau = 4 * 0.005 / P.motor_damp_time
    # thrust = s^2 with s_k = 1 - (1 - tau)^k: 63.2 % of the step when s = sqrt(1 - 1/e)
    expected = math.log(1 - math.sqrt(1 - math.exp(-1))) / math.log(1 - tau) * 0.005
    motor, thrust, k = torch.zeros(1), torch.zeros(1), 0
    while thrust.item() < 1 - math.exp(-1):
        motor, thrust = motor_filter(motor, torch.ones(1), tau, None)
        k += 1
    assert abs(k * 0.005 - expected) <= 0.005
    # the simulator's motor state follows the same filter, two substeps per control step
    sim = one_drone()
    sim.set_state(motor=torch.zeros(1, 1, 4))
    for step in range(1, 8):
        sim.step(torch.ones(1, 1, 4))
        closed_form = 1 - (1 - tau) ** (2 * step)
        assert torch.allclose(sim.state.motor, torch.full((1, 1, 4), closed_form), atol=1e-6)


def _rates_after_boost(motors: list[int]) -> torch.Tensor:
    sim = one_drone()
    action = torch.full((1, 1, 4), HOVER_ACTION)
    action[0, 0, motors] += 0.2
    sim.step(action)
    return sim.state.omega[0, 0]


def test_torque_signs_per_motor_pair():
    # motor order FR (+x,-y), BR (-x,-y), BL (-x,+y), FL (+x,+y); prop_ccw [-1, 1, -1, 1]
    roll = _rates_after_boost([2, 3])  # +y side up: tau_x = sum y F > 0
    assert roll[0] > 0 and abs(roll[1]) < 1e-3 * roll[0] and abs(roll[2]) < 1e-3 * roll[0]
    pitch = _rates_after_boost([0, 3])  # front up: tau_y = -sum x F < 0 (nose up)
    assert pitch[1] < 0 and abs(pitch[0]) < 1e-3 * -pitch[1]
    yaw = _rates_after_boost([1, 3])  # ccw = +1 motors: tau_z = 0.006 sum ccw F > 0
    assert yaw[2] > 0 and abs(yaw[0]) < 1e-3 * yaw[2] and abs(yaw[1]) < 1e-3 * yaw[2]


def test_rotational_energy_does_not_grow_in_free_rotation():
    sim = one_drone()
    inertia = torch.tensor(P.inertia)
    sim.set_state(omega=torch.tensor([[[1.0, 0.6, -0.8]]]))

    def energy() -> float:
        w = sim.state.omega[0, 0]
        return float(0.5 * (inertia * w * w).sum())

    start = energy()
    for _ in range(100):  # equal thrust on all motors: zero torque
        sim.step(torch.full((1, 1, 4), HOVER_ACTION))
        # explicit Euler adds dw^T I dw / 2 per substep: tiny at these rates
        assert energy() <= start * (1 + 1e-2)


def test_rotation_stays_orthonormal_over_an_episode():
    sim = Simulator(4, 8, "o_random", noise=True, seed=3)
    gen = torch.Generator().manual_seed(0)
    eye = torch.eye(3)
    worst = 0.0
    for step in range(sim.config.episode_steps):
        sim.step(2 * torch.rand(4, 8, 4, generator=gen) - 1)
        if step % 10 == 9:
            rot = sim.state.rot
            error = (rot.transpose(-1, -2) @ rot - eye).flatten(-2).norm(dim=-1).max()
            worst = max(worst, float(error))
    assert worst < 1e-5
    assert torch.isfinite(sim.state.pos).all()
