"""One robot's hand-made state for single-step tests of the C core (``robot_step``) and the
simulator's SDF they are checked against."""

from __future__ import annotations

import numpy as np
import torch

from clae_sdk.sim.sdf import grid_offsets, sdf_grid

EYE = np.eye(3, dtype=np.float32).reshape(9)
HOVER = {"pos": [0.0, 0.0, 1.0], "vel": [0.1, 0.0, 0.0], "rot": EYE, "omega": [0.0, 0.0, 0.0],
         "goal": [1.0, 1.0, 1.5], "v_ref": [0.3, 0.0, 0.0]}


def step(core, robot: int = 0, now_ms: int = 0, steer: bool = True, **changes):
    """One core step of ``robot`` in ``HOVER`` with ``changes`` (pos=..., omega=...)."""
    state = {**HOVER, **changes}
    return core.robot_step(robot, state["pos"], state["vel"], state["rot"], state["omega"],
                           state["goal"], state["v_ref"], now_ms, steer)


def sim_sdf(pos, obstacles: np.ndarray, radius: float) -> np.ndarray:
    """The simulator's 3 x 3 SDF at ``pos`` for ``obstacles`` [M, 2] of ``radius``."""
    o = torch.as_tensor(obstacles, dtype=torch.float32).reshape(-1, 2)
    p = torch.as_tensor(pos, dtype=torch.float32)
    dx = (p[0] - o[:, 0]).view(1, -1, 1)
    dy = (p[1] - o[:, 1]).view(1, -1, 1)
    return sdf_grid(dx, dy, grid_offsets(0.1), radius)[:, 0, 0].numpy()
