"""Rigid-body and motor model of the Crazyflie, one 5 ms forward-Euler substep at a time.

Order within a substep (QuadSwarm's): motor filter, thrust and torque; ``R <- R exp([w dt]x)``;
``w += dt I^-1 (tau - w x I w)`` then clip; ``p += dt v`` then clip to the room;
``a = R F / m - g`` (on the floor: ``a_z >= 0`` and Coulomb friction); ``v += dt a``.
Tensors are batch-last: vectors [3, N, E], rotations [3, 3, N, E], motors [4, N, E].
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from clae_sdk.sim.params import CrazyflieParams
from clae_sdk.sim.rotation import rotate_body
from clae_sdk.sim.vec import cross, sqrt

FLOOR_FRICTION = 0.6


@dataclass(frozen=True)
class Airframe:
    """Device tensors of the model: inertia, the thrust-to-torque map and scalar constants."""

    inertia: torch.Tensor  # [3, 1, 1]
    torque_map: torch.Tensor  # [3, 4, 1, 1]: body torque per newton of each motor's thrust
    mass: float
    gravity: float
    thrust_max: float
    omega_max: float
    floor_z: float

    @staticmethod
    def build(params: CrazyflieParams, device: torch.device | str = "cpu") -> Airframe:
        # prop_pos x (0, 0, f) = (y f, -x f, 0), plus the yaw reaction torque ccw * k * f
        columns = [[y, -x, params.torque_to_thrust * ccw]
                   for (x, y), ccw in zip(params.motor_xy, params.prop_ccw, strict=True)]
        return Airframe(
            inertia=torch.tensor(params.inertia, device=device).view(3, 1, 1),
            torque_map=torch.tensor(columns, device=device).T.reshape(3, 4, 1, 1).contiguous(),
            mass=params.mass, gravity=params.gravity, thrust_max=params.thrust_max,
            omega_max=params.omega_max, floor_z=params.arm,
        )


def motor_filter(motor: torch.Tensor, sqrt_command: torch.Tensor, tau: float,
                 noise: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
    """Advance the sqrt-thrust filter; return (filter state, normalized thrust in [0, 1])."""
    motor = motor + tau * (sqrt_command - motor)
    thrust = motor * motor
    if noise is not None:
        thrust = (thrust + noise).clamp(0.0, 1.0)
    return motor, thrust


def substep(pos: torch.Tensor, vel: torch.Tensor, rot: torch.Tensor, omega: torch.Tensor,
            thrust: torch.Tensor, frame: Airframe, dt: float, low: torch.Tensor,
            high: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """One forward-Euler substep; ``thrust`` is [4, N, E] normalized. Returns p, v, R, w."""
    force = thrust * frame.thrust_max
    torque = (frame.torque_map * force).sum(1)  # elementwise: fuses, unlike a tiny matmul
    rot_new = rotate_body(rot, omega * dt)
    gyro = cross(omega, frame.inertia * omega)
    omega = (omega + dt * (torque - gyro) / frame.inertia).clamp(-frame.omega_max,
                                                                 frame.omega_max)
    pos = torch.clamp(pos + dt * vel, low, high)
    acc = rot_new[:, 2] * (force.sum(0) / frame.mass)
    acc_z = acc[2] - frame.gravity
    support = torch.where(pos[2] <= frame.floor_z, (-acc_z).clamp_min(0.0), 0.0)
    acc = torch.stack([acc[0], acc[1], acc_z + support])
    vel = floor_friction(vel + dt * acc, support, dt)
    return pos, vel, rot_new, omega


def floor_friction(vel: torch.Tensor, support: torch.Tensor, dt: float) -> torch.Tensor:
    """Coulomb friction: slow horizontal speed by ``mu * support * dt``, never reversing it.

    ``support`` is the floor's normal force per unit mass (0 off the floor).
    """
    speed = sqrt(vel[0] * vel[0] + vel[1] * vel[1])
    keep = (1.0 - FLOOR_FRICTION * support * dt / speed.clamp_min(1e-9)).clamp_min(0.0)
    return torch.stack([vel[0] * keep, vel[1] * keep, vel[2]])
