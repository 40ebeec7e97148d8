"""The scenario interface: how a plugin describes the worlds episodes start in."""

from __future__ import annotations

from abc import ABC, abstractmethod

import torch

from clae_sdk.errors import ClaeError, UnknownNameError
from clae_sdk.sim.world import World


class ScenarioError(ClaeError, ValueError):
    """A scenario cannot be built or sampled with the given settings."""


class UnknownScenarioError(UnknownNameError, ValueError):
    """No scenario is registered under that name; the message lists the accepted ones."""


class Scenario(ABC):
    """A family of episode worlds: obstacle layout, start and goal positions, cameras, groups.

    A plugin author subclasses this, sets the class attribute ``name`` (the key users type,
    e.g. ``--scenario o_random``) and implements ``sample``, which draws ``num_envs``
    independent worlds for ``num_drones`` drones using only the given ``torch.Generator``
    (so a seed reproduces the worlds exactly) and returns a :class:`World` on ``device``.
    Validate settings in ``__init__`` or ``sample`` and raise :class:`ScenarioError` naming
    the bad value and the accepted range. The simulator calls ``sample`` once per env with
    ``num_envs=1`` and a generator seeded from ``(seed, episode, env)``, and adds spawn noise
    itself; helpers for the 1 m obstacle grid are in ``clae_sdk.sim.layout``. Register an
    instance with the ``clae_register_scenarios`` hook.
    """

    name: str

    @abstractmethod
    def sample(self, generator: torch.Generator, num_envs: int, num_drones: int,
               device: torch.device | str = "cpu") -> World:
        """Draw ``num_envs`` worlds for ``num_drones`` drones."""


def get_scenario(name: str) -> Scenario:
    """The registered scenario called ``name``; ``UnknownScenarioError`` lists the others."""
    from clae_sdk.plugins import get

    try:
        return get("scenarios", name)
    except UnknownNameError as exc:
        raise UnknownScenarioError(exc.what, exc.name, exc.available) from None


def resolve_scenario(scenario: str | Scenario) -> Scenario:
    """A scenario object from a registered name or an instance."""
    return scenario if isinstance(scenario, Scenario) else get_scenario(scenario)
