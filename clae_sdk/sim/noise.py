"""Per-step random numbers, drawn in batched calls from the simulator's generator.

With noise off, the same fields hold constants (normals 0, uniforms 0.5), which turns every
random quantity into its central value, so the step is deterministic and draws nothing.
The numbers for contact responses and downwash can be drawn lazily, only for the envs where
a response actually runs (``fresh_responses``), which saves most of the drawing on CPU.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

# Rows of ``Draws.uniform``.
U_SCALE = 0  # speed decay after a collision
U_KICK = 1  # magnitude of the angular-rate kick
U_WALL_X, U_WALL_Y, U_WALL_Z = 2, 3, 4  # direction after a wall/ceiling contact
U_YAW = 5  # heading after landing upside down
U_DOWNWASH = 6  # downwash acceleration noise
U_DOWNWASH_OMEGA = 7  # downwash angular-rate noise
NUM_UNIFORM = 8
NUM_ALWAYS = 4 + 9  # thrust OU innovation, sensor noise: needed every step
NUM_NORMAL = NUM_ALWAYS + 9  # plus the collision-response normals


class Draws(NamedTuple):
    """Random inputs of one control step for every drone ([k, N, E] each, batch-last)."""

    thrust: torch.Tensor  # [4] N(0, 1): OU innovations
    sensor: torch.Tensor  # [9] N(0, 1): position, velocity, gyro noise
    shared: torch.Tensor  # [3] N(0, 1): pairwise-antisymmetric collision velocity noise
    own: torch.Tensor  # [3] N(0, 1): per-drone collision velocity noise
    axis: torch.Tensor  # [3] N(0, 1): perturbation of the angular-kick axis
    uniform: torch.Tensor  # [8] U(0, 1): see the U_* rows


class NoiseSource:
    """Fills reusable buffers from ``generator`` (or keeps constants when off).

    ``lazy``: draw only the per-step numbers here; :meth:`fresh_responses` draws the
    response numbers for the envs that need them.
    """

    def __init__(self, num_envs: int, num_drones: int, enabled: bool,
                 generator: torch.Generator, device: torch.device | str, lazy: bool):
        self.enabled, self.lazy, self.generator = enabled, lazy, generator
        self._normal = torch.zeros(NUM_NORMAL, num_drones, num_envs, device=device)
        self._uniform = torch.full((NUM_UNIFORM, num_drones, num_envs), 0.5, device=device)
        self.draws = self._split(self._normal, self._uniform)

    @staticmethod
    def _split(normal: torch.Tensor, uniform: torch.Tensor) -> Draws:
        n = normal
        return Draws(n[0:4], n[4:13], n[13:16], n[16:19], n[19:22], uniform)

    def draw(self) -> Draws:
        """This step's numbers (views of internal buffers, overwritten by later draws)."""
        if self.enabled:
            rows = self._normal[:NUM_ALWAYS] if self.lazy else self._normal
            torch.randn(rows.shape, generator=self.generator, out=rows)
            if not self.lazy:
                torch.rand(self._uniform.shape, generator=self.generator, out=self._uniform)
        return self.draws

    def fresh_responses(self, draws: Draws) -> Draws:
        """``draws`` (any env subset) with newly drawn response numbers of the same shape."""
        if not self.enabled:
            return draws
        shape, device = draws.shared.shape[1:], draws.shared.device
        normal = torch.randn((NUM_NORMAL - NUM_ALWAYS, *shape), generator=self.generator,
                             device=device)
        uniform = torch.rand((NUM_UNIFORM, *shape), generator=self.generator, device=device)
        return draws._replace(shared=normal[0:3], own=normal[3:6], axis=normal[6:9],
                              uniform=uniform)
