"""Crazyflie constants and simulator settings (SI units: m, s, kg, N, rad)."""

from __future__ import annotations

import math
from dataclasses import dataclass

# Motor order of QuadSwarm's x configuration: front-right, back-right, back-left, front-left.
MOTOR_XY = ((0.0325, -0.0325), (-0.0325, -0.0325), (-0.0325, 0.0325), (0.0325, 0.0325))
PROP_CCW = (-1.0, 1.0, -1.0, 1.0)


@dataclass(frozen=True)
class CrazyflieParams:
    """Physical parameters of one Crazyflie 2.x as modelled by QuadSwarm."""

    mass: float = 0.028
    inertia: tuple[float, float, float] = (1.367e-5, 1.436e-5, 2.656e-5)
    motor_xy: tuple[tuple[float, float], ...] = MOTOR_XY
    prop_ccw: tuple[float, ...] = PROP_CCW
    thrust_to_weight: float = 1.9
    torque_to_thrust: float = 0.006
    motor_damp_time: float = 0.15
    omega_max: float = 40.0
    gravity: float = 9.81

    @property
    def thrust_max(self) -> float:
        """Maximum thrust of one motor (N): 0.1305 for the default Crazyflie."""
        return self.gravity * self.mass * self.thrust_to_weight / 4.0

    @property
    def arm(self) -> float:
        """Centre-to-motor distance (m): 0.04596."""
        x, y = self.motor_xy[0]
        return math.hypot(x, y)

    @property
    def hover_u(self) -> float:
        """Normalized per-motor thrust that balances gravity: m g / (4 thrust_max)."""
        return self.mass * self.gravity / (4.0 * self.thrust_max)


@dataclass(frozen=True)
class SimConfig:
    """Settings of one simulator instance; defaults follow QuadSwarm's training setup.

    ``noise`` switches thrust (OU) noise, sensor noise, spawn noise and the random parts of
    collision responses together; ``downwash=None`` means "same as ``noise``".
    """

    num_envs: int = 1
    num_drones: int = 8
    dt: float = 0.005
    substeps: int = 2
    episode_seconds: float = 15.0
    room_low: tuple[float, float, float] = (-5.0, -5.0, 0.0)
    room_high: tuple[float, float, float] = (5.0, 5.0, 10.0)
    noise: bool = True
    downwash: bool | None = None
    thrust_noise_sigma: float = 0.01
    thrust_noise_theta: float = 0.15
    sensor_noise_pos: float = 0.005
    sensor_noise_vel: float = 0.01
    sensor_noise_gyro: float = 1.75e-4
    spawn_noise_xy: float = 0.1
    spawn_min_z: float = 0.75
    num_neighbors: int = 2
    sdf_offset: float = 0.1
    reorthonormalize_seconds: float = 0.5
    success_radius: float = 0.8

    @property
    def control_dt(self) -> float:
        """Seconds per control step (0.01 s: 100 Hz)."""
        return self.dt * self.substeps

    @property
    def episode_steps(self) -> int:
        """Control steps per episode (1500 for 15 s)."""
        return round(self.episode_seconds / self.control_dt)

    @property
    def use_downwash(self) -> bool:
        return self.noise if self.downwash is None else self.downwash
