"""The static world of one batch of episodes: obstacles, starts, goals, cameras, groups."""

from __future__ import annotations

from dataclasses import dataclass, replace

import torch


@dataclass
class World:
    """Per-episode geometry for ``E`` envs of ``N`` drones (tensors, SI units).

    ``obstacles``: [E, O, 2] xy of full-height cylinder axes; ``obstacle_radius``: m.
    ``starts``/``goals``: [E, N, 3]. ``cameras``: optional [E, C, 4] rows
    ``(x, y, facing_x, facing_y)`` with a unit facing vector; ``camera_radius``: m.
    ``groups``: optional [N] int64 formation group of each drone.
    """

    obstacles: torch.Tensor
    obstacle_radius: float
    starts: torch.Tensor
    goals: torch.Tensor
    cameras: torch.Tensor | None = None
    camera_radius: float = 2.5
    groups: torch.Tensor | None = None

    @property
    def num_envs(self) -> int:
        return self.starts.shape[0]

    def to(self, device: torch.device | str, dtype: torch.dtype = torch.float32) -> World:
        """A copy on ``device`` with float tensors cast to ``dtype``."""
        def move(t: torch.Tensor | None) -> torch.Tensor | None:
            return None if t is None else t.to(device=device, dtype=dtype)

        groups = None if self.groups is None else self.groups.to(device)
        return replace(self, obstacles=move(self.obstacles), starts=move(self.starts),
                       goals=move(self.goals), cameras=move(self.cameras), groups=groups)

    def check(self, num_envs: int, num_drones: int) -> None:
        """Raise ``ValueError`` if the tensors do not have the documented shapes."""
        expected = {"starts": (num_envs, num_drones, 3), "goals": (num_envs, num_drones, 3)}
        for name, shape in expected.items():
            got = tuple(getattr(self, name).shape)
            if got != shape:
                raise ValueError(f"World.{name} has shape {got}, expected {shape}")
        if self.obstacles.dim() != 3 or self.obstacles.shape[0] != num_envs \
                or self.obstacles.shape[2] != 2:
            raise ValueError(f"World.obstacles has shape {tuple(self.obstacles.shape)}, "
                             f"expected ({num_envs}, num_obstacles, 2)")
        if self.cameras is not None and (self.cameras.shape[0] != num_envs
                                         or self.cameras.shape[-1] != 4):
            raise ValueError(f"World.cameras has shape {tuple(self.cameras.shape)}, "
                             f"expected ({num_envs}, num_cameras, 4)")
        if self.groups is not None and tuple(self.groups.shape) != (num_drones,):
            raise ValueError(f"World.groups has shape {tuple(self.groups.shape)}, "
                             f"expected ({num_drones},)")

    @staticmethod
    def cat(worlds: list[World]) -> World:
        """Stack the envs of several worlds (same obstacle count, radius and groups)."""
        first = worlds[0]
        cams = None if first.cameras is None else torch.cat([w.cameras for w in worlds])
        return replace(first, obstacles=torch.cat([w.obstacles for w in worlds]),
                       starts=torch.cat([w.starts for w in worlds]),
                       goals=torch.cat([w.goals for w in worlds]), cameras=cams)
