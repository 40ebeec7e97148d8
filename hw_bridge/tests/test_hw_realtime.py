"""Real time and a loaded machine: the software swarm's clock falls behind wall time when the
machine is busy; it says so (``sitl.lagMs``), and the bridge follows the drones' clocks
(every flight-phase wait and the safety checks' ages are in drone time) and warns.

* The drone clock's rate, the swarm's clock, drone-time deadlines and the safety checks
  in drone time (fake clocks: nothing here depends on how busy the machine is).
* The lag monitor warns once per episode of lag and says when it ends.
* A world made to fall behind (every tick slowed down to >= 20 ms) serves a growing
  ``sitl.lagMs``, and the bridge warns with the measured ratio.
* A flight whose drones' clocks run at half speed takes off, flies its steered seconds
  (of drone time) and confirms every landing, and the report records the lag.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from types import SimpleNamespace

import pytest
from bridge_helpers import BRIDGE_PORTS, FAST, REPO, flew, kinds, spec_for
from clae_hw.appsource import FirmwareTocs, load_tocs
from clae_hw.bridge.deploy import DeployPlan, LogRates, deploy, ensure_logs
from clae_hw.bridge.flight import LAG_RATIO, ClockMonitor, Flight, FlightReport
from clae_hw.bridge.link import SwarmLink
from clae_hw.bridge.logs import SITL_LAG
from clae_hw.bridge.safety import ESTIMATE, LINK, SafetyPolicy, assess
from clae_hw.bridge.state import STAMP_WRAP, STATE_BLOCK, DroneState, SwarmClock
from clae_hw.bridge.watchdog import DroneDeadline
from clae_hw.commands import Takeoff
from clae_hw.sitl import ClaeAppModel, SoftSwarm
from clae_hw.sitl.world import SimWorld
from clae_hw.toc import LOG_TYPE_NAMES, Toc, TocEntry
from hw_helpers import free_ports, wait_until, watchdog

FORMATION = REPO / "clae_sdk" / "artifacts" / "formation" / "clae"
STATE_VALUES = {f"stateEstimate.{k}": 0.0 for k in ("x", "y", "z", "vx", "vy", "vz", "roll",
                                                     "pitch", "yaw")}


class Wall:
    """A hand-driven wall clock."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _feed(state: DroneState, wall: Wall, seconds: float, rate: float, stamp: list[float],
          period: float = 0.01) -> None:
    """Packets every ``period`` wall s for ``seconds``, the drone clock at ``rate``."""
    for _ in range(int(round(seconds / period))):
        wall.t += period
        stamp[0] += period * rate * 1000.0
        state.update(STATE_BLOCK, int(stamp[0]) % STAMP_WRAP, STATE_VALUES)


def with_lag_log(tocs: FirmwareTocs) -> FirmwareTocs:
    """``tocs`` with the software swarm's ``sitl.lagMs`` (uint32) in the log TOC, unless it
    has it already."""
    if SITL_LAG in tocs.logs:
        return tocs
    group, name = SITL_LAG.split(".")
    logs = Toc([*tocs.logs, TocEntry(group, name, LOG_TYPE_NAMES["LOG_UINT32"])], "log")
    return FirmwareTocs(params=tocs.params, logs=logs, warnings=tocs.warnings)


# ---------------------------------------------------------------- clocks, deadlines, checks
def test_drone_clock_rate_swarm_clock_and_deadlines() -> None:
    """A drone clock at half speed measures 0.5 (across the 24-bit wrap); the swarm clock
    is the furthest drone clock's advance; a drone-time deadline passes after its seconds
    of drone time, or after the wall-clock backstop when no drone sends."""
    wall = Wall()
    half, full = DroneState(clock=wall), DroneState(clock=wall)
    assert half.view().rate == 1.0 and half.drone_ms() is None  # no data: wall speed
    clock = SwarmClock([half, full])
    stamp_half, stamp_full = [STAMP_WRAP - 700.0], [5000.0]  # the half clock wraps
    deadline = DroneDeadline(clock, 1.0, wall=wall)
    for _ in range(200):  # 2 s of wall time
        _feed(half, wall, 0.01, 0.5, stamp_half)
        stamp_full[0] += 10.0
        full.update(STATE_BLOCK, int(stamp_full[0]), STATE_VALUES)
        if deadline.passed():
            break
    assert deadline.elapsed() == pytest.approx(1.0, abs=0.02)
    assert wall.t - 100.0 == pytest.approx(1.0, abs=0.02)  # the full-speed drone leads
    _feed(half, wall, 2.0, 0.5, stamp_half)
    view = half.view()
    assert view.rate == pytest.approx(0.5, abs=0.02)
    assert view.drone_ms is not None and view.drone_ms > STAMP_WRAP  # unwrapped
    assert SwarmClock([half]).now() == 0.0
    only_half = SwarmClock([half])
    start = wall.t
    slow = DroneDeadline(only_half, 1.0, wall=wall)
    while not slow.passed():
        _feed(half, wall, 0.01, 0.5, stamp_half)
    assert wall.t - start == pytest.approx(2.0, abs=0.03)  # 1 s of drone time at 0.5
    silent = DroneDeadline(only_half, 1.0, wall=wall)  # nothing arrives any more
    wall.t += silent.backstop - 0.01
    assert not silent.passed()
    wall.t += 0.02
    assert silent.passed() and silent.backstopped() and silent.elapsed() == 0.0


def test_safety_ages_are_in_drone_time_with_a_wall_backstop() -> None:
    """At half speed a drone's data may be 0.8 wall s old (0.4 s of its time) and still
    fresh, not at 1.2 s; its frozen timestamp likewise; a clock at full speed keeps the
    0.5 s limits; a clock that crawled (0.05) still counts as lost after 2.5 wall s."""
    policy = SafetyPolicy()
    for rate, fine, lost in ((0.5, 0.8, 1.2), (1.0, 0.45, 0.55), (0.05, 2.4, 2.6)):
        wall = Wall()
        state = DroneState(clock=wall)
        _feed(state, wall, 3.0, rate, [1000.0])
        wall.t += fine
        assert assess(state.view(), policy) is None, (rate, fine)
        wall.t += lost - fine
        verdict = assess(state.view(), policy)
        assert verdict is not None and verdict[0] == LINK and "no log data" in verdict[1]
        # packets keep coming with the same timestamp: stale after the same limits
        frozen = DroneState(clock=wall)
        stamp = [1000.0]
        _feed(frozen, wall, 3.0, rate, stamp)
        _feed(frozen, wall, fine, 0.0, stamp)
        assert assess(frozen.view(), policy) is None, (rate, fine)
        _feed(frozen, wall, lost - fine, 0.0, stamp)
        verdict = assess(frozen.view(), policy)
        assert verdict is not None and verdict[0] == ESTIMATE and "stale" in verdict[1]


def test_the_lag_monitor_warns_once_per_episode() -> None:
    """Clocks at 0.5 of wall speed: one warning with the measured ratio however long it
    lasts; back at full speed: the episode ends ("keep up again"); slow again: a second
    warning. All recorded in the report."""
    wall = Wall()
    states = [DroneState(clock=wall) for _ in range(2)]
    events: list[tuple[str, str]] = []
    report = FlightReport()
    flight = SimpleNamespace(
        link=SimpleNamespace(drones=[SimpleNamespace(state=s) for s in states]),
        clock=SwarmClock(states), policy=SafetyPolicy(), report=report, _t0=wall.t,
        event=lambda drone, kind, message: events.append((kind, message)))
    monitor = ClockMonitor(flight, wall=wall)  # type: ignore[arg-type]
    stamps = [[0.0], [0.0]]

    def run(seconds: float, rate: float) -> None:
        for i in range(int(round(seconds / 0.01))):  # both drones every 10 ms
            wall.t += 0.01
            for state, stamp in zip(states, stamps, strict=True):
                stamp[0] += 10.0 * rate
                state.update(STATE_BLOCK, int(stamp[0]), STATE_VALUES)
            if i % 5 == 0:
                monitor.check()

    run(8.0, 0.5)
    assert [k for k, _ in events] == ["clock lag"]
    assert "0.50 of wall speed" in events[0][1] and "WARNING" in events[0][1]
    run(6.0, 1.0)
    assert [k for k, _ in events] == ["clock lag", "clock ok"]
    run(6.0, 0.4)
    assert [k for k, _ in events] == ["clock lag", "clock ok", "clock lag"]
    assert len(report.clock_lags) == 2 and report.clock_lags[0].ended is not None
    assert report.clock_lags[0].min_ratio == pytest.approx(0.5, abs=0.03)
    assert report.clock_lags[1].ratio < LAG_RATIO and report.clock_lags[1].ended is None
    assert report.clock_lags[1].min_ratio == pytest.approx(0.4, abs=0.03)


# ---------------------------------------------------------------- a world behind wall time
@pytest.fixture(scope="module")
def core_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("core")


def test_a_world_behind_wall_time_serves_a_growing_lag_and_the_bridge_warns(
        core_cache: Path, tmp_path: Path, app_names, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every tick of the world made to take at least 20 ms of wall time (it runs at half
    speed at most): ``SimWorld.lag_ms`` and the served ``sitl.lagMs`` grow, and the
    bridge's clock monitor warns with a ratio below 0.6, naming sitl.lagMs."""
    tocs = with_lag_log(load_tocs())
    sim = SimWorld(FORMATION, "random_to_square", 0, 8, tocs.params.defaults(),
                   core_cache=core_cache, record=False)
    for _ in range(3):
        sim.step()
    assert sim.lag_ms == 0  # stepped by hand: no wall time to be behind
    step = sim.step

    def slow_step() -> None:
        step()
        time.sleep(0.02)

    monkeypatch.setattr(sim, "step", slow_step)
    swarm = SoftSwarm(8, free_ports(8, BRIDGE_PORTS), make_model=lambda i, _: sim.drones[i],
                      tocs=tocs)
    link = SwarmLink(swarm.uris, tmp_path / "toc", connect_timeout=5.0, param_timeout=0.1,
                     log=lambda _: None)
    sim.start()
    lines: list[str] = []
    try:
        watchdog(link.open, 30.0, what="SwarmLink.open")
        watchdog(lambda: ensure_logs(link, app_names, None, LogRates()), 30.0,
                 what="ensure_logs")
        flight = Flight(link, spec_for(swarm.uris), app_names, log=lines.append)
        served: list[float] = []

        def warned() -> bool:
            flight.monitor.check()
            value = link.drones[0].state.view().values.get(SITL_LAG)
            if value is not None and (not served or value != served[-1]):
                served.append(value)
            return bool(flight.report.clock_lags)

        assert wait_until(warned, 60.0, step=0.05), lines
        world_ticks = sim.tick
        assert wait_until(lambda: sim.tick >= world_ticks + 100, 60.0)  # 1 s of world time
        warned()
    finally:
        watchdog(link.close, 15.0, what="SwarmLink.close")
        swarm.close()
        sim.close()
    lag = flight.report.clock_lags[0]
    print(f"\nworld at {lag.ratio:.2f} of wall speed; sitl.lagMs {served[0]:.0f} -> "
          f"{served[-1]:.0f} ms; {sim.overruns} overruns; {lines[0]}")
    assert lag.ratio < 0.6 and lag.lag_ms is not None
    assert "WARNING" in lines[0] and f"{lag.ratio:.2f} of wall speed" in lines[0]
    assert "sitl.lagMs" in lines[0]
    assert all(b >= a for a, b in zip(served, served[1:], strict=False))
    assert served[-1] - served[0] >= 500  # 1 s of world time took >= 2 s of wall time
    assert sim.lag_ms >= served[-1]  # stopped: the world's last word


# ---------------------------------------------------------------- a flight at half speed
class HalfSpeedModel(ClaeAppModel):
    """A ``ClaeAppModel`` whose clock (its log timestamps and its high-level commander's
    segments) runs at half wall speed; it keeps the drone time of every clae.enable write."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, clock=lambda: time.monotonic() * 0.5, **kwargs)  # type: ignore
        self.enable_ms: list[tuple[int, float, float]] = []  # drone ms, value, z

    def set_param(self, name: str, value: float) -> None:
        if name == "clae.enable":
            self.enable_ms.append((self.clock_ms(), value, self.state()["z"]))
        super().set_param(name, value)


def test_a_flight_at_half_speed_takes_off_flies_and_confirms_its_landing(
        bridge, velocity_bundle, app_names) -> None:
    """Drones whose clocks run at half speed: every one takes off (its whole take-off: CLAE
    gets it at the take-off height), CLAE flies them for the
    flight's 2 s of their time (their own clocks between clae.enable = 1 and 0), every
    landing is confirmed, nothing is excluded; the bridge warns once with a ratio near
    0.5 and the report records it."""
    drones, link = bridge(4, velocity_bundle.weights_hash, model=HalfSpeedModel)
    spec = spec_for(drones.uris)
    watchdog(lambda: deploy(link, DeployPlan(spec, velocity_bundle, app_names),
                            log=lambda _: None), 60.0, what="deploy")
    lines: list[str] = []
    flight = Flight(link, spec, app_names, settings=FAST, log=lines.append)
    report = watchdog(lambda: flight.run(2.0), 120.0, what="Flight.run")
    assert report.outcome == "completed", lines
    assert not report.excluded and all(report.landed.values()), lines
    assert report.seconds_flown == pytest.approx(2.0, abs=0.05)
    for server in drones:
        model = server.model
        assert flew(model)
        assert kinds(model, Takeoff)[0].duration == pytest.approx(FAST.takeoff_seconds)
        on = [(ms, z) for ms, value, z in model.enable_ms if value == 1]
        off = [ms for ms, value, _ in model.enable_ms if value == 0 and on and ms > on[0][0]]
        assert on and off, model.enable_ms
        assert on[0][1] == pytest.approx(FAST.height)  # CLAE got it at the take-off height
        on = [ms for ms, _ in on]
        assert (off[0] - on[0]) / 1000.0 >= 2.0 - 0.05, model.enable_ms  # drone seconds
    warnings = [line for line in lines if "clocks run behind" in line]
    assert len(warnings) == 1, lines
    assert len(report.clock_lags) == 1 and 0.35 < report.clock_lags[0].ratio < 0.6
    assert report.clock_ratio is not None and 0.35 < report.clock_ratio < 0.6
    assert math.isfinite(report.clock_lags[0].min_ratio)
    print(f"\nhalf-speed flight: ratio {report.clock_ratio:.2f}; {warnings[0]}")
