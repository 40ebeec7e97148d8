"""``o_random`` plus a static layout of three surveillance cameras (geometry only)."""

from __future__ import annotations

import math

import torch

from clae_scenarios.o_random import ORandom
from clae_sdk.sim.world import World

CAMERA_RADIUS = 2.5
CAMERA_RING = 3.0  # cameras sit on this circle around the room centre, facing the centre


def camera_layout() -> torch.Tensor:
    """[3, 4] rows ``(x, y, facing_x, facing_y)``: at 90, 210 and 330 degrees, facing inward."""
    rows = []
    for degrees in (90.0, 210.0, 330.0):
        a = math.radians(degrees)
        x, y = CAMERA_RING * math.cos(a), CAMERA_RING * math.sin(a)
        rows.append([x, y, -math.cos(a), -math.sin(a)])
    return torch.tensor(rows)


class Cameras(ORandom):
    """QuadSwarm's o_random world with three cameras of 2.5 m radius on a 3 m ring."""

    name = "cameras"

    def sample(self, generator: torch.Generator, num_envs: int, num_drones: int,
               device: torch.device | str = "cpu") -> World:
        world = super().sample(generator, num_envs, num_drones, device)
        world.cameras = camera_layout().to(device).expand(num_envs, -1, -1).clone()
        world.camera_radius = CAMERA_RADIUS
        return world
