"""Ctrl-C in a driver on the cluster cancels the stage its worker is running."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from ray_helpers import log_headers

pytest.importorskip("ray")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_ctrl_c_cancels_the_running_stages(cluster, tmp_path):
    from clae_sdk.runfile.reproduce import RUNS_DIR

    out = tmp_path / "clae"
    driver = subprocess.Popen(
        [sys.executable, "-m", "clae_sdk", "run", str(RUNS_DIR / "velocity" / "clae.toml"),
         "--quick", "--out", str(out), "--ray", cluster.address],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        start = time.monotonic()
        while not (out / "steer" / "steer_config.json").is_file():
            assert time.monotonic() - start < 600 and driver.poll() is None
            time.sleep(0.05)
        header = [h for h in log_headers(out) if " steer: " in h][-1]
        worker = int(header.rsplit("pid ", 1)[1])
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
