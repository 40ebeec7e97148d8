"""The behavior interface: everything a target behavior brings to steering."""

from __future__ import annotations

import inspect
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

    Optional: ``record_columns(state, context)`` returns extra per-step ``envs x robots x ...``
    columns for activation datasets (``clae collect --behavior``); a ``reset`` that takes a
    keyword ``generator`` gets the run's CPU ``torch.Generator`` (see :func:`reset_behavior`),
    which makes its draws reproducible and resumable.

    Optional: ``teacher_thrusts(state, obs, context)`` returns the ``envs x robots x 4``
    thrusts the behavior would like each robot to fly; a steering run with
    ``distill_episodes`` fits its edits to them first (:mod:`clae_sdk.steering.distill`).

    ``demo_scenarios``: the scenarios ``clae demo`` draws (empty: ``scenario`` alone).

    ``task_term_names``: names of ``task_reward``'s terms in order, for the signal check
    (``clae steer diagnose``; default ``task_0``, ``task_1``, ...).

    ``metrics_streamable`` (default True) says every value of ``metrics`` is a mean over
    the record's rows (one per step and robot), so an evaluation may call ``metrics`` on
    blocks of steps and combine the blocks weighted by their row counts (exact for means);
    set it False to get the whole record in one call instead.
    """

    name: str
    scenario: str = "o_random"
    demo_scenarios: tuple[str, ...] = ()
    task_term_names: tuple[str, ...] = ()
    head_dim: int = 0
    probe_metrics: tuple[str, ...] = ()
    metrics_streamable: bool = True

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


BEHAVIOR_STREAM = 0xBE4A  # mixed into a run's seed for the behavior's own generator


def behavior_generator(seed: int) -> torch.Generator:
    """The CPU generator a run hands to ``Behavior.reset`` (seeded from the run's seed)."""
    from clae_sdk.sim.seeding import derive_seed

    return torch.Generator().manual_seed(derive_seed(seed, BEHAVIOR_STREAM))


def reset_behavior(behavior: Behavior, state: Any, world: Any,
                   generator: torch.Generator | None = None) -> Any:
    """``behavior.reset(state, world)``, passing ``generator=`` when its ``reset`` takes one."""
    if generator is not None and "generator" in inspect.signature(behavior.reset).parameters:
        return behavior.reset(state, world, generator=generator)
    return behavior.reset(state, world)


def record_columns(behavior: Behavior, state: Any, context: Any) -> dict[str, torch.Tensor]:
    """The behavior's extra per-step ``envs x robots x ...`` columns (none if it has none)."""
    columns = getattr(behavior, "record_columns", None)
    return dict(columns(state, context)) if columns is not None else {}
