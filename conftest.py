"""Fixtures for every test directory (tests/, plugins/, examples/, hw_bridge/)."""

import pytest


@pytest.fixture(scope="module")
def single_thread():
    """One torch intra-op thread for a module: its small batches gain nothing from more,
    and on a shared 2-core machine oversubscribed OpenMP threads slow every op down."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
