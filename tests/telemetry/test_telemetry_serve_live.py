"""``clae telemetry serve`` prints its real endpoints and shows streaming robots alive at
their publish rate: the command in a subprocess, a real zenoh publisher streaming to it on
loopback, the page's ``/api/state`` read over HTTP. Time bounds are loose (shared CPUs)."""

from __future__ import annotations

import json
import socket
import threading
import time
import urllib.request

import pytest
from telemetry_helpers import CLI, Proc, drones

from clae_sdk.telemetry import TelemetryPublisher, TelemetrySubscriber, loopback_options
from clae_sdk.telemetry.snapshot import ALIVE_WINDOW, StepRate, SwarmSnapshot

RATE_HZ = 40.0
ROBOTS = 3


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _serve(*listen: str) -> tuple[Proc, str, str]:
    """``serve`` on a free HTTP port listening on ``listen``; (process, zenoh endpoint, url)."""
    proc = Proc([*CLI, "serve", "--port", "0", "--no-scouting", "--duration", "120",
                 *(arg for endpoint in listen for arg in ("--listen", endpoint))])
    endpoint = proc.endpoint()
    url = proc.wait_for(r"serving the live view on (http://\S+)").group(1)
    return proc, endpoint, url


def _robots(url: str) -> list[dict]:
    with urllib.request.urlopen(url + "api/state", timeout=10) as response:
        return json.loads(response.read())["robots"]


def _stop(proc: Proc) -> None:
    proc.popen.terminate()  # serve stops on SIGTERM like on Ctrl-C
    code, _ = proc.finish(30.0)
    assert code == 0, "".join(proc.stderr)


def test_serve_prints_the_endpoints_it_really_listens_on() -> None:
    """A fixed --listen port is printed as such (it used to print nothing after 'listening
    on'), a :0 port resolved; the HTTP address answers the page."""
    port = _free_port()
    proc, endpoint, url = _serve(f"tcp/127.0.0.1:{port}")
    try:
        assert endpoint == f"tcp/127.0.0.1:{port}"
        assert url.startswith("http://127.0.0.1:") and not url.endswith(":0/")
        with urllib.request.urlopen(url, timeout=10) as response:
            assert b"<canvas" in response.read()
    finally:
        _stop(proc)
    proc, endpoint, _ = _serve("tcp/127.0.0.1:0")
    try:
        assert endpoint.startswith("tcp/127.0.0.1:") and not endpoint.endswith(":0")
        # something listens there: a zenoh session connects to it
        with loopback_options(connect=[endpoint]).open() as session:
            TelemetrySubscriber(session, run="probe").close()
    finally:
        _stop(proc)


def test_serve_shows_streaming_robots_alive_at_their_rate_then_gone() -> None:
    """While a real publisher streams 3 robots at 40 Hz, /api/state shows them alive with a
    rate near 40/s (loose: 20..60); after the stream stops (the publisher stays open, so
    no liveliness change helps) they turn not alive within a generous time."""
    proc, endpoint, url = _serve("tcp/127.0.0.1:0")
    publisher = TelemetryPublisher.open(loopback_options(connect=[endpoint]), run="live")
    stop = threading.Event()

    def stream() -> None:
        start, step = time.perf_counter(), 0
        while not stop.is_set():
            publisher.publish_step(step / RATE_HZ, drones(step, ROBOTS))
            step += 1
            time.sleep(max(0.0, start + step / RATE_HZ - time.perf_counter()))

    thread = threading.Thread(target=stream, daemon=True)
    try:
        assert publisher.wait_for_subscribers(15.0)
        thread.start()
        deadline, views = time.monotonic() + 30.0, []
        while time.monotonic() < deadline:  # until 3 s of streaming were measured
            time.sleep(0.5)
            robots = _robots(url)
            if len(robots) == ROBOTS and all(r["alive"] for r in robots):
                views.append(robots)
                if len(views) >= 6:
                    break
        assert len(views) >= 6, _robots(url)
        for robot in views[-1]:
            assert robot["alive"] is True and robot["age"] < ALIVE_WINDOW
            assert 0.5 * RATE_HZ <= robot["rate"] <= 1.5 * RATE_HZ, robot
        stop.set()
        thread.join(10.0)
        stopped = time.monotonic()
        while time.monotonic() - stopped < 30.0:
            robots = _robots(url)
            if not any(r["alive"] for r in robots):
                break
            time.sleep(0.25)
        assert robots and not any(r["alive"] for r in robots), robots
        assert time.monotonic() - stopped >= ALIVE_WINDOW * 0.5  # the window, not at once
    finally:
        stop.set()
        publisher.close()
        _stop(proc)


def _state(robot: int, seq: int, received: float):
    from clae_sdk.telemetry import TelemetryMessage

    payload = {"kind": "state", "robot": robot, "env": 0, "seq": seq, "t": seq / 100,
               "pos": [0, 0, 1], "vel": [0, 0, 0], "goal": [1, 0, 1], "thrusts": [0.5] * 4,
               "gains": [], "offsets": [], "latents": [], "collision": False}
    return TelemetryMessage(f"clae/unit/cf{robot}/state", "state", payload, received)


def test_snapshot_alive_window_and_step_rate_by_the_records_times() -> None:
    """Alive while a record came in the last ALIVE_WINDOW s, gone after a liveliness
    withdrawal until the next record; the rate is the step counter over the records'
    receive span (lost records still count), independent of when it is asked."""
    from clae_sdk.telemetry import TelemetryMessage

    snapshot = SwarmSnapshot()
    t0 = 1_000_000.0
    for i in range(0, 100, 2):  # 50 records of seq 0, 2, ..., 98 over 0.98 s: 100 steps/s
        snapshot.update(_state(0, i, t0 + i / 100))
    robot = snapshot.view(now=t0 + 1.0)["robots"][0]
    assert robot["alive"] and robot["rate"] == pytest.approx(100.0)
    assert robot["lost"] == 49
    later = snapshot.view(now=t0 + 0.98 + ALIVE_WINDOW + 0.01)["robots"][0]
    assert not later["alive"]
    snapshot.update(TelemetryMessage("clae/unit/cf0/alive", "alive", {"alive": False},
                                     t0 + 1.0))
    assert not snapshot.view(now=t0 + 1.0)["robots"][0]["alive"]
    snapshot.update(_state(0, 100, t0 + 1.01))
    assert snapshot.view(now=t0 + 1.02)["robots"][0]["alive"]
    meter = StepRate(window=2.0)
    meter.tick(t0, 5)
    assert meter.rate(t0) == 0.0  # one record: no rate yet
    meter.tick(t0 + 0.5, 30)
    assert meter.rate(t0 + 0.5) == pytest.approx(50.0)
    meter.tick(t0 + 0.6, 0)  # a new publisher starts from seq 0
    assert meter.rate(t0 + 0.6) == 0.0
