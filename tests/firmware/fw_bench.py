"""Inputs for the Cortex-M4 benchmark and the host results they must reproduce: the
robots of a simulator state (o_random, or a formation / camera scenario; noise off) after
some base-policy flight."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from fw_target import write_bench_inputs

from clae_sdk.behavior import behavior_generator, reset_behavior
from clae_sdk.plugins import get
from clae_sdk.policies.checkpoint import SHIPPED_DIR, load_policy
from clae_sdk.sim.core import Simulator


@torch.no_grad()
def recorded_robots(seed: int = 5, steps: int = 200, drones: int = 8,
                    scenario: str = "o_random") -> dict:
    """Every robot of one mid-flight state: own state, goal, v*, formation group (0 without)
    and s* = 0.5 m, the others and their groups, the obstacles and cameras (none without)."""
    policy = load_policy(SHIPPED_DIR)
    sim = Simulator(1, drones, scenario, noise=False, seed=seed)
    behavior = get("behaviors", "velocity")
    context = reset_behavior(behavior, sim.state, sim.world, behavior_generator(seed))
    for _ in range(steps):
        sim.step(policy(sim.obs))
    s, world = sim.state, sim.world
    v_ref = behavior.reference_velocity(s, context)[0]
    groups = np.zeros(drones, int) if world.groups is None else world.groups.numpy()
    robots = []
    for i in range(drones):
        others = [j for j in range(drones) if j != i]
        robots.append({"pos": s.pos[0, i].numpy(), "vel": s.vel[0, i].numpy(),
                       "rot": s.rot[0, i].reshape(9).numpy(), "omega": s.omega[0, i].numpy(),
                       "goal": s.goals[0, i].numpy(), "v_ref": v_ref[i].numpy(),
                       "group": int(groups[i]), "side": 0.5,
                       "peer_pos": s.pos[0, others].numpy(),
                       "peer_vel": s.vel[0, others].numpy(), "peer_group": groups[others]})
    cameras = np.zeros((0, 4)) if world.cameras is None else world.cameras[0].numpy()
    return {"robots": robots, "obstacles": s.obstacles[0].numpy(),
            "radius": float(s.obstacle_radius), "cameras": cameras,
            "camera_radius": float(world.camera_radius)}


def write_inputs(directory: Path, recorded: dict) -> Path:
    return write_bench_inputs(directory, recorded["robots"], recorded["obstacles"],
                              recorded["radius"], recorded["cameras"],
                              recorded["camera_radius"])


def host_results(core, recorded: dict,
                 flags: list[int] | None = None) -> list[tuple[np.ndarray, int]]:
    """What the benchmark prints for each robot, from the host-compiled core, as
    ``(actions, params, fused)`` and steered: of a fresh robot that heard its neighbours
    and stepped once, with its tick moved to action_repeat (firmware/bench/bench_main.c),
    the next two steps (the actor's, then a held one when action_repeat > 1); their flags
    are appended to ``flags`` when given."""
    core.set_obstacles(recorded["obstacles"], len(recorded["obstacles"]), recorded["radius"])
    core.set_cameras(recorded["cameras"], len(recorded["cameras"]), recorded["camera_radius"])
    rows = []
    for robot in recorded["robots"]:
        core.swarm_reset(1)
        core.set_formation(0, robot["group"], robot["side"])
        for j, (p, v, g) in enumerate(zip(robot["peer_pos"], robot["peer_vel"],
                                          robot["peer_group"], strict=True)):
            core.hear(0, j, p, v, 0, group=int(g))
        args = [robot[k] for k in ("pos", "vel", "rot", "omega", "goal", "v_ref")]
        core.robot_step(0, *args, now_ms=0)
        if core.dims["P"]:
            core.set_tick(0, core.dims["action_repeat"])
        for _ in range(2):
            out = core.robot_step(0, *args, now_ms=0)
            if flags is not None:
                flags.append(out["flags"])
            rows.append((np.concatenate([out["actions"], out["params"][:core.dims["P"]],
                                         out["fused"]]).astype(np.float32),
                         int(out["steered"])))
    return rows
