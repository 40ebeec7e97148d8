"""Probe metrics of the stealth behavior, each one record column of it."""

from __future__ import annotations

from clae_sdk.interfaces import ColumnMetric

# name -> (record column, description)
PROBES = {
    "lateral_motion": ("lateral_speed", "horizontal speed across the line to the goal (m/s)"),
    "heading_change": ("turn_rate", "turn rate of the horizontal velocity's heading (rad/s)"),
    "goal_progress": ("goal_speed", "horizontal speed towards the goal (m/s)"),
    "clearance": ("clearance", "xy distance to the nearest obstacle surface (m)"),
    "collision_risk": ("collision_risk", "1 at contact, 0 beyond 0.5 m of obstacles / robots"),
}


def probe_metrics() -> list[tuple[ColumnMetric, str]]:
    """The five probe metrics the plugin registers, with their descriptions."""
    return [(ColumnMetric(name, column), text) for name, (column, text) in PROBES.items()]
