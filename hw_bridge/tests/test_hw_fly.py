"""``clae hw fly`` against the software swarm: take-off and landing reach the models,
telemetry arrives in a real zenoh session, and the safety policy under loss, silence, bad
estimates and Ctrl-C. Real cflib over UDP; every blocking call under a watchdog."""

from __future__ import annotations

import os
import signal
import threading
import time
from dataclasses import replace

import pytest
from bridge_helpers import FAST, FaultyModel, flew, kinds, spec_for
from clae_hw.bridge.deploy import DeployPlan, LogRates, deploy, ensure_logs
from clae_hw.bridge.errors import BridgeError
from clae_hw.bridge.flight import Flight
from clae_hw.bridge.safety import SafetyPolicy
from clae_hw.bridge.telemetry import TelemetryBridge
from clae_hw.commands import EmergencyStop, Land, Stop, Takeoff
from hw_helpers import wait_until, watchdog

from clae_sdk.telemetry import TelemetryPublisher, TelemetrySubscriber


def _deployed(bridge, bundle, names, n: int = 8, **kwargs):
    drones, link = bridge(n, bundle.weights_hash, **kwargs)
    spec = spec_for(drones.uris)
    watchdog(lambda: deploy(link, DeployPlan(spec, bundle, names), log=lambda _: None), 30.0,
             what="deploy")
    return drones, link, spec


def _fly(flight: Flight, seconds: float):
    return watchdog(lambda: flight.run(seconds), seconds + 15.0, what="Flight.run")


def test_fly_8_drones_with_telemetry_in_zenoh(bridge, velocity_bundle, app_names, pair) -> None:
    """Take-off and landing reach all 8 models, clae.enable is 1 while CLAE flies and 0
    after; a subscriber on a real zenoh session (loopback) gets the world and the state of
    cf0..cf7 with the models' positions and the bundle's latents."""
    drones, link, spec = _deployed(bridge, velocity_bundle, app_names)
    for server in drones:
        server.model.set_log("claeEdit.p0", 2.5)  # gain of the first latent
        shown = min(len(velocity_bundle.latents), 16)  # the latents whose pair is logged
        server.model.set_log(f"claeEdit.p{shown}", 0.05)  # the first latent's offset
        server.model.set_log("claeCtl.f0", 0.4)
    sub_session, pub_session = pair
    subscriber = TelemetrySubscriber(sub_session, "hwtest")
    publisher = TelemetryPublisher(pub_session, "hwtest")
    try:
        assert publisher.wait_for_subscribers(5.0)
        telemetry = TelemetryBridge(publisher, link.drones, spec, app_names, velocity_bundle)
        enabled: list[float] = []
        flight = Flight(link, spec, app_names, telemetry=telemetry, log=lambda _: None)
        watcher = threading.Thread(target=lambda: enabled.extend(
            [wait_until(lambda: drones[0].model.get_param("clae.enable") == 1, 5.0)]),
            daemon=True)
        watcher.start()
        report = _fly(flight, 1.0)
        watcher.join(1.0)
        messages = list(subscriber.messages(timeout=1.0))
    finally:
        publisher.close()
        subscriber.close()
    assert report.outcome == "completed" and not report.excluded and all(report.landed.values())
    assert enabled == [True]
    for server in drones:
        assert flew(server.model), server.model.commands
        assert server.model.get_param("clae.enable") == 0
        assert kinds(server.model, Takeoff)[0].height == FAST.height
    worlds = [m for m in messages if m.kind == "world"]
    assert worlds and len(worlds[0].payload["obstacles"]) == 4
    states = [m for m in messages if m.kind == "state"]
    assert {m.robot for m in states} == set(range(8))
    assert len(states) >= 8 * 50  # ~100 Hz for ~2 s, minus nothing
    top = max((m for m in states if m.robot == 3), key=lambda m: m.payload["pos"][2])
    assert top.payload["pos"][0] == pytest.approx(1.5, abs=1e-5)
    assert top.payload["pos"][2] == pytest.approx(1.0, abs=1e-3)
    # the app logs the gains and offsets of the first 16 latents (CLAE_APP_LOG_PARAMS 32)
    assert top.payload["latents"] == list(velocity_bundle.latents[:16])
    assert top.payload["gains"][0] == pytest.approx(2.5)
    assert top.payload["offsets"][0] == pytest.approx(0.05)
    assert top.payload["thrusts"][0] == pytest.approx(0.4)
    assert top.payload["goal"] == [1.5, 2.0, 1.0]


def test_20_percent_loss_keeps_every_link_and_completes(bridge, velocity_bundle,
                                                        app_names) -> None:
    """With 20 % loss both ways during the flight no drone is excluded (the 0.5 s data age
    limit is far from 10 ms packets at 80 %), every model takes off and lands, and the
    confirmed writes (clae.enable) got through by resending."""
    drones, link, spec = _deployed(bridge, velocity_bundle, app_names, seed=21)
    for server in drones:
        server.faults.set_loss(0.2)
    report = _fly(Flight(link, spec, app_names, log=lambda _: None), 1.5)
    for server in drones:
        server.faults.set_loss(0.0)
    assert report.outcome == "completed", report.events
    assert not report.excluded and all(report.landed.values())
    assert all(flew(s.model) for s in drones)
    assert all(s.faults.dropped_out > 0 for s in drones)
    assert max(report.max_age.values()) < 0.5


def test_silent_drone_is_landed_within_1_s_and_the_rest_fly_on(bridge, velocity_bundle,
                                                               app_names) -> None:
    """A drone whose link goes silent mid-run (cflib reports nothing) is excluded and its
    landing commanded (sent blind, logged) within 1 s; the others fly the run to its end.
    After ``resume()`` the repeated land sequence reaches its model, which lands."""
    drones, link, spec = _deployed(bridge, velocity_bundle, app_names, n=4)
    flight = Flight(link, spec, app_names, log=lambda _: None)
    silenced: list[float] = []

    def silence_then_resume() -> None:
        wait_until(lambda: drones[0].model.get_param("clae.enable") == 1, 5.0)
        time.sleep(0.3)
        drones[3].silence()
        silenced.append(time.monotonic() - flight._t0)
        time.sleep(1.2)
        drones[3].resume()

    thread = threading.Thread(target=silence_then_resume, daemon=True)
    thread.start()
    report = _fly(flight, 2.5)
    thread.join(2.0)
    excluded = report.first("excluded", 3)
    commanded = report.first("land commanded", 3)
    assert excluded is not None and "no log data" in excluded.message
    assert commanded is not None and commanded.t - silenced[0] < 1.0
    assert "sent blind" in commanded.message
    assert set(report.excluded) == {3}
    for i, server in enumerate(drones):
        if i != 3:  # the others flew the run to its end, then landed
            assert flew(server.model)
            assert "end of the run" in report.first("land commanded", i).message
    assert kinds(drones[3].model, Land), "the land never reached the resumed drone"
    assert report.landed[3] and report.land_attempts[3] > 1
    assert report.outcome == "completed" and all(report.landed.values())


def test_link_loss_policy_land_lands_everyone(bridge, velocity_bundle, app_names) -> None:
    """With ``on_link_loss = land`` one silent drone lands the whole swarm at once."""
    drones, link, spec = _deployed(bridge, velocity_bundle, app_names, n=4)
    flight = Flight(link, spec, app_names, policy=SafetyPolicy(on_link_loss="land"),
                    log=lambda _: None)

    def silence() -> None:
        wait_until(lambda: drones[0].model.get_param("clae.enable") == 1, 5.0)
        time.sleep(0.2)
        drones[1].silence()

    threading.Thread(target=silence, daemon=True).start()
    report = _fly(flight, 10.0)
    assert report.outcome == "landed early" and report.first("land all") is not None
    assert set(report.excluded) == {1}
    for i in (0, 2, 3):
        assert flew(drones[i].model) and report.landed[i]


def test_a_slow_climb_is_waited_for_and_one_that_stops_short_is_excluded(
        bridge, velocity_bundle, app_names) -> None:
    """A drone that reaches the take-off height 0.6 s after the commanded 0.4 s (a late
    packet, a lagging controller) is handed to CLAE like the others; one that stops at
    0.3 m of 1 m is excluded ("did not take off"), landed and never gets clae.enable = 1."""
    drones, link, spec = _deployed(bridge, velocity_bundle, app_names, n=3, model=FaultyModel)
    drones[1].model.climb_lag = 0.6
    drones[2].model.ceiling = 0.3
    enabled: list[bool] = []
    watcher = threading.Thread(target=lambda: enabled.append(
        wait_until(lambda: drones[2].model.get_param("clae.enable") == 1, 3.5)), daemon=True)
    watcher.start()
    report = _fly(Flight(link, spec, app_names, log=lambda _: None), 1.0)
    watcher.join(5.0)
    assert enabled == [False] and report.outcome == "completed"
    assert set(report.excluded) == {2} and "did not take off" in report.excluded[2]
    assert flew(drones[0].model) and flew(drones[1].model)
    assert kinds(drones[2].model, Land) and report.landed[2]
    assert report.first("land commanded", 2) is not None


@pytest.mark.parametrize("fault", ["nan", "frozen"])
def test_bad_estimate_is_excluded_and_landed(bridge, velocity_bundle, app_names,
                                             fault: str) -> None:
    """A non-finite state estimate, or one whose timestamp stops advancing while packets
    keep coming, excludes that drone and lands it; the others fly on."""
    drones, link, spec = _deployed(bridge, velocity_bundle, app_names, n=3, model=FaultyModel)
    flight = Flight(link, spec, app_names, log=lambda _: None)

    def spoil() -> None:
        wait_until(lambda: drones[0].model.get_param("clae.enable") == 1, 5.0)
        if fault == "nan":
            drones[2].model.nan = True
        else:
            drones[2].model.freeze()

    threading.Thread(target=spoil, daemon=True).start()
    report = _fly(flight, 1.5)
    why = report.excluded.get(2, "")
    assert ("non-finite" in why) if fault == "nan" else ("stale" in why), report.excluded
    assert set(report.excluded) == {2}
    assert kinds(drones[2].model, Land) and flew(drones[0].model) and flew(drones[1].model)
    assert report.first("land commanded", 2) is not None


def test_ctrl_c_lands_everything_and_a_second_stops_the_motors(bridge, velocity_bundle,
                                                               app_names) -> None:
    """A real SIGINT during the run (the flight installs its own handler in the main
    thread) lands every drone; a second one during the landing is the emergency stop:
    the supervisor's emergency stop (motors off, locked), CLAE off, high-level stop."""
    drones, link, spec = _deployed(bridge, velocity_bundle, app_names, n=3)
    flight = Flight(link, spec, app_names, log=lambda _: None)
    slow = FAST.__class__(height=1.0, takeoff_seconds=0.4, land_seconds=3.0)
    flight.settings = slow

    def interrupt() -> None:
        wait_until(lambda: drones[0].model.get_param("clae.enable") == 1, 5.0)
        time.sleep(0.2)
        os.kill(os.getpid(), signal.SIGINT)
        wait_until(lambda: all(kinds(s.model, Land) for s in drones), 3.0)
        time.sleep(0.3)
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Thread(target=interrupt, daemon=True)
    timer.start()
    report = flight.run(20.0)  # the main thread: the flight's SIGINT handler is active
    timer.join(2.0)
    assert report.first("interrupted") is not None and report.outcome == "emergency stop"
    for server in drones:
        assert kinds(server.model, Land) and kinds(server.model, Stop)
        assert kinds(server.model, EmergencyStop)
        assert server.model.get_param("clae.enable") == 0
        assert server.model.supervisor_info() & 1 << 6  # locked: the motors cannot run


def test_preflight_refuses_a_drone_away_from_its_start(bridge, velocity_bundle,
                                                       app_names) -> None:
    """Swapped URIs (the swarm file's drone 0 answers from where drone 1 should be): one
    error naming both, and nothing takes off."""
    drones, link = bridge(2, velocity_bundle.weights_hash)
    spec = spec_for(drones.uris)
    swapped = replace(spec, drones=tuple(replace(d, start=spec.drones[1 - d.index].start)
                                         for d in spec.drones))
    ensure_logs(link, app_names, velocity_bundle, LogRates())
    with pytest.raises(BridgeError, match="from its start") as caught:
        watchdog(lambda: Flight(link, swapped, app_names, log=lambda _: None).run(1.0), 10.0,
                 what="Flight.run")
    assert "cf0" in str(caught.value) and "cf1" in str(caught.value)
    assert not any(kinds(s.model, Takeoff) for s in drones)
