"""The formation behavior: two groups of four robots hold 0.5 m squares while they fly."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch

from clae_formation.geometry import (
    group_error_per_robot,
    neighbor_error,
    radial_error,
    teammate_values,
    teammates,
)
from clae_formation.metrics import formation_errors
from clae_formation.teacher import formation_nudge
from clae_formation.terms import FormationShape, combine_shape
from clae_sdk.interfaces import Behavior, GoalShare, start_distance
from clae_sdk.policies.expert import ExpertConfig, ExpertPilot

TEAMMATES = 3  # phi_1..3: every teammate of a 4-robot group, nearest first
TEAMMATE_FEATURES = 5  # xy distance, relative xy position, relative xy velocity


@dataclass(frozen=True)
class FormationConfig:
    """Target square and reward weights (DESIGN.md "Behaviors")."""

    side: float = 0.5
    """target square side s* (m)"""
    w_shape: float = 1.0
    """weight of the shape term -(0.6 E_G + 0.4 (0.75 E_nbr + 0.25 E_rad))"""
    w_goal: float = 1.0
    """weight of the goal term -|g - p| / |g0 - p0|"""
    teacher_gain: float = 1.0
    """the distillation's teacher (``teacher_thrusts``) nudges each robot by this many m/s
    per metre of teammate distance error"""
    teacher_velocity_gain: float = 0.5
    """and toward its teammates' mean velocity with this gain"""
    teacher_max_nudge: float = 0.5
    """at most this fast (m/s; the expert's goal attraction reaches 1 m/s)"""
    teacher_fade: float = 1.0
    """how far the nudge fades near a cylinder and the goal (1: to nothing, 0: not at all)"""
    teacher_max_speed: float = 1.0
    """the teacher's speed cap (m/s; the expert's, which the base policy imitates, is 1)"""


@dataclass
class FormationContext:
    """Per-episode task context: ``groups`` [N], the square ``side`` and ``start_distance``
    [E, N] (``|g0 - p0|``)."""

    groups: torch.Tensor
    side: float
    start_distance: torch.Tensor


class FormationBehavior(Behavior):
    """Hold squares of side ``s*`` per group while navigating to the goals.

    Task reward ``w_shape * shape + w_goal * goal`` (:class:`FormationShape`,
    :class:`~clae_sdk.rewards.GoalShare`). Head [E, N, 25]:
    ``[v, g - p, p, phi_1, phi_2, phi_3, s*]`` with ``phi_i`` the i-th nearest teammate's
    ``(xy distance, relative xy position, relative xy velocity)`` (teammate minus self).
    """

    name = "formation"
    scenario = "square_to_square"
    demo_scenarios = ("square_to_square", "random_to_square")
    head_dim = 3 + 3 + 3 + TEAMMATES * TEAMMATE_FEATURES + 1
    task_term_names = ("formation_shape", "goal_share")
    probe_metrics = ("square_error", "teammate_spacing")

    def __init__(self, config: FormationConfig | None = None):
        self.config = config or FormationConfig()
        self.shape = FormationShape()
        self.goal = GoalShare()
        self.pilot = ExpertPilot(ExpertConfig(max_speed=self.config.teacher_max_speed))

    def reset(self, state: Any, world: Any) -> FormationContext:
        """The world's groups (every scenario of this behavior has them)."""
        if world.groups is None:
            raise ValueError("the formation behavior needs a scenario with formation groups "
                             "(square_to_square or random_to_square)")
        groups = world.groups.to(state.pos.device)
        start = start_distance(world).to(state.pos.device)
        return FormationContext(groups, self.config.side, start)

    def head(self, state: Any, context: FormationContext) -> torch.Tensor:
        """[E, N, 25] ``[v, g - p, p, phi_1..3, s*]``."""
        pos, vel = state.pos, state.vel
        index, dist = teammates(pos, context.groups)  # [E, N, 3]
        rel_p = teammate_values(pos[..., :2], index) - pos[..., None, :2]
        rel_v = teammate_values(vel[..., :2], index) - vel[..., None, :2]
        phi = torch.cat([dist.unsqueeze(-1), rel_p, rel_v], -1).flatten(-2)
        side = pos.new_full((*pos.shape[:2], 1), context.side)
        return torch.cat([vel, state.goals - pos, pos, phi, side], -1)

    def task_reward(self, state: Any, context: FormationContext
                    ) -> list[tuple[float, torch.Tensor]]:
        """``[(w_shape, shape), (w_goal, goal)]``."""
        return [(self.config.w_shape, self.shape.compute(state, context)),
                (self.config.w_goal, self.goal.compute(state, context))]

    def teacher_thrusts(self, state: Any, obs: torch.Tensor, context: FormationContext
                        ) -> torch.Tensor:
        """[E, N, 4] the thrusts of the expert pilot (the one the base policy imitates)
        flying its field nudged toward the squares (:mod:`clae_formation.teacher`): the
        teacher of the steering policy's distillation (:mod:`clae_sdk.steering.distill`)."""
        pilot, cfg = self.pilot.to(obs.device), self.config
        nudge = formation_nudge(state, obs, context.groups, context.side, cfg.teacher_gain,
                                cfg.teacher_velocity_gain, pilot, cfg.teacher_max_nudge,
                                cfg.teacher_fade)
        return pilot.track(obs, pilot.desired_velocity(obs, nudge))

    def record_columns(self, state: Any, context: FormationContext) -> dict[str, torch.Tensor]:
        """Per robot: its group's square error, its neighbour and radial errors, the
        shape error the reward uses, the mean xy distance to its 2 nearest teammates, and
        ``group_error_target`` (0, a perfect square: the linear-probe baseline's target)."""
        pos, groups, side = state.pos, context.groups, context.side
        _, dist = teammates(pos, groups)
        group = group_error_per_robot(pos, groups, side)
        neighbor = neighbor_error(pos, groups, side, dist)
        radial = radial_error(pos, groups, side)
        shape = combine_shape(group, neighbor, radial, self.shape.alpha, self.shape.beta)
        return {"group_error": group, "group_error_target": torch.zeros_like(group),
                "neighbor_error": neighbor, "radial_error": radial, "shape_error": shape,
                "teammate_spacing": dist[..., :2].mean(-1)}

    def metrics(self, record: Mapping[str, torch.Tensor]) -> dict[str, float]:
        """Mean formation errors (m), :func:`~clae_formation.metrics.formation_errors`."""
        return formation_errors(record)
