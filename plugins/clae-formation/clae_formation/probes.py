"""Probe metrics of the formation behavior, each one record column of it."""

from __future__ import annotations

from clae_sdk.interfaces import ColumnMetric

# name -> (record column, description)
PROBES = {
    "square_error": ("group_error", "group square error E_G of the robot's group (m)"),
    "teammate_spacing": ("teammate_spacing", "mean xy distance to the 2 nearest teammates (m)"),
}


def probe_metrics() -> list[tuple[ColumnMetric, str]]:
    """The two probe metrics the plugin registers, with their descriptions."""
    return [(ColumnMetric(name, column), text) for name, (column, text) in PROBES.items()]
