"""The formation behavior plugin: two groups of four hold 0.5 m squares while they fly.

Registers the behavior ``formation``, the reward terms ``formation_shape`` and
``goal_share``, and the probe metrics ``square_error`` and ``teammate_spacing``.
"""

from __future__ import annotations

from clae_formation.behavior import FormationBehavior, FormationConfig, FormationContext
from clae_formation.geometry import group_error, neighbor_error, radial_error
from clae_formation.probes import probe_metrics
from clae_formation.terms import FormationShape, shape_error
from clae_sdk.interfaces import GoalShare, hookimpl

__all__ = [
    "FormationBehavior",
    "FormationConfig",
    "FormationContext",
    "FormationShape",
    "group_error",
    "neighbor_error",
    "radial_error",
    "shape_error",
]


@hookimpl
def clae_register_behaviors(register):
    register(name="formation", item=FormationBehavior(),
             description="two groups of four hold 0.5 m squares while they navigate")


@hookimpl
def clae_register_reward_terms(register):
    register(name="formation_shape", item=FormationShape(),
             description="-(0.6 E_G + 0.4 (0.75 E_nbr + 0.25 E_rad)), square shape error (m)")
    register(name="goal_share", item=GoalShare(),
             description="-|g - p| / |g0 - p0|, the share of the start distance left")


@hookimpl
def clae_register_probe_metrics(register):
    for metric, description in probe_metrics():
        register(name=metric.name, item=metric, description=description)
