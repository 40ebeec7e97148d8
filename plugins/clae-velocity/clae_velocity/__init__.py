"""The velocity behavior plugin: min-snap references, a CBF safety filter, tracking reward.

Registers the behavior ``velocity``, the reward term ``velocity_tracking`` and the probe
metrics ``velocity_x``, ``velocity_y``, ``velocity_z`` and ``speed``.
"""

from __future__ import annotations

from clae_sdk.interfaces import hookimpl
from clae_velocity.behavior import VelocityBehavior, VelocityConfig, VelocityContext
from clae_velocity.cbf import CBFConfig, safety_filter
from clae_velocity.minsnap import MinSnapTrajectory, minimum_snap
from clae_velocity.probes import Speed, VelocityAxis, probe_metrics
from clae_velocity.reference import ReferenceConfig, ReferencePlan
from clae_velocity.tracking import VelocityTracking

__all__ = [
    "CBFConfig",
    "MinSnapTrajectory",
    "ReferenceConfig",
    "ReferencePlan",
    "Speed",
    "VelocityAxis",
    "VelocityBehavior",
    "VelocityConfig",
    "VelocityContext",
    "VelocityTracking",
    "minimum_snap",
    "safety_filter",
]


@hookimpl
def clae_register_behaviors(register):
    register(name="velocity", item=VelocityBehavior(),
             description="track a CBF-filtered minimum-snap reference velocity")


@hookimpl
def clae_register_reward_terms(register):
    register(name="velocity_tracking", item=VelocityTracking(),
             description="-|v - v*|_1 against the velocity behavior's reference")


@hookimpl
def clae_register_probe_metrics(register):
    descriptions = {"speed": "robot speed |v| (m/s)"}
    for metric in probe_metrics():
        register(name=metric.name, item=metric,
                 description=descriptions.get(metric.name, f"world-frame {metric.name} (m/s)"))
