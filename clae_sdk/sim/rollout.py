"""Run episodes with a policy and keep their trajectories as numpy arrays (an npz record).

Record keys: ``positions``, ``velocities`` [T+1, E, N, 3]; ``actions`` [T, E, N, 4];
``drone_collisions``, ``obstacle_collisions``, ``wall_contacts``, ``floor_contacts``
[T, E, N] (new contacts per step); ``goals``, ``starts`` [E, N, 3]; ``obstacles`` [E, O, 2];
``obstacle_radius``; optional ``cameras`` [E, C, 4], ``camera_radius``, ``groups`` [N];
outcomes ``success``, ``goal_distance`` [E, N], ``collision_free`` [E]; ``dt`` (s per step),
``seed``, ``episode`` [E] (simulator episode index of each env), ``scenario``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from clae_sdk.sim.core import Simulator
from clae_sdk.sim.simple_policies import PolicyFn

Record = dict[str, np.ndarray]
_PER_ENV = ("goals", "starts", "obstacles", "cameras", "success", "goal_distance",
            "collision_free", "episode")
_PER_STEP = ("positions", "velocities", "actions", "drone_collisions", "obstacle_collisions",
             "wall_contacts", "floor_contacts")


@torch.no_grad()
def rollout(sim: Simulator, policy: PolicyFn, steps: int | None = None,
            telemetry: Any = None) -> Record:
    """Step ``sim`` from its current observations for ``steps`` (default: one episode).

    ``telemetry`` (a :class:`~clae_sdk.telemetry.sim_stream.SimTelemetry`) streams it live."""
    steps = sim.config.episode_steps if steps is None else steps
    keep: dict[str, list[torch.Tensor]] = {k: [] for k in _PER_STEP}

    def snapshot() -> None:
        s = sim.state
        keep["positions"].append(s.pos.cpu().clone())
        keep["velocities"].append(s.vel.cpu().clone())

    obs = sim.obs
    snapshot()
    if telemetry is not None:
        telemetry.start(sim)
    for _ in range(steps):
        actions = policy(obs)
        obs, _ = sim.step(actions)
        if telemetry is not None:
            telemetry.step(sim, actions)
        s = sim.state
        snapshot()
        keep["actions"].append(actions.cpu().float().clone())
        for key, flag in (("drone_collisions", s.new_drone_collision),
                          ("obstacle_collisions", s.new_obstacle_collision),
                          ("wall_contacts", s.new_wall_contact),
                          ("floor_contacts", s.new_floor_contact)):
            keep[key].append(flag.cpu().clone())
    record: Record = {k: torch.stack(v).numpy() for k, v in keep.items()}
    world, out = sim.world, sim.outcomes()
    record.update(goals=world.goals.cpu().numpy(), starts=world.starts.cpu().numpy(),
                  obstacles=world.obstacles.cpu().numpy(),
                  obstacle_radius=np.float32(world.obstacle_radius),
                  camera_radius=np.float32(world.camera_radius),
                  success=out.success.cpu().numpy(), goal_distance=out.goal_distance.cpu().numpy(),
                  collision_free=out.collision_free.cpu().numpy(),
                  dt=np.float32(sim.config.control_dt), seed=np.int64(sim.seed),
                  episode=np.array(sim.episode, dtype=np.int64),
                  scenario=np.str_(sim.scenario.name))
    if world.cameras is not None:
        record["cameras"] = world.cameras.cpu().numpy()
    if world.groups is not None:
        record["groups"] = world.groups.cpu().numpy()
    if telemetry is not None:
        telemetry.end(out)
    return record


def env_record(record: Record, env: int) -> Record:
    """The record of one env (keeping a batch axis of size 1)."""
    out = dict(record)
    for key in _PER_ENV:
        if key in out:
            out[key] = record[key][env:env + 1]
    for key in _PER_STEP:
        out[key] = record[key][:, env:env + 1]
    return out


def save_record(record: Record, path: str | Path) -> Path:
    """Write ``record`` as a compressed npz file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **record)
    return path


def load_record(path: str | Path) -> Record:
    """Read a record written by :func:`save_record`."""
    with np.load(path) as data:
        return {key: data[key] for key in data.files}
