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


@pytest.fixture(scope="module")
def single_thread():
    """One torch intra-op thread for a module: its small batches gain nothing from more,
    and on a shared 2-core machine oversubscribed OpenMP threads slow every op down."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
