"""The live page in headless Chromium: robots drawn where telemetry puts them, >= 20 fps.

Needs Debian's ``chromium`` (``.ci/install-chromium.sh``); skipped without it, except in CI
(env ``CI`` set), where a missing browser fails the test.
"""

import os
import re
import shutil
import subprocess
import threading
import time
from importlib import resources

import numpy as np
import pytest
from devtools import DevToolsPage
from PIL import Image

from clae_sdk.telemetry import SwarmSnapshot, TelemetryPublisher, TelemetrySubscriber
from clae_sdk.telemetry.server import TelemetryServer

# Robots at known, distinct places in all four quadrants (robot 1 inside a camera footprint).
XY = np.array([[-4.0, -4.0], [-2.5, 3.0], [0.0, -1.5], [1.5, 4.0],
               [3.5, -3.0], [4.0, 1.0], [-3.5, 0.5], [0.5, 2.2]])
OBSTACLES = [[2.0, -1.0], [-1.0, -3.5]]
PAGE = resources.files("clae_sdk.telemetry").joinpath("page.html").read_text()
PALETTE = re.findall(r'"#([0-9a-f]{6})"', re.search(r"PALETTE = \[(.*?)\]", PAGE, re.S)[1])


def canvas_px(x: float, y: float) -> tuple[int, int]:
    """The page's documented fixed mapping of the room [-5, 5]^2 onto its 800 x 800 canvas."""
    return round((x + 5) * 80), round((5 - y) * 80)


@pytest.fixture(scope="module")
def chromium():
    path = shutil.which("chromium") or ("/usr/bin/chromium" if os.path.exists(
        "/usr/bin/chromium") else None)
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing in CI (run .ci/install-chromium.sh)")
        pytest.skip("chromium is not installed (apt-get install -y chromium)")
    return path


@pytest.fixture
def live_page(listener, tmp_path):
    """The live-view server of a swarm streaming at 100 Hz; yields (server, browser command)."""
    session, _ = listener
    sub = TelemetrySubscriber(session, queue_size=0)
    snapshot = SwarmSnapshot()
    sub.on_message(snapshot.update)
    pub = TelemetryPublisher(session, "browser")
    pub.publish_world({"obstacles": OBSTACLES, "obstacle_radius": 0.3,
                       "cameras": [[-3.0, 3.5, 1.0, 0.0]], "camera_radius": 2.5})
    n = len(XY)
    step = {"pos": np.c_[XY, np.full(n, 1.5)], "vel": np.zeros((n, 3)),
            "goal": np.c_[-XY, np.full(n, 1.5)], "thrusts": np.full((n, 4), 0.3),
            "gains": np.linspace(1, 3, n)[:, None], "offsets": np.zeros((n, 1)),
            "latents": np.array([5])}
    stop = threading.Event()

    def loop():
        tick = 0
        while not stop.is_set():
            pub.publish_step(tick * 0.01, step)
            tick += 1
            time.sleep(0.01)

    thread = threading.Thread(target=loop, daemon=True)
    thread.start()
    server = TelemetryServer(snapshot).start()
    deadline = time.monotonic() + 5
    while len(snapshot.view()["robots"]) < n and time.monotonic() < deadline:
        time.sleep(0.05)
    browser = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
               "--no-first-run", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--hide-scrollbars",
               "--force-device-scale-factor=1", f"--user-data-dir={tmp_path / 'profile'}",
               "--window-size=1240,820"]
    yield server, browser
    stop.set()
    thread.join()
    server.close()
    pub.close()
    sub.close()


def test_robots_are_drawn_where_the_telemetry_puts_them(chromium, live_page, tmp_path):
    server, browser = live_page
    shot = tmp_path / "page.png"
    subprocess.run([chromium, *browser, f"--screenshot={shot}", "--virtual-time-budget=2000",
                    server.url], check=True, capture_output=True, timeout=60)
    image = np.asarray(Image.open(shot).convert("RGB")).astype(int)

    def patch(x: float, y: float) -> np.ndarray:
        col, row = canvas_px(x, y)
        return image[row - 1:row + 2, col - 1:col + 2].reshape(-1, 3)

    for robot, (x, y) in enumerate(XY):
        want = np.array([int(PALETTE[robot][i:i + 2], 16) for i in (0, 2, 4)])
        assert np.abs(patch(x, y) - want).max() <= 12, (robot, patch(x, y)[4], want)
        goal = patch(-x, -y)[4]  # goals are hollow squares: the centre is not robot-coloured
        assert np.abs(goal - want).max() > 12, robot
    for x, y in OBSTACLES:
        assert np.abs(patch(x, y) - 158).max() <= 12  # obstacles are #9e9e9e discs
    assert (patch(2.5, 2.5) >= 240).all()  # empty floor stays white-ish


def test_page_shows_at_least_20_fps_measured_in_real_time(chromium, live_page, tmp_path):
    server, browser = live_page
    # Virtual time: the page comes up, polls the server and writes its fields into the DOM.
    dom = subprocess.run([chromium, *browser, "--dump-dom", "--virtual-time-budget=3000",
                          server.url], check=True, capture_output=True, text=True, timeout=60)
    fields = dict(re.findall(r'id="(fps|frames|robots|polls)">([^<]*)<', dom.stdout))
    assert int(fields["robots"]) == len(XY) and int(fields["polls"]) > 0, fields
    assert int(fields["frames"]) > 0, fields  # drawing runs (fps needs real time: below)

    # Real time: read the fps the page measured (requestAnimationFrame over 0.5 s windows)
    # from its DOM through the DevTools protocol, after >= 1.5 s of drawing.
    profile = tmp_path / "realtime-profile"
    browser = [arg for arg in browser if not arg.startswith("--user-data-dir")]
    proc = subprocess.Popen([chromium, *browser, f"--user-data-dir={profile}",
                             "--remote-debugging-port=0", server.url],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        page = DevToolsPage(profile, server.url)
        deadline = time.monotonic() + 20
        frames = "Number(document.getElementById('frames')?.textContent ?? 0)"
        while page.evaluate(frames) < 90:
            assert time.monotonic() < deadline, "the page does not draw"
            time.sleep(0.1)
        fps = float(page.evaluate("document.getElementById('fps').textContent"))
        robots = int(page.evaluate("document.getElementById('robots').textContent"))
        page.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    assert fps >= 20 and robots == len(XY), (fps, robots)
    assert server.client["fps"] >= 20  # the page also reports it with every poll
