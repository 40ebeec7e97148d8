"""Simulator test fixtures: make the shipped scenarios available."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session", autouse=True)
def scenarios_registered():
    """Make the shipped scenarios available even when the plugin is not pip-installed."""
    from clae_sdk import plugins

    if "o_random" not in plugins.get_registry().names("scenarios"):
        import clae_scenarios

        plugins.register_plugin(clae_scenarios, name="scenarios")
    yield
