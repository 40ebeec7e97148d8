"""General episode metrics every evaluation reports: CF, SR, goal distance, time to goal."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import torch


@dataclass
class EpisodeMetrics:
    """Aggregates over evaluated episodes (8 robots each).

    ``collision_free_rate``: episodes with no robot-robot or robot-obstacle collision.
    ``success_rate``: robots within the success radius of their goal at the end of a
    collision-free episode. ``goal_distance``: mean final distance to goal (m).
    ``time_to_goal``: mean first time a robot came within the success radius (s), over
    robots that did. ``reached``: fraction of robots that ever came within it.
    """

    episodes: int
    collision_free_rate: float
    success_rate: float
    goal_distance: float
    time_to_goal: float
    reached: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


GENERAL_METRICS: tuple[str, ...] = tuple(f.name for f in fields(EpisodeMetrics))


class GoalTimer:
    """Tracks, per env and robot, the first time it came within the success radius."""

    def __init__(self, shape: tuple[int, int], device: torch.device | str = "cpu"):
        self.first = torch.full(shape, float("nan"), device=device)

    def update(self, goal_distance: torch.Tensor, time: torch.Tensor, radius: float) -> None:
        now = (goal_distance <= radius) & self.first.isnan()
        self.first = torch.where(now, time.unsqueeze(-1).expand_as(self.first), self.first)


def summarize(collision_free: torch.Tensor, success: torch.Tensor, goal_distance: torch.Tensor,
              first_reach: torch.Tensor) -> EpisodeMetrics:
    """Metrics from per-episode ``collision_free`` [K] and per-robot [K, N] tensors."""
    reached = ~first_reach.isnan()
    time = first_reach[reached].mean() if reached.any() else torch.tensor(float("nan"))
    return EpisodeMetrics(
        episodes=int(collision_free.numel()),
        collision_free_rate=float(collision_free.float().mean()),
        success_rate=float(success.float().mean()),
        goal_distance=float(goal_distance.mean()),
        time_to_goal=float(time),
        reached=float(reached.float().mean()),
    )
