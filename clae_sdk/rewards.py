"""Reward terms and the common steering reward template.

``r = r_task + w_stab * r_stab - lambda_crash * C`` with ``r_stab = -1[C > 0]``;
only the task terms change between behaviors.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch


class RewardTerm(ABC):
    """One per-robot reward term of a behavior's task reward.

    A plugin author sets ``name`` and implements ``compute(state, context)``, returning
    an ``envs x robots`` tensor. ``state`` is the simulator's structured state, and
    ``context`` the behavior's per-episode task context (references, groups, cameras).
    """

    name: str

    @abstractmethod
    def compute(self, state: Any, context: Any) -> torch.Tensor:
        """The unweighted term for every env and robot."""


@dataclass
class RewardWeights:
    """Weights of the common template (DESIGN.md: w_stab = 2, lambda_crash = 50)."""

    w_stab: float = 2.0
    lambda_crash: float = 50.0


def steering_reward(
    task_terms: Sequence[tuple[float, torch.Tensor]],
    collisions: torch.Tensor,
    weights: RewardWeights = RewardWeights(),
) -> torch.Tensor:
    """Weighted task terms plus ``w_stab * -1[C > 0] - lambda_crash * C``.

    ``collisions`` counts new collisions per env and robot at this step.
    """
    task = torch.zeros_like(collisions, dtype=torch.float)
    for weight, term in task_terms:
        task = task + weight * term
    c = collisions.float()
    return task - weights.w_stab * (c > 0).float() - weights.lambda_crash * c


MIN_START_DISTANCE = 0.1  # m; a robot that starts on its goal does not divide by ~0


def start_distance(world: Any) -> torch.Tensor:
    """[E, N] ``|g0 - p0|`` from a world's goals and starts (at least ``MIN_START_DISTANCE``).

    Read from the world rather than a state, so that a context rebuilt mid-episode (a
    resumed steering run replays ``Behavior.reset``) gets the same value."""
    return (world.goals - world.starts).norm(dim=-1).clamp_min(MIN_START_DISTANCE)


@dataclass
class GoalShare(RewardTerm):
    """``-|g - p| / |g0 - p0|``: the share of the start distance to the goal still left.

    A goal term for behaviors that steer the robots off their own way (formation,
    stealth); ``context`` must offer ``start_distance`` [E, N] (:func:`start_distance` of
    the world ``Behavior.reset`` gets).
    """

    name: str = "goal_share"

    def compute(self, state: Any, context: Any) -> torch.Tensor:
        return -(state.goals - state.pos).norm(dim=-1) / context.start_distance
