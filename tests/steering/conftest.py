"""Fixtures the steering tests share: the shipped base policy, a small SAE, the behavior."""

import pytest
from helpers import fused_sae

from clae_sdk.plugins import get_registry
from clae_sdk.policies.loading import load_policy_spec


@pytest.fixture(scope="session")
def policy():
    return load_policy_spec("base")


@pytest.fixture(scope="session")
def sae():
    return fused_sae()


@pytest.fixture(scope="session")
def velocity():
    return get_registry().get("behaviors", "velocity")
