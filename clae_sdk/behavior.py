"""The behavior interface: everything a target behavior brings to steering."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

import torch


class Behavior(ABC):
    """A target behavior for steering (velocity tracking, formation, stealth...).

    A plugin author sets ``name``, ``scenario`` (default scenario name), ``head_dim``
    (size of the per-robot steering-observation head) and ``probe_metrics`` (names of
    registered probe metrics), and implements: ``reset`` (build the per-episode task
    context from the world), ``head`` (the steering observation head), ``task_reward``
    (weighted reward terms) and ``metrics`` (evaluation numbers for an episode record).
    """

    name: str
    scenario: str = "o_random"
    head_dim: int = 0
    probe_metrics: tuple[str, ...] = ()

    @abstractmethod
    def reset(self, state: Any, world: Any) -> Any:
        """Per-episode task context (reference trajectories, groups, cameras)."""

    @abstractmethod
    def head(self, state: Any, context: Any) -> torch.Tensor:
        """``envs x robots x head_dim`` steering observation for this step."""

    @abstractmethod
    def task_reward(self, state: Any, context: Any) -> list[tuple[float, torch.Tensor]]:
        """``(weight, term)`` pairs of ``envs x robots`` task reward terms."""

    @abstractmethod
    def metrics(self, record: Mapping[str, torch.Tensor]) -> dict[str, float]:
        """Behavior metrics of an evaluation record."""
