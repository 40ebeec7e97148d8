"""Hook specifications of the ``clae`` plugin system.

Every ``clae_register_*`` hook receives a ``register`` callback that takes keyword
arguments only: ``register(name="affine", item=AffineEdit())``. What ``item`` must be
is stated on each hook (see ``clae_sdk.registry.KINDS``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pluggy

PROJECT = "clae"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)

Register = Callable[..., None]


@hookspec
def clae_register_behaviors(register: Register) -> None:
    """Register behaviors (``Behavior`` instances): task context, heads, rewards, metrics."""


@hookspec
def clae_register_edit_forms(register: Register) -> None:
    """Register edit forms (``EditForm`` instances) applied at an intervention point."""


@hookspec
def clae_register_sae_bases(register: Register) -> None:
    """Register SAE bases (``SAEBasis`` subclasses), keyed by their ``architecture``."""


@hookspec
def clae_register_probe_metrics(register: Register) -> None:
    """Register probe metrics (``ProbeMetric`` instances) computed from rollout records."""


@hookspec
def clae_register_reward_terms(register: Register) -> None:
    """Register reward terms (``RewardTerm`` instances) used by behaviors and run files."""


@hookspec
def clae_register_intervention_points(register: Register) -> None:
    """Register named intervention points (``InterventionPoint`` instances)."""


@hookspec
def clae_register_policies(register: Register) -> None:
    """Register policies (``Policy`` instances) that can be loaded by name."""


@hookspec
def clae_register_scenarios(register: Register) -> None:
    """Register simulator scenarios (``Scenario`` instances)."""


@hookspec
def clae_register_commands(app: Any) -> None:
    """Add commands or command groups to the ``clae`` typer app."""
