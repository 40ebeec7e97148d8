"""The ``clae telemetry`` commands, in process (typer's CliRunner) against real zenoh peers."""

import json
import socket
import threading
import time
import urllib.request

import pytest
from PIL import Image
from telemetry_helpers import ROBOTS, drones
from typer.testing import CliRunner

from clae_sdk.cli import main
from clae_sdk.cli.telemetry import app
from clae_sdk.telemetry import (
    TelemetryPublisher,
    TelemetryRecorder,
    TelemetrySubscriber,
    loopback_options,
)

LOOPBACK = ["--no-scouting"]


@pytest.fixture
def streaming(listener):
    """A run 'live' publishing 8 robots at 100 Hz from a thread; yields the endpoint."""
    session, endpoint = listener
    pub = TelemetryPublisher(session, "live", config={"behavior": "velocity"})
    pub.publish_world({"obstacles": [[0.0, 0.0], [1.0, 2.0]], "cameras": [[2, 2, 1, 0]]})
    stop = threading.Event()

    def loop():
        step = 0
        while not stop.is_set():
            pub.publish_step(step * 0.01, drones(step))
            step += 1
            time.sleep(0.01)

    thread = threading.Thread(target=loop, daemon=True)
    thread.start()
    yield endpoint
    stop.set()
    thread.join()
    pub.close()


def test_watch_json_shows_every_robot_and_the_rates(streaming):
    result = CliRunner().invoke(app, ["watch", "--json", "--duration", "1.2", "--connect",
                                      streaming, *LOOPBACK])
    assert result.exit_code == 0, result.output
    view = json.loads(result.stdout.strip().splitlines()[-1])
    robots = {r["robot"]: r for r in view["robots"]}
    assert sorted(robots) == list(range(ROBOTS))
    assert robots[2]["pos"][1] == pytest.approx(-1.0)
    assert robots[2]["speed"] == pytest.approx(0.5) and robots[2]["edit"] > 0
    assert view["rates"]["state"] > 100 and view["invalid"] == 0
    assert view["worlds"][0]["obstacles"] == [[0.0, 0.0], [1.0, 2.0]]  # fetched on start


def test_watch_table(streaming):
    result = CliRunner().invoke(app, ["watch", "--duration", "0.8", "--connect", streaming,
                                      *LOOPBACK])
    assert result.exit_code == 0, result.output
    assert "cf7" in result.output and "goal" in result.output and "live/0" in result.output


def test_plot_draws_a_recording(tmp_path, listener):
    session, endpoint = listener
    path = tmp_path / "rec.jsonl"
    with TelemetryRecorder(path) as recorder:
        sub = TelemetrySubscriber(session, queue_size=0)
        sub.on_message(recorder.write)
        with TelemetryPublisher.open(loopback_options(connect=[endpoint]), "p") as pub:
            assert pub.wait_for_subscribers()
            pub.publish_world({"obstacles": [[0.0, 0.0]], "cameras": [[2, 2, 0, 1]]})
            for step in range(200):
                pub.publish_step((step % 100) * 0.01, drones(step))  # two episodes
        time.sleep(0.3)
        sub.close()
    out = tmp_path / "plot.png"
    result = CliRunner().invoke(app, ["plot", str(path), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "8 robots" in result.output
    assert Image.open(out).size == (1400, 700)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_answers_the_page_and_the_state(streaming):
    port = _free_port()
    thread = threading.Thread(target=CliRunner().invoke, args=(app, [
        "serve", "--port", str(port), "--duration", "1.5", "--connect", streaming, *LOOPBACK]))
    thread.start()
    deadline = time.monotonic() + 10
    state = None
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/state", timeout=1) as r:
                state = json.load(r)
            if len(state["robots"]) == ROBOTS:
                break
        except OSError:
            pass
        time.sleep(0.1)
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=1) as r:
        page = r.read().decode()
    thread.join(timeout=10)
    assert not thread.is_alive()
    assert len(state["robots"]) == ROBOTS and state["env"] == 0
    assert "<canvas" in page and "requestAnimationFrame" in page


@pytest.mark.parametrize(("argv", "needle"), [
    (["telemetry", "watch", "--connect", "bogus", "--duration", "0"], "--connect 'bogus'"),
    (["telemetry", "watch", "--zenoh-config", "nope.json5"], "--zenoh-config nope.json5"),
    (["telemetry", "replay", "missing.jsonl"], "missing.jsonl: no such recording"),
    (["telemetry", "record", "--out", "/nonexistent/dir/x.jsonl"], "--out /nonexistent"),
    (["telemetry", "watch", "--run", "a/b", "--duration", "0"], "--run"),
])
def test_user_errors_are_one_line_with_exit_code_2(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
