"""The batched simulator: ``num_envs`` worlds of ``num_drones`` Crazyflies as torch tensors."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import fields

import numpy as np
import torch

from clae_sdk.sim.clearance import proximity_penalty
from clae_sdk.sim.noise import NoiseSource
from clae_sdk.sim.observations import obs_dim
from clae_sdk.sim.outcomes import Outcomes, outcomes
from clae_sdk.sim.params import CrazyflieParams, SimConfig
from clae_sdk.sim.rotation import orthonormalize, yaw_matrix
from clae_sdk.sim.scenario import Scenario, resolve_scenario
from clae_sdk.sim.seeding import derive_seed
from clae_sdk.sim.state import BatchState, SimState, batch_layout
from clae_sdk.sim.step import Stages, StepContext, control_step, observation
from clae_sdk.sim.world import World

SPAWN_YAW_NOISE = 0.5  # rad, half-width of the heading noise around "facing the origin"
_NOT_PER_ENV = {"groups", "obstacle_radius", "camera_radius", "control_dt"}


class Simulator:
    """QuadSwarm-faithful swarm simulator, stepped for all envs and drones at once.

    ``step(actions)`` takes [E, N, 4] actions in [-1, 1] and returns ``(obs, info)`` with
    [E, N, 40] observations; ``info["done"]`` [E] marks envs whose 15 s episode has ended.
    Envs are never reset automatically: call ``reset(env_ids=...)`` (a done env that is
    stepped again goes on integrating and its tick keeps counting). ``state`` is the
    structured :class:`SimState`; ``world`` the current episodes' :class:`World`.
    ``noise=False`` gives deterministic evaluation physics; ``compile=True`` wraps the step in
    ``torch.compile`` (falls back to eager with a warning if compiling fails).
    Extra keyword arguments override :class:`SimConfig` fields (e.g. ``episode_seconds=1``).
    """

    def __init__(self, num_envs: int = 1, num_drones: int = 8,
                 scenario: str | Scenario = "o_random", *, noise: bool = True,
                 downwash: bool | None = None, seed: int = 0,
                 device: torch.device | str = "cpu", compile: bool = False,
                 params: CrazyflieParams | None = None, **config: float):
        known = {f.name for f in fields(SimConfig)} - {"num_envs", "num_drones", "noise",
                                                         "downwash"}
        unknown = sorted(set(config) - known)
        if unknown:
            raise TypeError(f"unknown simulator setting(s) {unknown}; accepted: {sorted(known)}")
        if num_envs < 1 or num_drones < 1:
            raise ValueError(f"num_envs and num_drones must be >= 1, got {num_envs}, {num_drones}")
        self.config = SimConfig(num_envs=num_envs, num_drones=num_drones, noise=noise,
                                downwash=downwash, **config)
        self.params = params or CrazyflieParams()
        self.device = torch.device(device)
        self.scenario = resolve_scenario(scenario)
        skip_idle = self.device.type == "cpu"  # host checks are free there
        self.generator = torch.Generator(device=self.device)
        self._noise = NoiseSource(num_envs, num_drones, noise, self.generator, self.device,
                                  lazy=skip_idle)
        self.ctx = StepContext.build(self.config, self.params, self.device, skip_idle,
                                     self._noise.fresh_responses if skip_idle else None)
        self._eager = Stages.bind(self.ctx)
        self._compiled = compile
        self._stages = Stages(*(torch.compile(f, dynamic=False) for f in self._eager)) \
            if compile else self._eager
        self._steps = 0
        self._reorth_every = max(1, round(self.config.reorthonormalize_seconds
                                          / self.config.control_dt))
        self.seed = seed
        self.episode = [0] * num_envs
        self.batch: BatchState
        self.obs: torch.Tensor
        self.reset(seed=seed)

    @property
    def num_envs(self) -> int:
        return self.config.num_envs

    @property
    def num_drones(self) -> int:
        return self.config.num_drones

    @property
    def obs_dim(self) -> int:
        """Observation length per drone (40)."""
        return obs_dim(self.config.num_neighbors)

    @property
    def state(self) -> SimState:
        """The structured state in ``envs x drones x ...`` order (views; do not modify)."""
        return SimState(self.batch)

    @property
    def world(self) -> World:
        """The current episodes' world."""
        s = self.state
        return World(s.obstacles, s.obstacle_radius, s.starts, s.goals, s.cameras,
                     s.camera_radius, s.groups)

    # ---------------------------------------------------------------------- reset
    def reset(self, seed: int | None = None,
              env_ids: Sequence[int] | torch.Tensor | None = None) -> torch.Tensor:
        """Start new episodes; return the [E, N, 40] observations of all envs.

        With ``seed``: reseed the step noise and restart episode counting (episode 0) for the
        reset envs. Without: each reset env moves on to its next episode. The world of env
        ``i`` in episode ``e`` is drawn from ``derive_seed(seed, e, i)`` (see ``seeding``).
        """
        ids = list(range(self.num_envs)) if env_ids is None else [int(i) for i in env_ids]
        if seed is not None:
            self.seed = seed
            self.generator.manual_seed(derive_seed(seed))
        for i in ids:
            self.episode[i] = 0 if seed is not None else self.episode[i] + 1
        sampled = [self._sample_world(i) for i in ids]
        world = World.cat([w for w, _ in sampled]).to(self.device)
        world.check(len(ids), self.num_drones)
        fresh = self._initial_state(world, torch.cat([yaw for _, yaw in sampled]))
        if ids == list(range(self.num_envs)):
            self.batch = fresh
        else:
            self._scatter(ids, fresh)
        return self.observe()

    def _sample_world(self, env: int) -> tuple[World, torch.Tensor]:
        """The scenario's world for ``env`` plus spawn noise, and the [1, N] start headings."""
        gen = torch.Generator().manual_seed(derive_seed(self.seed, self.episode[env], env))
        world = self.scenario.sample(gen, 1, self.num_drones, "cpu")
        yaw_noise = torch.zeros(world.starts.shape[:2])
        if self.config.noise:
            box = self.config.spawn_noise_xy
            starts = world.starts + box * (2 * torch.rand(world.starts.shape, generator=gen) - 1)
            starts[..., 2] = starts[..., 2].clamp_min(self.config.spawn_min_z)
            world.starts = starts
            yaw_noise = SPAWN_YAW_NOISE * (2 * torch.rand(yaw_noise.shape, generator=gen) - 1)
        yaw = torch.atan2(-world.starts[..., 1], -world.starts[..., 0]) + yaw_noise
        return world, yaw

    def _initial_state(self, world: World, yaw: torch.Tensor) -> BatchState:
        """Batch-last state at rest at the starts, motors spinning at hover thrust."""
        e, n, o = world.num_envs, self.num_drones, world.obstacles.shape[1]
        dev = self.device

        def last(t: torch.Tensor | None) -> torch.Tensor | None:  # [E, M, k] -> [k, M, E]
            return None if t is None else t.permute(2, 1, 0).contiguous()

        def flags(*shape: int, dtype=torch.bool) -> torch.Tensor:
            return torch.zeros(*shape, e, dtype=dtype, device=dev)

        starts = last(world.starts)
        return BatchState(
            pos=starts.clone(), vel=torch.zeros(3, n, e, device=dev),
            rot=yaw_matrix(yaw.to(dev).T.contiguous()), omega=torch.zeros(3, n, e, device=dev),
            motor=torch.full((4, n, e), math.sqrt(self.params.hover_u), device=dev),
            thrust_noise=torch.zeros(4, n, e, device=dev),
            goals=last(world.goals), starts=starts, obstacles=last(world.obstacles),
            obstacle_radius=world.obstacle_radius, cameras=last(world.cameras),
            camera_radius=world.camera_radius, groups=world.groups,
            drone_contact=flags(n, n), obstacle_contact=flags(n, o), wall_contact=flags(n),
            on_floor=flags(n), new_drone_collision=flags(n), new_obstacle_collision=flags(n),
            new_wall_contact=flags(n), new_floor_contact=flags(n),
            ep_drone_collisions=flags(n, dtype=torch.int32),
            ep_obstacle_collisions=flags(n, dtype=torch.int32),
            ep_wall_contacts=flags(n, dtype=torch.int32),
            ep_floor_contacts=flags(n, dtype=torch.int32),
            tick=torch.zeros(e, dtype=torch.int64, device=dev),
            control_dt=self.config.control_dt,
        )

    def _scatter(self, ids: list[int], fresh: BatchState) -> None:
        """Write the reset envs (last axis) of ``fresh`` into the current state."""
        if fresh.obstacles.shape[1] != self.batch.obstacles.shape[1]:
            raise ValueError("the scenario changed its obstacle count between episodes")
        index = torch.tensor(ids, device=self.device)
        values = {}
        for name in BatchState._fields:
            old, new = getattr(self.batch, name), getattr(fresh, name)
            if name in _NOT_PER_ENV or old is None:
                values[name] = new
            else:
                values[name] = old.index_copy(old.dim() - 1, index, new)
        self.batch = BatchState(**values)

    # ----------------------------------------------------------------------- step
    def step(self, actions: torch.Tensor | np.ndarray) -> tuple[torch.Tensor, dict]:
        """Apply [E, N, 4] actions for one 10 ms control step; return ``(obs, info)``.

        ``info``: ``done`` [E]; ``nonfinite_actions`` [E, N] (non-finite entries act as -1,
        motor off, and never reach the state); the new-contact flags [E, N] of this step.
        """
        actions = torch.as_tensor(actions)
        expected = (self.num_envs, self.num_drones, 4)
        if tuple(actions.shape) != expected:
            raise ValueError(f"actions must have shape {expected} (num_envs, num_drones, 4), "
                             f"got {tuple(actions.shape)}")
        actions = actions.to(device=self.device, dtype=torch.float32)
        actions = actions.permute(2, 1, 0).contiguous()  # batch-last [4, N, E]
        batch, obs, nonfinite = self._call_step(self.batch, actions, self._noise.draw())
        self._steps += 1
        if self._steps % self._reorth_every == 0:
            batch = batch._replace(rot=orthonormalize(batch.rot))
        self.batch, self.obs = batch, obs
        state = self.state
        info = {
            "done": batch.tick >= self.config.episode_steps,
            "nonfinite_actions": nonfinite.T,
            "new_drone_collision": state.new_drone_collision,
            "new_obstacle_collision": state.new_obstacle_collision,
            "new_wall_contact": state.new_wall_contact,
            "new_floor_contact": state.new_floor_contact,
        }
        return obs, info

    def detach(self) -> None:
        """Cut the autograd graph at the current state and observations.

        The step is differentiable (gradients flow from the state back to the actions of
        earlier steps); backpropagation through time in windows calls this between them.
        """
        self.batch = BatchState(*(value.detach() if isinstance(value, torch.Tensor) else value
                                  for value in self.batch))
        self.obs = self.obs.detach()

    def set_state(self, **values: torch.Tensor) -> None:
        """Overwrite state fields given in the public layout (e.g. ``vel=`` [E, N, 3]).

        For tests and custom initial conditions; call :meth:`observe` afterwards for fresh
        observations. Shapes must match the current ones.
        """
        updates = {}
        for name, value in values.items():
            new = batch_layout(name, torch.as_tensor(value, device=self.device))
            old = getattr(self.batch, name)
            if isinstance(old, torch.Tensor):
                if new.shape != old.shape:
                    raise ValueError(f"{name} has shape {tuple(value.shape)}, expected "
                                     f"{tuple(getattr(self.state, name).shape)}")
                new = new.to(old.dtype)
            updates[name] = new
        self.batch = self.batch._replace(**updates)

    def observe(self) -> torch.Tensor:
        """[E, N, 40] observations of the current state (fresh sensor noise if noise is on)."""
        self.obs = observation(self.batch, self.ctx, self._noise.draw())
        return self.obs

    def proximity_penalty(self, margin: float, lookahead: float = 0.0) -> torch.Tensor:
        """[E, N] smooth penalty of every gap to a teammate or an obstacle under ``margin``
        metres, ``lookahead`` seconds ahead (:mod:`clae_sdk.sim.clearance`; differentiable,
        for warm starts)."""
        return proximity_penalty(self.batch, self.ctx.arm, self.ctx.eye, margin, lookahead).T

    def outcomes(self) -> Outcomes:
        """Goal distance, collision-free and success of the current episodes."""
        return outcomes(self.state, self.config.success_radius)

    # ----------------------------------------------------------------- checkpoint
    def state_dict(self) -> dict:
        """Everything needed to continue bit-identically: state, observations, RNG, counters."""
        batch = {k: v.clone() if isinstance(v, torch.Tensor) else v
                 for k, v in self.batch._asdict().items()}
        return {"batch": batch, "obs": self.obs.clone(), "generator": self.generator.get_state(),
                "steps": self._steps, "episode": list(self.episode), "seed": self.seed}

    def load_state_dict(self, state: dict) -> None:
        """Restore a :meth:`state_dict` (tensors may arrive on any device)."""
        batch = {k: v.to(self.device) if isinstance(v, torch.Tensor) else v
                 for k, v in state["batch"].items()}
        self.batch = BatchState(**batch)
        self.obs = state["obs"].to(self.device)
        self.generator.set_state(state["generator"].cpu())
        self._steps, self.seed = int(state["steps"]), int(state["seed"])
        self.episode = [int(e) for e in state["episode"]]

    # -------------------------------------------------------------------- compile
    def _call_step(self, state, actions, draws):
        """(state, observations, non-finite counts) from the eager or compiled stages."""
        try:
            return control_step(state, actions, draws, self.ctx, self._stages)
        except Exception as exc:  # inductor needs a working C compiler; eager always works
            if not self._compiled:
                raise
            warnings.warn(f"torch.compile failed ({type(exc).__name__}: {exc}); "
                          "running the simulator step eagerly", RuntimeWarning, stacklevel=3)
            self._stages, self._compiled = self._eager, False
            return self._call_step(state, actions, draws)
