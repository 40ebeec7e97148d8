"""Driving the simulator with the SDK's closed loop (torch) or with the C core."""

from __future__ import annotations

import numpy as np
import torch
from fw_reference import POINT, edit_form, edit_target

from clae_sdk.behavior import behavior_generator, reset_behavior
from clae_sdk.plugins import get
from clae_sdk.sim.core import Simulator

CONTROL_MS = 10
# base-policy steps a formation episode flies before steering starts: the square starts
# put every robot's two side teammates at exactly equal distances, and torch.topk orders
# exact ties by its selection algorithm, the core by peer id (firmware/README.md), so the
# steering observations would differ in the order of those two rows until the squares
# deform (a few steps)
WARMUP_STEPS = {"formation": 30}


def new_sim(seed: int, num_drones: int = 8, scenario: str = "o_random") -> Simulator:
    return Simulator(1, num_drones, scenario, noise=False, seed=seed)


@torch.no_grad()
def bundle_sim(bundle, seed: int, num_drones: int = 8) -> Simulator:
    """The simulator a steering bundle flies in: its behavior's scenario (``o_random``,
    ``square_to_square``, ``cameras``), noise off, after the behavior's warm-up steps of
    the base policy (WARMUP_STEPS)."""
    behavior = get("behaviors", bundle.steer.behavior)
    sim = new_sim(seed, num_drones, behavior.scenario)
    for _ in range(WARMUP_STEPS.get(behavior.name, 0)):
        sim.step(bundle.policy(sim.obs))
    return sim


def reference_velocity(behavior, state, context) -> torch.Tensor | None:
    """v* of the velocity behavior; None (the core reads zeros) for the others."""
    ref = getattr(behavior, "reference_velocity", None)
    return None if ref is None else ref(state, context)


def torch_loop(bundle, sim: Simulator, seed: int):
    """The SDK's ClosedLoopMethod on ``sim`` and its behavior context (the bundle's
    action_repeat: the actor every K-th step, its params held in between)."""
    from clae_sdk.steering.methods import ClosedLoopMethod

    behavior = get("behaviors", bundle.steer.behavior)
    method = ClosedLoopMethod("clae", bundle.steer.actor, bundle.policy, POINT,
                              edit_form(bundle), edit_target(bundle), behavior,
                              action_repeat=bundle.steer.action_repeat, fade=bundle.steer.fade)
    context = reset_behavior(behavior, sim.state, sim.world, behavior_generator(seed))
    method.start(sim, behavior, context)
    return method, behavior, context


class CSwarm:
    """Env 0 of a simulator flown by the host-compiled core (robot i is drone i, peer id i;
    every robot hears every other's true state and formation group each step, as the P2P
    broadcast would carry). The world's obstacles and cameras are the a-priori lists; the
    robots' groups are the world's (0 without), s* the behavior context's ``side``."""

    def __init__(self, core, sim: Simulator, context=None):
        self.core = core
        world = sim.world
        core.swarm_reset(sim.num_drones)
        obstacles = world.obstacles[0].numpy()
        assert core.set_obstacles(obstacles, len(obstacles), world.obstacle_radius) == 0
        cameras = np.zeros((0, 4)) if world.cameras is None else world.cameras[0].numpy()
        assert core.set_cameras(cameras, len(cameras), world.camera_radius) == 0
        groups = (np.zeros(sim.num_drones, int) if world.groups is None
                  else world.groups.numpy())
        side = float(getattr(context, "side", 0.5))
        for i, group in enumerate(groups):
            core.set_formation(i, int(group), side)

    def step(self, sim: Simulator, v_ref: torch.Tensor | None, tick: int,
             steer: bool = True) -> dict[str, np.ndarray]:
        s = sim.state
        n = sim.num_drones
        v = np.zeros((n, 3), np.float32) if v_ref is None else v_ref[0].numpy()
        return self.core.swarm_step(s.pos[0].numpy(), s.vel[0].numpy(),
                                    s.rot[0].reshape(n, 9).numpy(), s.omega[0].numpy(),
                                    s.goals[0].numpy(), v, CONTROL_MS * tick, steer)
