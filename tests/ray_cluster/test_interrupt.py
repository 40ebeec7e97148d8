"""Ctrl-C in a driver on the cluster cancels the stage its worker is running."""

from __future__ import annotations

import os
import signal
import time

import pytest
from ray_helpers import start_quick_clae_run, steer_worker_pid

pytest.importorskip("ray")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_ctrl_c_cancels_the_running_stages(cluster, tmp_path):
    out = tmp_path / "clae"
    driver = start_quick_clae_run(out, cluster.address)
    try:
        start = time.monotonic()
        while not (out / "steer" / "steer_config.json").is_file():
            assert time.monotonic() - start < 600 and driver.poll() is None
            time.sleep(0.05)
        worker = steer_worker_pid(out)
        driver.send_signal(signal.SIGINT)
        output, _ = driver.communicate(timeout=300)
    finally:
        if driver.poll() is None:
            driver.kill()
    assert driver.returncode == 130, output
    assert "interrupted: cancelled 1 running stage(s)" in output
    start = time.monotonic()
    while _alive(worker):  # ray.cancel(force=True) ends the worker process
        assert time.monotonic() - start < 120, "the steer stage's worker still runs"
        time.sleep(0.1)
    assert not (out / "steer" / "actor" / "config.json").exists()
