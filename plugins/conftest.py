"""The plugins' tests run on one torch thread (``single_thread``, the root conftest.py):
their small simulator batches ran three times slower on two."""

import pytest


@pytest.fixture(scope="module", autouse=True)
def plugin_tests_on_one_thread(single_thread):
    """Every plugin test runs on one intra-op thread."""
