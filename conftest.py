"""Fixtures for every test directory (tests/, plugins/, examples/, hw_bridge/)."""

from pathlib import Path

import pytest

ROOT = Path(__file__).parent
# test directories of small simulator batches, which run faster on one torch thread than
# on two (tests/steering + tests/sim 119 s -> 85 s, plugins 39 s -> 16 s); the rest do not
ONE_THREAD = tuple(ROOT / d for d in ("tests/sim", "tests/steering", "plugins"))


@pytest.fixture(scope="module", autouse=True)
def single_thread(request: pytest.FixtureRequest):
    """One torch intra-op thread for a test module under ``ONE_THREAD``: its small batches
    gain nothing from more, and on a shared 2-core machine oversubscribed OpenMP threads
    slow every op down."""
    if not any(request.path.is_relative_to(d) for d in ONE_THREAD):
        yield
        return
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
