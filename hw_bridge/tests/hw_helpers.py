"""Helpers of the hw_bridge tests: free UDP ports (19870 and up, the bridge's from 19900,
never reused in a session, 1000 apart per pytest-xdist worker), the lock on cflib's scan
ports, a watchdog for every blocking cflib call, polling, closing cflib links."""

from __future__ import annotations

import contextlib
import fcntl
import os
import socket
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

# each pytest-xdist worker (gw0, gw1, ...) hands out ports from its own thousand
WORKER_OFFSET = 1000 * int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw"))
TEST_BASE_PORT = 19870
_next_port = [TEST_BASE_PORT + WORKER_OFFSET]


def udp_free(port: int) -> bool:
    """Whether nothing is bound to UDP ``port`` on 127.0.0.1."""
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.bind(("127.0.0.1", port))
        return True
    except OSError:
        return False
    finally:
        probe.close()


def free_ports(n: int, at_least: int = TEST_BASE_PORT) -> int:
    """The first of ``n`` consecutive free UDP ports at or above the last one handed out
    (and at or above ``at_least``: the bridge's tests use 19900 and up), in this worker's
    thousand."""
    port = max(_next_port[0], at_least + WORKER_OFFSET)
    while not all(udp_free(port + i) for i in range(n)):
        port += 1
        if port > 60000:
            raise RuntimeError("no free UDP ports")
    _next_port[0] = port + n
    return port


@contextlib.contextmanager
def scan_ports_lock() -> Iterator[None]:
    """Hold the machine-wide lock on 19850-19859, the only ports cflib's UDP scan probes,
    so that two test processes (pytest-xdist workers) never serve drones there at once."""
    path = Path(tempfile.gettempdir()) / "clae-hw-scan-ports.lock"
    with path.open("a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def watchdog(fn: Callable[..., Any], timeout: float, *args: Any, what: str = "") -> Any:
    """Run ``fn(*args)`` in a daemon thread; fail the test if it takes longer than
    ``timeout`` s (cflib's ``open_link`` can block forever); re-raise what it raised."""
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["value"] = fn(*args)
        except BaseException as exc:  # handed to the test thread
            box["error"] = exc

    thread = threading.Thread(target=target, daemon=True, name=f"watchdog:{what or fn}")
    thread.start()
    thread.join(timeout)
    if thread.is_alive():
        pytest.fail(f"{what or getattr(fn, '__name__', fn)} did not return within {timeout} s")
    if "error" in box:
        raise box["error"]
    return box.get("value")


def wait_until(predicate: Callable[[], bool], timeout: float, step: float = 0.01) -> bool:
    """Poll ``predicate`` until it is true or ``timeout`` s pass; its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step)
    return predicate()


def close_all(links: list[SyncCrazyflie]) -> None:
    """Close cflib links in parallel (each ``close_link`` waits up to 1 s for cflib's
    incoming-packet thread), under a watchdog."""
    threads = [threading.Thread(target=scf.close_link, daemon=True) for scf in links]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(10.0)
        if thread.is_alive():
            pytest.fail("close_link did not return within 10 s")
