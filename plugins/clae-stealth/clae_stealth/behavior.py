"""The stealth behavior: reach the goals while staying out of the cameras' zones."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import torch

from clae_sdk.interfaces import Behavior, GoalShare, start_distance
from clae_sdk.policies.expert import ExpertConfig, ExpertPilot
from clae_sdk.sim.cameras import exposure
from clae_sdk.sim.params import SimConfig
from clae_stealth import motion
from clae_stealth.cameras import GRID_STEP, zone_grid
from clae_stealth.metrics import watch_metrics
from clae_stealth.teacher import CYLINDER_CLEARANCE, RouteMaps, route_maps, routed_nudge
from clae_stealth.terms import MarginPenalty, ZonePenalty

ROUTE_AREA = (SimConfig.room_low[:2], SimConfig.room_high[:2])  # xy the route maps cover


@dataclass(frozen=True)
class StealthConfig:
    """Reward weights, the soft margin and the episode length (DESIGN.md "Behaviors")."""

    w_zone: float = 0.5
    """weight of the zone penalty -sum_c 1[exposed to camera c]"""
    w_margin: float = 1.0
    """weight of the soft margin penalty -sum_c clamp(1 - d_c / delta, 0, 1) ** kappa"""
    w_goal: float = 0.2
    """weight of the (small) goal term -|g - p| / |g0 - p0|"""
    margin: float = 0.5
    """outer margin delta (m) of the soft margin penalty"""
    exponent: float = 2.0
    """exponent kappa of the soft margin penalty"""
    episode_seconds: float = 15.0
    """episode length Watchability is counted over (the simulator's default episode)"""
    teacher_penalty: float = 1.0
    """the distillation's teacher (``teacher_thrusts``) routes each robot around the zones
    as if a metre inside one cost ``1 + teacher_penalty`` metres"""
    teacher_margin: float = 0.25
    """that extra cost falls to nothing this far (m) outside a zone"""
    teacher_speed: float = 1.5
    """the teacher's top speed (m/s; the expert the base policy imitates: 1)"""
    teacher_clearance: float = CYLINDER_CLEARANCE
    """the teacher's routes count a cylinder as a zone from this far (m) outside its surface"""


@dataclass
class StealthContext:
    """Per-episode task context: ``start_distance`` [E, N] (``|g0 - p0|``), and the last
    recorded horizontal velocity for the turn rate."""

    start_distance: torch.Tensor
    routes: RouteMaps | None = field(default=None, repr=False, compare=False)
    """the teacher's route maps, made the first time it is asked"""
    _last: tuple[Any, torch.Tensor, torch.Tensor] | None = field(
        default=None, init=False, repr=False, compare=False)

    def turn_rate(self, state: Any) -> torch.Tensor:
        """[E, N] heading turn rate since the previous step this context saw (0 for envs
        whose previous step it did not see)."""
        key, tick, vel = getattr(state, "batch", state), state.tick, state.vel[..., :2]
        rate = torch.zeros(vel.shape[:2], dtype=vel.dtype, device=vel.device)
        if self._last is not None and self._last[0] is key:
            follows = (tick - self._last[1] == 1).unsqueeze(-1)
            rate = torch.where(follows, motion.turn_rate(self._last[2], vel, state.control_dt),
                               rate)
        self._last = (key, tick.clone(), vel.clone())
        return rate


class StealthBehavior(Behavior):
    """Avoid being seen: task reward ``w_zone * zone + w_margin * margin + w_goal * goal``
    (:class:`ZonePenalty`, :class:`MarginPenalty`, :class:`~clae_sdk.rewards.GoalShare`).
    Head [E, N, 18]: ``[p, v, g - p, d_cam]`` with ``d_cam`` the signed distance to the
    nearest surveillance boundary on the 3 x 3 grid (:func:`~clae_stealth.cameras.zone_grid`).
    """

    name = "stealth"
    scenario = "cameras"
    head_dim = 3 + 3 + 3 + 9
    task_term_names = ("camera_zone", "camera_margin", "goal_share")
    probe_metrics = ("lateral_motion", "heading_change", "goal_progress", "clearance",
                     "collision_risk")

    def __init__(self, config: StealthConfig | None = None):
        self.config = config or StealthConfig()
        self.zone = ZonePenalty()
        self.margin = MarginPenalty(margin=self.config.margin, exponent=self.config.exponent)
        self.goal = GoalShare()
        self.pilot = ExpertPilot(ExpertConfig(max_speed=self.config.teacher_speed))

    def reset(self, state: Any, world: Any) -> StealthContext:
        """The start distances; the world must have cameras."""
        if world.cameras is None:
            raise ValueError("the stealth behavior needs a scenario with cameras (cameras)")
        return StealthContext(start_distance(world).to(state.pos.device))

    def head(self, state: Any, context: StealthContext) -> torch.Tensor:
        """[E, N, 18] ``[p, v, g - p, d_cam]``."""
        d_cam = zone_grid(state.pos, state.cameras, state.camera_radius, GRID_STEP)
        return torch.cat([state.pos, state.vel, state.goals - state.pos, d_cam], -1)

    def task_reward(self, state: Any, context: StealthContext
                    ) -> list[tuple[float, torch.Tensor]]:
        """``[(w_zone, zone), (w_margin, margin), (w_goal, goal)]``."""
        return [(self.config.w_zone, self.zone.compute(state, context)),
                (self.config.w_margin, self.margin.compute(state, context)),
                (self.config.w_goal, self.goal.compute(state, context))]

    def teacher_thrusts(self, state: Any, obs: torch.Tensor, context: StealthContext
                        ) -> torch.Tensor:
        """[E, N, 4] the thrusts of the expert pilot (the one the base policy imitates)
        flying its field with the goal attraction routed round the zones
        (:mod:`clae_stealth.teacher`): the teacher of the steering policy's distillation
        (:mod:`clae_sdk.steering.distill`)."""
        self.pilot.to(obs.device)
        if context.routes is None:
            context.routes = route_maps(state.cameras, state.camera_radius, state.goals,
                                        *ROUTE_AREA, penalty=self.config.teacher_penalty,
                                        margin=self.config.teacher_margin,
                                        obstacles=state.obstacles,
                                        obstacle_radius=state.obstacle_radius,
                                        clearance=self.config.teacher_clearance)
        nudge = routed_nudge(context.routes, state.pos, obs, self.pilot)
        return self.pilot.track(obs, self.pilot.desired_velocity(obs, nudge))

    def record_columns(self, state: Any, context: StealthContext) -> dict[str, torch.Tensor]:
        """Per robot and step: ``exposures`` (cameras that see it), ``watch_events`` (the
        same scaled so that its mean over rows is the events per episode, see
        :meth:`metrics`), ``exposures_target`` (0, unseen: the linear-probe baseline's
        target) and the probe metrics' motion and safety columns."""
        seen = exposure(state.pos, state.cameras, state.camera_radius).float().sum(-1)
        steps = round(self.config.episode_seconds / state.control_dt)
        return {"exposures": seen, "watch_events": seen * (seen.shape[1] * steps),
                "exposures_target": torch.zeros_like(seen),
                "lateral_speed": motion.lateral_speed(state),
                "turn_rate": context.turn_rate(state),
                "goal_speed": motion.goal_speed(state),
                "clearance": motion.clearance(state),
                "collision_risk": motion.collision_risk(state)}

    def metrics(self, record: Mapping[str, torch.Tensor]) -> dict[str, float]:
        """Watchability and exposure, :func:`~clae_stealth.metrics.watch_metrics`."""
        return watch_metrics(record)
