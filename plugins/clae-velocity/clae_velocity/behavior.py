"""The velocity behavior: every robot tracks a CBF-filtered minimum-snap reference velocity."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import torch

from clae_sdk.interfaces import Behavior, GoalShare, start_distance
from clae_sdk.policies.expert import ExpertPilot
from clae_velocity.cbf import CBFConfig
from clae_velocity.metrics import velocity_errors
from clae_velocity.reference import ReferenceConfig, ReferencePlan, plan_world, reference_velocity
from clae_velocity.tracking import VelocityTracking


@dataclass(frozen=True)
class VelocityConfig:
    """Settings of the behavior: reward weights, reference drawing, CBF filter, seed."""

    w_track: float = 2.0
    """weight of the tracking term -|v - v*|_1"""
    w_goal: float = 0.0
    """weight of the goal term -|g - p| / |g0 - p0| (0, the default: tracking only)"""
    teacher_gain: float = 1.0
    """the teacher of the distillation (``teacher_thrusts``) flies ``v* + K (v* - v)``
    with this ``K``"""
    seed: int = 0
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    cbf: CBFConfig = field(default_factory=CBFConfig)


@dataclass
class VelocityContext:
    """Per-episode task context, batch-first over envs: the reference ``plan`` [E, N],
    the settings to turn it into ``v*`` and ``start_distance`` [E, N] (for the goal term).
    ``v*`` is computed once per simulator state and cached (keyed on the state's
    underlying batch object and its tick). It is a target and carries no gradient: a warm
    start through the simulator moves ``v`` toward ``v*``, never ``v*`` (through its
    position feedback and the CBF) toward ``v``."""

    plan: ReferencePlan
    reference: ReferenceConfig
    cbf: CBFConfig
    start_distance: torch.Tensor
    _cache: tuple[Any, torch.Tensor, torch.Tensor] | None = field(
        default=None, init=False, repr=False, compare=False)

    def reference_velocity(self, state: Any) -> torch.Tensor:
        """[E, N, 3] ``v* = CBF(v_ref(t) + k_p (p_ref(t) - p))`` for ``state``."""
        key = getattr(state, "batch", state)
        tick = getattr(state, "tick", None)
        tick = state.time if tick is None else tick
        if self._cache is not None and self._cache[0] is key and torch.equal(self._cache[1], tick):
            return self._cache[2]
        with torch.no_grad():
            value = reference_velocity(self.plan, state, self.reference, self.cbf)
        self._cache = (key, tick.clone(), value)
        return value

    def replace_envs(self, env_ids: torch.Tensor, fresh: ReferencePlan,
                     start: torch.Tensor) -> VelocityContext:
        """A context whose envs ``env_ids`` take the plan ``fresh`` and start distances
        ``start`` (batch ``len(env_ids)``)."""
        ids = torch.as_tensor(env_ids, dtype=torch.long, device=self.plan.speed.device)

        def put(old: torch.Tensor, new: torch.Tensor) -> torch.Tensor:
            return old.index_copy(0, ids, new.to(old.device, old.dtype))

        return VelocityContext(self.plan.map(put, fresh), self.reference, self.cbf,
                               put(self.start_distance, start))


class VelocityBehavior(Behavior):
    """Track ``v*``: task reward ``-w_track |v - v*|_1`` (``- w_goal |g - p| / |g0 - p0|``
    where ``w_goal`` is set); head ``[v - v*, p, g]`` [E, N, 9]."""

    name = "velocity"
    scenario = "o_random"
    head_dim = 9
    task_term_names = ("velocity_tracking", "goal_share")
    probe_metrics = ("velocity_x", "velocity_y", "velocity_z", "speed")

    def __init__(self, config: VelocityConfig | None = None):
        self.config = config or VelocityConfig()
        self.tracking = VelocityTracking()
        self.goal = GoalShare()
        self.pilot = ExpertPilot()
        self.generator = torch.Generator().manual_seed(self.config.seed)

    def seed(self, seed: int) -> None:
        """Restart the reference draws: the same seed and resets give the same references."""
        self.generator.manual_seed(seed)

    def reset(self, state: Any, world: Any, generator: torch.Generator | None = None
              ) -> VelocityContext:
        """References of every env from ``world`` (starts, goals, cylinders)."""
        reference = plan_world(world, self.config.reference, generator or self.generator)
        start = start_distance(world).to(reference.speed.device)
        return VelocityContext(reference, self.config.reference, self.config.cbf, start)

    def reset_envs(self, state: Any, world: Any, context: VelocityContext,
                   env_ids: Sequence[int] | torch.Tensor,
                   generator: torch.Generator | None = None) -> VelocityContext:
        """New references for the envs ``env_ids`` of the (full) ``world``; others kept."""
        ids = torch.as_tensor(env_ids, dtype=torch.long, device=world.starts.device)
        part = _subworld(world, ids)
        sub = plan_world(part, self.config.reference, generator or self.generator)
        return context.replace_envs(ids, sub, start_distance(part))

    def reference_velocity(self, state: Any, context: VelocityContext) -> torch.Tensor:
        """[E, N, 3] ``v*`` (cached per simulator tick)."""
        return context.reference_velocity(state)

    def head(self, state: Any, context: VelocityContext) -> torch.Tensor:
        """[E, N, 9] ``[v - v*, p, g]``."""
        v_star = context.reference_velocity(state)
        return torch.cat([state.vel - v_star, state.pos, state.goals], -1)

    def task_reward(self, state: Any, context: VelocityContext
                    ) -> list[tuple[float, torch.Tensor]]:
        """``[(w_track, -|v - v*|_1)]``, and ``(w_goal, goal share)`` where ``w_goal`` is set."""
        terms = [(self.config.w_track, self.tracking.compute(state, context))]
        if self.config.w_goal:
            terms.append((self.config.w_goal, self.goal.compute(state, context)))
        return terms

    def teacher_thrusts(self, state: Any, obs: torch.Tensor, context: VelocityContext
                        ) -> torch.Tensor:
        """[E, N, 4] the thrusts of the expert pilot's cascaded controller (the one the base
        policy imitates) flying ``v* + K (v* - v)``, ``K = teacher_gain``: the teacher of
        the steering policy's distillation (:mod:`clae_sdk.steering.distill`)."""
        self.pilot.to(obs.device)
        v_star = context.reference_velocity(state)
        return self.pilot.track(obs, v_star + self.config.teacher_gain * (v_star - state.vel))

    def record_columns(self, state: Any, context: VelocityContext) -> dict[str, torch.Tensor]:
        """The per-step columns :meth:`metrics` and the probe metrics read."""
        return {"velocity": state.vel, "reference_velocity": context.reference_velocity(state)}

    def metrics(self, record: Mapping[str, torch.Tensor]) -> dict[str, float]:
        """Mean velocity errors (m/s), :func:`~clae_velocity.metrics.velocity_errors`."""
        return velocity_errors(record)


def _subworld(world: Any, ids: torch.Tensor) -> Any:
    """The envs ``ids`` of a world (the fields :func:`plan_world` reads)."""
    return replace(world, starts=world.starts[ids], goals=world.goals[ids],
                   obstacles=world.obstacles[ids],
                   cameras=None if world.cameras is None else world.cameras[ids])
