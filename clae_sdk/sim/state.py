"""Simulator state: the batch-last tensors the step works on, and the [E, N, ...] public view.

The step keeps envs on the last axis (vectors [3, N, E], rotations [3, 3, N, E], per-drone
flags [N, E]) so that every elementwise kernel runs over long contiguous rows, eager or
compiled. :class:`SimState` shows the same tensors as zero-copy views in the usual
``envs x drones x ...`` order for behaviors, rewards and metrics.
"""

from __future__ import annotations

from typing import NamedTuple

import torch


class BatchState(NamedTuple):
    """Batch-last state of every env and drone (world frame, SI units). See :class:`SimState`."""

    pos: torch.Tensor  # [3, N, E]
    vel: torch.Tensor  # [3, N, E]
    rot: torch.Tensor  # [3, 3, N, E] body-to-world, rot[i, j] = R_ij
    omega: torch.Tensor  # [3, N, E] body rates
    motor: torch.Tensor  # [4, N, E] sqrt-thrust filter state
    thrust_noise: torch.Tensor  # [4, N, E] OU state
    goals: torch.Tensor  # [3, N, E]
    starts: torch.Tensor  # [3, N, E]
    obstacles: torch.Tensor  # [2, O, E]
    obstacle_radius: float
    cameras: torch.Tensor | None  # [4, C, E]
    camera_radius: float
    groups: torch.Tensor | None  # [N]
    drone_contact: torch.Tensor  # [N, N, E] bool
    obstacle_contact: torch.Tensor  # [N, O, E] bool
    wall_contact: torch.Tensor  # [N, E] bool
    on_floor: torch.Tensor  # [N, E] bool
    new_drone_collision: torch.Tensor  # [N, E] bool
    new_obstacle_collision: torch.Tensor  # [N, E] bool
    new_wall_contact: torch.Tensor  # [N, E] bool
    new_floor_contact: torch.Tensor  # [N, E] bool
    ep_drone_collisions: torch.Tensor  # [N, E] int32
    ep_obstacle_collisions: torch.Tensor  # [N, E] int32
    ep_wall_contacts: torch.Tensor  # [N, E] int32
    ep_floor_contacts: torch.Tensor  # [N, E] int32
    tick: torch.Tensor  # [E] int64
    control_dt: float


_VECTOR = (2, 1, 0)  # [k, N, E] -> [E, N, k]
_FLAG = (1, 0)  # [N, E] -> [E, N]
_PAIR = (2, 0, 1)  # [N, M, E] -> [E, N, M]
PUBLIC_ORDER: dict[str, tuple[int, ...]] = {
    "pos": _VECTOR, "vel": _VECTOR, "rot": (3, 2, 0, 1), "omega": _VECTOR, "motor": _VECTOR,
    "thrust_noise": _VECTOR, "goals": _VECTOR, "starts": _VECTOR, "obstacles": _VECTOR,
    "cameras": _VECTOR, "drone_contact": _PAIR, "obstacle_contact": _PAIR,
    **{name: _FLAG for name in BatchState._fields
       if name.startswith(("new_", "ep_")) or name in ("wall_contact", "on_floor")},
}


def batch_layout(name: str, value: torch.Tensor) -> torch.Tensor:
    """``value`` given in the public ``envs x ...`` order, as the contiguous batch-last tensor."""
    order = PUBLIC_ORDER.get(name)
    if order is None:
        return value
    inverse = sorted(range(len(order)), key=order.__getitem__)
    return value.permute(*inverse).contiguous()


class SimState:
    """Read-only view of the state in ``envs x drones x ...`` order (world frame, SI units).

    Drones: ``pos``, ``vel`` [E, N, 3]; ``rot`` [E, N, 3, 3] body-to-world; ``omega``
    [E, N, 3] body rates; ``motor`` [E, N, 4] sqrt-thrust filter; ``thrust_noise`` [E, N, 4].
    World: ``goals``, ``starts`` [E, N, 3]; ``obstacles`` [E, O, 2] and ``obstacle_radius``;
    optional ``cameras`` [E, C, 4] ``(x, y, facing_x, facing_y)`` and ``camera_radius``;
    optional ``groups`` [N]. Contacts in force: ``drone_contact`` [E, N, N],
    ``obstacle_contact`` [E, N, O], ``wall_contact``, ``on_floor`` [E, N]. New this step:
    ``new_drone_collision``, ``new_obstacle_collision``, ``new_wall_contact``,
    ``new_floor_contact`` [E, N] bool. Counts this episode: ``ep_drone_collisions``,
    ``ep_obstacle_collisions``, ``ep_wall_contacts``, ``ep_floor_contacts`` [E, N] int32.
    ``tick`` [E] control steps since reset, ``control_dt`` s per step, ``time`` [E] s.
    The tensors are views of the simulator's own: do not write to them.
    """

    def __init__(self, batch: BatchState):
        self.batch = batch

    def __getattr__(self, name: str):
        if name.startswith("__") or name == "batch":  # copy/pickle probes, half-built objects
            raise AttributeError(name)
        value = getattr(self.batch, name)
        order = PUBLIC_ORDER.get(name)
        return value if order is None or value is None else value.permute(*order)

    @property
    def time(self) -> torch.Tensor:
        """[E] seconds since each env's reset."""
        return self.batch.tick.to(self.batch.pos.dtype) * self.batch.control_dt

    @property
    def new_collision(self) -> torch.Tensor:
        """[E, N] new drone-drone or drone-obstacle collision this step."""
        return self.new_drone_collision | self.new_obstacle_collision

    @property
    def collided(self) -> torch.Tensor:
        """[E, N] the drone had a drone-drone or drone-obstacle collision this episode."""
        return (self.ep_drone_collisions + self.ep_obstacle_collisions) > 0

    @property
    def collision_free(self) -> torch.Tensor:
        """[E] no drone of the env collided with a drone or an obstacle this episode."""
        return ~self.collided.any(-1)

    @property
    def goal_distance(self) -> torch.Tensor:
        """[E, N] distance to the goal (m)."""
        return (self.pos - self.goals).norm(dim=-1)
