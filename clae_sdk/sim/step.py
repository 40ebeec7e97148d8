"""One 100 Hz control step of all envs: integrate, detect contacts, respond, observe.

No stage loops over envs or drones. :func:`integrate` (sanitize actions, OU thrust noise,
``substeps`` physics substeps) and :func:`observation` are pure and branch-free, the parts
``torch.compile`` fuses well; :func:`detect` finds new contacts and :func:`respond` applies
downwash, landing, drone-drone, drone-obstacle and wall responses to them and updates the
episode counters. All tensors are batch-last (see ``clae_sdk.sim.state``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import torch

from clae_sdk.sim import collisions, responses
from clae_sdk.sim.downwash import downwash, downwash_mask
from clae_sdk.sim.dynamics import Airframe, motor_filter, substep
from clae_sdk.sim.geometry import Relative, relative
from clae_sdk.sim.noise import Draws
from clae_sdk.sim.observations import observe
from clae_sdk.sim.params import CrazyflieParams, SimConfig
from clae_sdk.sim.sdf import grid_offsets
from clae_sdk.sim.state import BatchState
from clae_sdk.sim.vec import sqrt


@dataclass(frozen=True)
class StepContext:
    """Constants of the step: model tensors and settings (captured by ``torch.compile``).

    ``skip_idle``: run each response only for the envs with a new contact (found with a
    host check, free on CPU); off on accelerators, where responses run on the whole batch so
    that no step waits for the host. ``refresh`` (with ``skip_idle``) draws a response's
    random numbers, for those envs only, just before it runs.
    """

    frame: Airframe
    arm: float
    dt: float
    substeps: int
    tau: float
    low: torch.Tensor  # [3, 1, 1]
    high: torch.Tensor  # [3, 1, 1]
    eye: torch.Tensor  # [N, N, 1] bool
    offsets: torch.Tensor
    sensor_std: torch.Tensor  # [9, 1, 1]
    num_neighbors: int
    noise: bool
    downwash: bool
    ou_theta: float
    ou_sigma: float
    skip_idle: bool
    refresh: Callable[[Draws], Draws] | None = None

    @staticmethod
    def build(cfg: SimConfig, params: CrazyflieParams, device: torch.device, skip_idle: bool,
              refresh: Callable[[Draws], Draws] | None = None) -> StepContext:
        def column(values):
            return torch.tensor(values, device=device).view(-1, 1, 1)

        return StepContext(
            frame=Airframe.build(params, device), arm=params.arm, dt=cfg.dt,
            substeps=cfg.substeps, tau=min(1.0, 4.0 * cfg.dt / params.motor_damp_time),
            low=column(cfg.room_low), high=column(cfg.room_high),
            eye=torch.eye(cfg.num_drones, dtype=torch.bool, device=device).unsqueeze(-1),
            offsets=grid_offsets(cfg.sdf_offset, device),
            sensor_std=column([cfg.sensor_noise_pos] * 3 + [cfg.sensor_noise_vel] * 3
                              + [cfg.sensor_noise_gyro] * 3),
            num_neighbors=cfg.num_neighbors, noise=cfg.noise, downwash=cfg.use_downwash,
            ou_theta=cfg.thrust_noise_theta, ou_sigma=cfg.thrust_noise_sigma,
            skip_idle=skip_idle, refresh=refresh,
        )


def sanitize(actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Normalized thrust ``u = (clip(a) + 1) / 2`` from [4, N, E] actions, and the [N, E]
    count of non-finite entries, which act as -1 (motor off)."""
    finite = torch.isfinite(actions)
    a = torch.where(finite, actions, -1.0).clamp(-1.0, 1.0)
    return 0.5 * (a + 1.0), (~finite).sum(0)


class Contacts(NamedTuple):
    """Contacts that started this step (batch-last masks)."""

    floor: torch.Tensor  # [N, E]
    drone: torch.Tensor  # [N, N, E]
    obstacle: torch.Tensor  # [N, O, E]
    wall: torch.Tensor  # [N, E]
    downwash: torch.Tensor | None  # [N (upper), N (lower), E], None when downwash is off


class Motion(NamedTuple):
    """Kinematic state after the physics substeps of one control step (batch-last)."""

    pos: torch.Tensor
    vel: torch.Tensor
    rot: torch.Tensor
    omega: torch.Tensor
    motor: torch.Tensor
    thrust_noise: torch.Tensor
    nonfinite: torch.Tensor  # [N, E] non-finite action entries


def integrate(state: BatchState, actions: torch.Tensor, draws: Draws,
              ctx: StepContext) -> Motion:
    """Run the physics substeps of one control step for [4, N, E] actions."""
    u, nonfinite = sanitize(actions)
    sqrt_u = sqrt(u)
    thrust_noise, noise_term = state.thrust_noise, None
    if ctx.noise:  # OU process, drawn once per control step, multiplicative on the command
        thrust_noise = (1.0 - ctx.ou_theta) * thrust_noise + ctx.ou_sigma * draws.thrust
        noise_term = u * thrust_noise
    pos, vel, rot, omega, motor = state.pos, state.vel, state.rot, state.omega, state.motor
    for _ in range(ctx.substeps):
        motor, thrust = motor_filter(motor, sqrt_u, ctx.tau, noise_term)
        pos, vel, rot, omega = substep(pos, vel, rot, omega, thrust, ctx.frame, ctx.dt,
                                       ctx.low, ctx.high)
    return Motion(pos, vel, rot, omega, motor, thrust_noise, nonfinite)


def detect(state: BatchState, motion: Motion,
           ctx: StepContext) -> tuple[BatchState, Relative, Contacts]:
    """Moved state (contacts in force updated), its relative geometry and the new contacts."""
    pos = motion.pos
    rel = relative(pos, state.obstacles)
    on_floor = pos[2] <= ctx.frame.floor_z
    drone_contact = collisions.drone_contacts(rel.dist, ctx.arm, ctx.eye)
    obstacle_contact = collisions.obstacle_contacts(rel.dist_xy, ctx.arm, state.obstacle_radius)
    wall_contact = collisions.wall_contacts(pos, ctx.low, ctx.high)
    new = Contacts(
        floor=collisions.fresh(on_floor, state.on_floor),
        drone=collisions.fresh(drone_contact, state.drone_contact),
        obstacle=collisions.fresh(obstacle_contact, state.obstacle_contact),
        wall=collisions.fresh(wall_contact, state.wall_contact),
        downwash=downwash_mask(motion.rot, rel.dp, rel.dist) if ctx.downwash else None,
    )
    moved = state._replace(pos=pos, vel=motion.vel, rot=motion.rot, omega=motion.omega,
                           motor=motion.motor, thrust_noise=motion.thrust_noise,
                           drone_contact=drone_contact, obstacle_contact=obstacle_contact,
                           wall_contact=wall_contact, on_floor=on_floor)
    return moved, rel, new


def respond(state: BatchState, rel: Relative, new: Contacts, draws: Draws,
            ctx: StepContext) -> BatchState:
    """Apply downwash and the responses to new contacts; count them; advance the tick."""
    pos, vel, rot, omega, motor = state.pos, state.vel, state.rot, state.omega, state.motor
    if new.downwash is not None:
        vel, omega = _respond(downwash, new.downwash, ctx, (vel, omega), vel, omega, rot,
                              rel.dist, new.downwash, draws, ctx.dt * ctx.substeps)
    vel, omega, rot, motor = _respond(responses.floor, new.floor, ctx, (vel, omega, rot, motor),
                                      vel, omega, rot, motor, new.floor, draws)
    vel, omega = _respond(responses.drone_drone, new.drone, ctx, (vel, omega), vel, omega, rot,
                          rel.dp, rel.dist, new.drone, draws)
    vel, omega = _respond(responses.obstacle, new.obstacle, ctx, (vel, omega), vel, omega, rot,
                          rel.dx, rel.dy, rel.dist_xy, new.obstacle, draws)
    vel, omega = _respond(responses.wall, new.wall, ctx, (vel, omega), pos, vel, omega, rot,
                          new.wall, ctx.low, ctx.high, draws)
    drone_any, obstacle_any = new.drone.any(1), new.obstacle.any(1)
    return state._replace(
        vel=vel, rot=rot, omega=omega, motor=motor,
        new_drone_collision=drone_any, new_obstacle_collision=obstacle_any,
        new_wall_contact=new.wall, new_floor_contact=new.floor,
        ep_drone_collisions=state.ep_drone_collisions + drone_any.int(),
        ep_obstacle_collisions=state.ep_obstacle_collisions + obstacle_any.int(),
        ep_wall_contacts=state.ep_wall_contacts + new.wall.int(),
        ep_floor_contacts=state.ep_floor_contacts + new.floor.int(),
        tick=state.tick + 1,
    )


def observation(state: BatchState, ctx: StepContext, draws: Draws,
                rel: Relative | None = None) -> torch.Tensor:
    """[E, N, obs_dim] observations of ``state`` (``rel``: its geometry, if already known)."""
    if rel is None:
        rel = relative(state.pos, state.obstacles)
    sensor = draws.sensor if ctx.noise else None
    return observe(state.pos, state.vel, state.rot, state.omega, state.goals,
                   state.obstacle_radius, rel, ctx.eye, ctx.offsets, ctx.num_neighbors, sensor,
                   ctx.sensor_std)


class Stages(NamedTuple):
    """The stages ``torch.compile`` fuses well (eager or compiled), bound to a context."""

    integrate: Callable[..., Motion]
    observe: Callable[..., torch.Tensor]

    @staticmethod
    def bind(ctx: StepContext) -> Stages:
        def integrate_fn(state, actions, draws):
            return integrate(state, actions, draws, ctx)

        def observe_fn(state, draws, rel):
            return observation(state, ctx, draws, rel)

        return Stages(integrate_fn, observe_fn)


def control_step(state: BatchState, actions: torch.Tensor, draws: Draws, ctx: StepContext,
                 stages: Stages | None = None) -> tuple[BatchState, torch.Tensor, torch.Tensor]:
    """One step with [4, N, E] actions: (state, [E, N, obs_dim] observations, [N, E] count
    of non-finite action entries). ``stages``: compiled stages to use instead of eager ones."""
    stages = stages or Stages.bind(ctx)
    motion = stages.integrate(state, actions, draws)
    moved, rel, new = detect(state, motion, ctx)
    state = respond(moved, rel, new, draws, ctx)
    return state, stages.observe(state, draws, rel), motion.nonfinite


def _respond(fn: Callable[..., tuple], new: torch.Tensor, ctx: StepContext,
             targets: tuple[torch.Tensor, ...], *args) -> tuple[torch.Tensor, ...]:
    """``fn(*args)``, whose outputs replace ``targets``. With ``ctx.skip_idle`` it runs only on
    the envs (last axis) where ``new`` has a contact, with fresh random numbers for them."""
    if not ctx.skip_idle:
        return fn(*args)
    num_envs = new.shape[-1]
    envs = new.reshape(-1, num_envs).any(0).nonzero().squeeze(1)
    if envs.numel() == 0:
        return targets

    def take(a):
        if isinstance(a, Draws):
            part = Draws(*(take(x) for x in a))
            return ctx.refresh(part) if ctx.refresh is not None else part
        if isinstance(a, torch.Tensor) and a.dim() > 0 and a.shape[-1] == num_envs:
            return a.index_select(a.dim() - 1, envs)
        return a

    out = fn(*(take(a) for a in args))
    return tuple(t.index_copy(t.dim() - 1, envs, o) for t, o in zip(targets, out, strict=True))
