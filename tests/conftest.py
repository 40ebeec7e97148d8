import pytest

from clae_sdk import plugins


@pytest.fixture
def inline_plugin():
    """Register plugin objects for one test; they are removed afterwards."""
    names = []

    def add(obj, name):
        plugins.register_plugin(obj, name=name)
        names.append(name)

    yield add
    for name in names:
        plugins.unregister_plugin(name)
