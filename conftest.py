"""Fixtures for every test directory (tests/, plugins/, examples/, hw_bridge/)."""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).parent
# `make test` runs two pytest-xdist workers, one per core: each of them, and every process
# a test starts, then keeps to one torch/OpenMP thread (two of two would oversubscribe)
IN_WORKER = "PYTEST_XDIST_WORKER" in os.environ
if IN_WORKER:
    os.environ["OMP_NUM_THREADS"] = "1"
# test directories of small simulator batches, which run faster on one torch thread than
# on two (tests/steering + tests/sim 119 s -> 85 s, plugins 39 s -> 16 s); the rest do not
ONE_THREAD = tuple(ROOT / d for d in ("tests/sim", "tests/steering", "plugins"))


@pytest.fixture(scope="module", autouse=True)
def single_thread(request: pytest.FixtureRequest):
    """One torch intra-op thread for a test module under ``ONE_THREAD`` (every module in an
    xdist worker): its small batches gain nothing from more, and on a shared 2-core machine
    oversubscribed OpenMP threads slow every op down."""
    if not IN_WORKER and not any(request.path.is_relative_to(d) for d in ONE_THREAD):
        yield
        return
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
