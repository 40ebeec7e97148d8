"""Per-episode reference trajectories and the CBF-filtered reference velocity ``v*``.

At reset every robot gets a minimum-snap trajectory from its start through
``num_waypoints`` intermediate waypoints to its goal. Waypoints sit at roughly even
fractions of the straight line, shifted sideways (horizontally) and a little vertically by
random amounts; of ``candidates`` such draws the first whose trajectory keeps
``clearance_goal`` from every cylinder surface is kept (else the one with the most
clearance). Segment durations are proportional to the segment lengths, with the total
duration set by a nominal speed drawn per robot from ``speed_range`` and capped at
``max_duration`` (a long path is flown faster so that every trajectory ends in time).

At every step the nominal command is ``u_ref = v_ref(t) + k_p (p_ref(t) - p)`` and the
reference velocity is ``v* = CBF(u_ref)`` (see :mod:`clae_velocity.cbf`). Once a
trajectory has ended the reference holds its end, the goal: ``u_ref = k_hold (g - p)``
(``v_ref`` is 0 there), so that a robot that is not yet there is asked to arrive rather
than to stand still.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from clae_velocity.cbf import CBFConfig, safety_filter
from clae_velocity.minsnap import MinSnapTrajectory, minimum_snap


@dataclass(frozen=True)
class ReferenceConfig:
    """How references are drawn and tracked (SI units).

    ``position_gain`` (k_p, 1/s) optionally pulls ``v*`` back to the reference position.
    The default 0 makes ``v*`` the velocity *profile* ``v_ref(t)`` (CBF-filtered): a robot
    that fell behind or ran ahead is asked for the profile's velocity, not for a catch-up
    velocity that grows with its position error (with k_p = 1/s the base policy's error
    was 0.39 m/s instead of 0.24, most of it from that feedback term). After the
    trajectory's end ``hold_gain`` (k_hold, 1/s) pulls ``v*`` to the goal instead (with
    0 a robot short of its goal would be asked to hover where it is). Waypoints stay
    within ``lateral_fraction`` (at most ``lateral_max``) of the straight line.
    """

    num_waypoints: int = 2
    speed_range: tuple[float, float] = (0.3, 0.8)
    max_duration: float = 11.0
    lateral_fraction: float = 0.15  # sideways offset up to this fraction of the xy length
    lateral_max: float = 0.75
    along_jitter: float = 0.1  # waypoint fraction i / (W + 1) +- this
    vertical_offset: float = 0.2
    height_range: tuple[float, float] = (0.75, 3.5)
    xy_limit: float = 4.5
    candidates: int = 16
    clearance_goal: float = 0.25  # m from the cylinder surfaces
    clearance_samples: int = 32
    position_gain: float = 0.0
    hold_gain: float = 1.0


@dataclass
class ReferencePlan:
    """The references of ``E`` envs x ``N`` robots.

    ``trajectory`` batch [E, N]; ``waypoints`` [E, N, W + 2, 3] (start, intermediate, goal);
    ``speed`` [E, N] nominal speed, path length over duration (m/s).
    """

    trajectory: MinSnapTrajectory
    waypoints: torch.Tensor
    speed: torch.Tensor

    def map(self, fn, *others: ReferencePlan) -> ReferencePlan:
        """Apply ``fn`` to every tensor (all are batch-first), with the same tensor of each
        of ``others`` as further arguments."""
        return ReferencePlan(self.trajectory.map(fn, *(o.trajectory for o in others)),
                             fn(self.waypoints, *(o.waypoints for o in others)),
                             fn(self.speed, *(o.speed for o in others)))

    def command(self, time: torch.Tensor, pos: torch.Tensor, position_gain: float,
                hold_gain: float) -> torch.Tensor:
        """[E, N, 3] ``v_ref(t) + k (p_ref(t) - p)`` at env times ``time`` [E], with
        ``k = position_gain`` while the trajectory runs and ``hold_gain`` after its end."""
        t = self._robot_times(time, pos)
        p_ref, v_ref = self.trajectory.derivatives(t, (0, 1))
        ended = t >= self.trajectory.end_time
        gain = torch.where(ended, hold_gain, position_gain).to(pos.dtype)[..., None]
        return v_ref + gain * (p_ref - pos)

    def acceleration(self, time: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        """[E, N, 3] the trajectory's acceleration at env times ``time`` [E], 0 from its end
        on (``like``: any [E, N, ...] tensor of the result's dtype and device)."""
        (accel,) = self.trajectory.derivatives(self._robot_times(time, like), (2,))
        return accel.to(like)

    def _robot_times(self, time: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        """[E, N] the env times ``time`` [E] for every robot, in the trajectory's dtype."""
        return time[:, None].expand(like.shape[:2]).to(self.trajectory.knot_times.dtype)


def candidate_waypoints(starts: torch.Tensor, goals: torch.Tensor, cfg: ReferenceConfig,
                        generator: torch.Generator) -> torch.Tensor:
    """[E, N, C, W + 2, 3] candidate waypoint chains from ``starts`` to ``goals`` [E, N, 3]."""
    e, n, _ = starts.shape
    shape = (e, n, cfg.candidates, cfg.num_waypoints)

    def uniform(low: float, high: float) -> torch.Tensor:
        return (low + (high - low) * torch.rand(shape, generator=generator)).to(starts.device)

    base = torch.arange(1, cfg.num_waypoints + 1, device=starts.device) / (cfg.num_waypoints + 1)
    along = base + uniform(-cfg.along_jitter, cfg.along_jitter)
    delta = (goals - starts)[:, :, None, None, :]
    flat = delta[..., :2].norm(dim=-1, keepdim=True)
    side = torch.cat([-delta[..., 1:2], delta[..., 0:1]], -1) / flat.clamp_min(1e-6)
    reach = (cfg.lateral_fraction * flat).clamp_max(cfg.lateral_max)
    lateral = uniform(-1.0, 1.0)[..., None] * reach
    vertical = uniform(-cfg.vertical_offset, cfg.vertical_offset)
    points = starts[:, :, None, None, :] + along[..., None] * delta
    xy = (points[..., :2] + lateral * side).clamp(-cfg.xy_limit, cfg.xy_limit)
    z = (points[..., 2] + vertical).clamp(*cfg.height_range)
    middle = torch.cat([xy, z[..., None]], -1)
    ends = [x[:, :, None, None, :].expand(e, n, cfg.candidates, 1, 3) for x in (starts, goals)]
    return torch.cat([ends[0], middle, ends[1]], -2)


def segment_durations(waypoints: torch.Tensor, speed: torch.Tensor, cfg: ReferenceConfig
                      ) -> torch.Tensor:
    """[..., W + 1] durations proportional to segment length; total ``length / speed``,
    capped at ``max_duration`` (``speed`` broadcasts to the leading axes)."""
    lengths = (waypoints[..., 1:, :] - waypoints[..., :-1, :]).norm(dim=-1)
    total = lengths.sum(-1, keepdim=True)
    lengths = lengths.clamp_min(0.05 * total)  # no vanishing segments
    duration = (total / speed[..., None]).clamp_max(cfg.max_duration)
    return duration * lengths / lengths.sum(-1, keepdim=True)


def clearance(trajectory: MinSnapTrajectory, obstacles: torch.Tensor, radius: float,
              samples: int) -> torch.Tensor:
    """[E, N] smallest xy distance from the cylinder surfaces along each trajectory, checked
    at about ``samples`` points (evenly spaced in each segment's normalised time)."""
    e, n = trajectory.knot_times.shape[:2]
    if obstacles.shape[1] == 0:
        return torch.full((e, n), float("inf"), device=obstacles.device)
    per_segment = max(1, -(-samples // trajectory.num_segments))
    p = trajectory.sample(per_segment)[..., :2]  # [E, N, S, 2]
    p = torch.cat([p, trajectory.end[..., None, :2]], -2)
    d = (p[..., None, :] - obstacles[:, None, None, :, :]).norm(dim=-1) - radius
    return d.amin(dim=(-1, -2))


def plan(starts: torch.Tensor, goals: torch.Tensor, obstacles: torch.Tensor, radius: float,
         cfg: ReferenceConfig, generator: torch.Generator) -> ReferencePlan:
    """Draw the references of every robot (see the module docstring)."""
    # the simulator's [E, N, 3] views are batch-last underneath: copy once, not per op
    starts, goals, obstacles = starts.contiguous(), goals.contiguous(), obstacles.contiguous()
    e, n, _ = starts.shape
    low, high = cfg.speed_range
    speed = low + (high - low) * torch.rand((e, n), generator=generator)
    speed = speed.to(starts.device, starts.dtype)
    chains = candidate_waypoints(starts, goals, cfg, generator)
    trajectories, scores = [], []
    for k in range(cfg.candidates):
        wp = chains[:, :, k]
        traj = minimum_snap(wp, segment_durations(wp, speed, cfg))
        trajectories.append(traj)
        scores.append(clearance(traj, obstacles, radius, cfg.clearance_samples))
    score = torch.stack(scores, -1)  # [E, N, C]
    good = score >= cfg.clearance_goal
    choice = torch.where(good.any(-1), good.int().argmax(-1), score.argmax(-1))  # [E, N]

    def pick(*parts: torch.Tensor) -> torch.Tensor:
        stacked = torch.stack(parts, 2)  # [E, N, C, ...]
        index = choice.view(e, n, 1, *([1] * (stacked.dim() - 3)))
        return stacked.gather(2, index.expand(e, n, 1, *stacked.shape[3:])).squeeze(2)

    trajectory = trajectories[0].map(pick, *trajectories[1:])
    waypoints = pick(*chains.unbind(2))
    lengths = (waypoints[..., 1:, :] - waypoints[..., :-1, :]).norm(dim=-1).sum(-1)
    return ReferencePlan(trajectory, waypoints, lengths / trajectory.end_time)


def plan_world(world: Any, cfg: ReferenceConfig, generator: torch.Generator) -> ReferencePlan:
    """:func:`plan` for a :class:`~clae_sdk.sim.world.World` (its starts, goals, cylinders)."""
    return plan(world.starts, world.goals, world.obstacles, world.obstacle_radius, cfg,
                generator)


def reference_velocity(reference: ReferencePlan, state: Any, cfg: ReferenceConfig,
                       cbf: CBFConfig) -> torch.Tensor:
    """[E, N, 3] ``v* = CBF(v_ref(t) + k (p_ref(t) - p))`` for a simulator state (``k``:
    ``position_gain`` while the trajectory runs, ``hold_gain`` after it)."""
    pos, obstacles = state.pos.contiguous(), state.obstacles.contiguous()
    u_ref = reference.command(state.time, pos, cfg.position_gain, cfg.hold_gain)
    return safety_filter(u_ref, pos, obstacles, state.obstacle_radius, cbf)
