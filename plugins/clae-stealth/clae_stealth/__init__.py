"""The stealth behavior plugin: reach the goals while staying out of surveillance cameras.

Registers the behavior ``stealth``, the reward terms ``camera_zone`` and ``camera_margin``,
and the probe metrics ``lateral_motion``, ``heading_change``, ``goal_progress``,
``clearance`` and ``collision_risk``.
"""

from __future__ import annotations

from clae_sdk.interfaces import hookimpl
from clae_sdk.sim.cameras import exposure, zone_distance
from clae_stealth.behavior import StealthBehavior, StealthConfig, StealthContext
from clae_stealth.cameras import zone_grid
from clae_stealth.probes import probe_metrics
from clae_stealth.terms import MarginPenalty, ZonePenalty, margin_penalty

__all__ = [
    "MarginPenalty",
    "StealthBehavior",
    "StealthConfig",
    "StealthContext",
    "ZonePenalty",
    "exposure",
    "margin_penalty",
    "zone_distance",
    "zone_grid",
]


@hookimpl
def clae_register_behaviors(register):
    register(name="stealth", item=StealthBehavior(),
             description="reach the goals while staying out of the cameras' zones")


@hookimpl
def clae_register_reward_terms(register):
    register(name="camera_zone", item=ZonePenalty(),
             description="-(number of cameras that see the robot)")
    register(name="camera_margin", item=MarginPenalty(),
             description="-sum_c clamp(1 - d_c / 0.5 m, 0, 1)^2, soft margin about the zones")


@hookimpl
def clae_register_probe_metrics(register):
    for metric, description in probe_metrics():
        register(name=metric.name, item=metric, description=description)
