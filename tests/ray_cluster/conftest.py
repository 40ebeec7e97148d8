"""A real two-node Ray cluster on this machine for the tests in tests/ray_cluster.

These tests run only when asked for, so that the default ``make test`` needs no cluster
and does not get slower even where Ray is installed: with ``CLAE_RAY_TESTS=1`` (what
``make test-ray`` sets) or when tests/ray_cluster (or a file in it) is named on the command line
(``pytest tests/ray_cluster``). Without Ray they skip (``pytest.importorskip``).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
OBJECT_STORE = 80 * 1024 * 1024


def _asked(config: pytest.Config) -> bool:
    if os.environ.get("CLAE_RAY_TESTS") == "1":
        return True
    for arg in config.args:
        path = Path(str(arg).split("::")[0]).resolve()
        if path == HERE or HERE in path.parents:
            return True
    return False


def pytest_ignore_collect(collection_path: Path, config: pytest.Config) -> bool | None:
    """Leave tests/ray_cluster out unless asked for (module doc)."""
    if collection_path.name.startswith("test_") and not _asked(config):
        return True
    return None


@pytest.fixture(scope="session")
def cluster():
    """Two Ray nodes of one CPU each (head and worker), small object stores, no
    dashboard; the test process is not connected to it (the commands connect)."""
    pytest.importorskip("ray")
    from ray.cluster_utils import Cluster

    nodes = Cluster(initialize_head=True, head_node_args={
        "num_cpus": 1, "object_store_memory": OBJECT_STORE, "include_dashboard": False})
    nodes.add_node(num_cpus=1, object_store_memory=OBJECT_STORE)
    nodes.wait_for_nodes()
    yield nodes
    nodes.shutdown()


@pytest.fixture(scope="session")
def baseline(tmp_path_factory):
    """``clae reproduce velocity --quick --jobs 1``: one run after another in this process,
    no Ray (what the cluster's results must equal)."""
    from clae_sdk.cli import main

    out = tmp_path_factory.mktemp("baseline") / "velocity"
    assert main(["reproduce", "velocity", "--quick", "--jobs", "1", "--out", str(out)]) == 0
    return out
