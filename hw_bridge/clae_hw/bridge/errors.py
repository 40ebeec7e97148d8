"""The errors of the ground-station bridge: one line each, naming the drone and what to do."""

from __future__ import annotations

from clae_sdk.errors import ClaeError


class BridgeError(ClaeError):
    """Something the operator must fix before (or instead of) flying."""


class LinkTimeout(BridgeError):
    """A cflib call or a request to a drone did not complete in time."""


class DeployRefused(BridgeError):
    """A drone's firmware or configuration does not match the swarm file or bundle."""
