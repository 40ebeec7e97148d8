"""Streams, checks and subprocess helpers shared by the telemetry tests (real zenoh, loopback)."""

from __future__ import annotations

import os
import queue
import re
import subprocess
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROBOTS = 8
LATENTS = 3
# The `clae telemetry` sub-app without the rest of the CLI (starts in a fraction of a second).
CLI = [sys.executable, "-c",
       "from clae_sdk.cli.telemetry import app; app(prog_name='clae telemetry')"]


def drones(step: int, n: int = ROBOTS) -> dict[str, np.ndarray]:
    """One step of ``n`` robots; robot i sits at x = i - 4 + step / 1000, y = -i / 2."""
    i = np.arange(n, dtype=float)
    pos = np.stack([i - 4 + step / 1000, -i / 2, np.full(n, 1.5)], axis=1)
    return {"pos": pos, "vel": np.tile([0.5, 0.0, 0.0], (n, 1)),
            "goal": np.stack([-pos[:, 0], pos[:, 1], pos[:, 2]], axis=1),
            "thrusts": np.full((n, 4), 0.25), "gains": np.full((n, LATENTS), 1.5),
            "offsets": np.full((n, LATENTS), 0.05), "latents": np.array([3, 7, 11]),
            "collision": np.arange(n) == step % n}


def publish_stream(pub, steps: int, rate_hz: float | None = None, env: int = 0) -> None:
    """``steps`` steps of :func:`drones` at 100 Hz sim time; paced at ``rate_hz`` if given."""
    start = time.perf_counter()
    for step in range(steps):
        if rate_hz:
            wait = start + step / rate_hz - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
        pub.publish_step(step * 0.01, drones(step), env=env)


def assert_complete_in_order(payloads_by_key: dict[str, list[dict]], steps: int,
                             n: int = ROBOTS) -> None:
    """Every robot's key got seq 0..steps-1 in order with the right positions."""
    assert sorted(payloads_by_key) == sorted(f"cf{i}" for i in range(n)), sorted(payloads_by_key)
    for name, payloads in payloads_by_key.items():
        robot = int(name[2:])
        seqs = [p["seq"] for p in payloads]
        missing = sorted(set(range(steps)) - set(seqs))
        assert seqs == list(range(steps)), f"{name}: {len(seqs)} got, missing {missing[:20]}"
        for step in (0, steps // 2, steps - 1):
            assert abs(payloads[step]["pos"][0] - (robot - 4 + step / 1000)) < 1e-5
            assert payloads[step]["robot"] == robot


def collect_states(sub, count: int, timeout: float = 3.0) -> list:
    """Messages from ``sub`` until ``count`` states came or none came for ``timeout`` s."""
    got, states = [], 0
    for msg in sub.messages(timeout=timeout):
        got.append(msg)
        states += msg.kind == "state"
        if states >= count:
            break
    return got


def states_by_robot(messages) -> dict[str, list[dict]]:
    """State payloads grouped by ``cf<i>`` in arrival order."""
    out: dict[str, list[dict]] = defaultdict(list)
    for msg in messages:
        if msg.kind == "state":
            out[f"cf{msg.robot}"].append(msg.payload)
    return dict(out)


class Proc:
    """A subprocess whose stderr lines are collected on a thread (to wait for a line)."""

    def __init__(self, args: list[str], **kwargs):
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), *sys.path])}
        self.popen = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                      text=True, env=env, **kwargs)
        self.lines: queue.Queue[str] = queue.Queue()
        self.stderr: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.popen.stderr:
            self.stderr.append(line)
            self.lines.put(line)

    def wait_for(self, pattern: str, timeout: float = 20.0) -> re.Match:
        """The first stderr line matching ``pattern``."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                if self.popen.poll() is not None and self.lines.empty():
                    break
                continue
            match = re.search(pattern, line)
            if match:
                return match
        raise AssertionError(f"no line matching {pattern!r}; stderr: {''.join(self.stderr)}")

    def endpoint(self) -> str:
        """The zenoh endpoint the process listens on (it prints it when given --listen)."""
        return self.wait_for(r"zenoh: listening on (tcp/\S+)").group(1)

    def finish(self, timeout: float) -> tuple[int, str]:
        """Wait for it to exit by itself; kill it and fail if it does not."""
        try:
            self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()
            raise AssertionError(f"process did not exit within {timeout} s; stderr: "
                                 f"{''.join(self.stderr)}") from None
        out = self.popen.stdout.read()
        time.sleep(0.05)  # let the reader thread take the last lines
        return self.popen.returncode, out
