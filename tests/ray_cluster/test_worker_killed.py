"""A worker killed in the middle of a stage: Ray runs the stage again, nothing the dead
attempt wrote is trusted, and the results are those of an uninterrupted run."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import pytest
from ray_helpers import log_headers, numbers, start_quick_clae_run, steer_worker_pid

pytest.importorskip("ray")


def _wait_for(check, timeout: float = 600.0, what: str = "") -> None:
    start = time.monotonic()
    while not check():
        assert time.monotonic() - start < timeout, f"timed out waiting for {what}"
        time.sleep(0.05)


def test_a_worker_killed_mid_stage_is_retried_with_the_same_results(cluster, baseline,
                                                                    tmp_path):
    out = tmp_path / "clae"
    driver = start_quick_clae_run(out, cluster.address)
    try:
        steer = out / "steer"
        # the steer stage is under way: its record is written, its actor not yet
        _wait_for(lambda: (steer / "steer_config.json").is_file(), what="the steer stage")
        assert not (steer / "actor" / "config.json").exists()
        os.kill(steer_worker_pid(out), signal.SIGKILL)
        output, _ = driver.communicate(timeout=900)
    finally:
        if driver.poll() is None:
            driver.kill()
    assert driver.returncode == 0, output
    attempts = [h for h in log_headers(out) if " steer: " in h]
    assert len(attempts) == 2  # the killed attempt and Ray's retry
    actor = Path("steer") / "actor" / "actor.safetensors"
    assert (out / actor).read_bytes() == (baseline / "clae" / actor).read_bytes()
    for method in ("sae", "clae"):
        path = Path("eval") / f"{method}.json"
        assert numbers(out / path) == numbers(baseline / "clae" / path), method
    stages = json.loads((out / "stages.json").read_text())["invocations"][-1]["stages"]
    assert {k: v["status"] for k, v in stages.items()} == {
        "collect": "done", "sae": "done", "probe": "done", "steer": "done",
        "eval:sae": "done", "eval:clae": "done"}
