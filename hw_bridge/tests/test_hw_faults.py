"""Fault injection, and what real cflib does about it (measured, over UDP loopback)."""

from __future__ import annotations

import threading
import time

import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from clae_hw.sitl import Faults, SoftSwarm
from hw_helpers import free_ports


def _logging(scf: SyncCrazyflie, period_ms: int = 10) -> list[int]:
    """Start a stateEstimate.x block; the drone timestamps (ms) of the packets that
    arrive, in arrival order."""
    arrivals: list[int] = []
    config = LogConfig(name="x", period_in_ms=period_ms)
    config.add_variable("stateEstimate.x", "float")
    config.data_received_cb.add_callback(lambda ts, data, conf: arrivals.append(ts))
    scf.cf.log.add_config(config)
    config.start()
    return arrivals


def _events(cf: Crazyflie) -> list[tuple[str, str]]:
    seen: list[tuple[str, str]] = []
    cf.connection_lost.add_callback(lambda uri, msg: seen.append(("connection_lost", msg)))
    cf.disconnected.add_callback(lambda uri: seen.append(("disconnected", "")))
    return seen


def _count_during(arrivals: list[int], seconds: float) -> int:
    start = len(arrivals)
    time.sleep(seconds)
    return len(arrivals) - start


def _delivered(server, arrivals: list[int], seconds: float) -> tuple[int, int]:
    """Log packets the server sent during ``seconds`` (its counter) and how many of those
    arrived (by their timestamps, the drone's clock; late ones are waited for): what the
    link delivered, whatever the machine's load did to the sending rate."""
    first, sent = server.model.clock_ms(), server.stats["log_data"]
    time.sleep(seconds)
    last, sent = server.model.clock_ms(), server.stats["log_data"] - sent
    time.sleep(0.5)  # the late ones (latency, a busy receiver)
    return sent, sum(1 for ts in list(arrivals) if first <= ts <= last)


def test_faults_are_seeded_and_checked() -> None:
    """The same seed drops the same packets; probabilities outside [0, 1] are refused;
    silence drops everything both ways, resume stops that."""
    a, b = Faults(loss=0.3, seed=7), Faults(loss=0.3, seed=7)
    draws = [a.drop_out() for _ in range(200)]
    assert draws == [b.drop_out() for _ in range(200)] and 30 < sum(draws) < 90
    with pytest.raises(ValueError):
        Faults(loss=1.5)
    with pytest.raises(ValueError):
        a.set_latency(-1)
    a.set_loss(0.0)
    a.silence()
    assert a.drop_in() and a.drop_out()
    a.resume()
    assert not a.drop_in() and not a.drop_out()
    a.set_loss(0.0, loss_out=1.0)
    assert a.drop_out() and not a.drop_in()


def test_link_survives_20_percent_loss(swarm, connect) -> None:
    """With 20 % of packets dropped both ways (set at run time), cflib keeps receiving
    about 80 % of the 100 Hz log data (counted against what the server sent, by the
    drone's timestamps) and never reports the link lost."""
    drones = swarm(1, seed=11)
    scf = connect(drones.uris[0])
    seen = _events(scf.cf)
    arrivals = _logging(scf)
    time.sleep(0.3)
    drones[0].faults.set_loss(0.2)
    sent, got = _delivered(drones[0], arrivals, 2.0)
    drones[0].faults.set_loss(0.0)
    assert sent >= 50 and 0.6 * sent <= got <= 0.92 * sent, (sent, got)
    assert drones[0].faults.dropped_out > 0 and drones[0].faults.dropped_in > 0
    assert seen == [] and scf.cf.link is not None


def test_one_lost_param_reply_wedges_cflib_param_updater(swarm, connect) -> None:
    """cflib never resends over UDP: when the echo of a param write is lost, the write
    is applied but never confirmed, and cflib's param queue then waits forever, so later
    writes are not even sent. The bridge must retry by other means (or reconnect)."""
    drones = swarm(1)
    scf = connect(drones.uris[0])
    model, faults = drones[0].model, drones[0].faults
    confirmed = threading.Event()
    scf.cf.param.add_update_callback(group="clae", name="goalX",
                                     cb=lambda name, value: confirmed.set())
    faults.set_loss(0.0, loss_out=1.0)
    scf.cf.param.set_value("clae.goalX", 2.0)
    assert not confirmed.wait(0.5)
    assert model.get_param("clae.goalX") == 2.0  # the write itself arrived
    faults.set_loss(0.0)
    scf.cf.param.set_value("clae.goalY", 3.0)
    time.sleep(0.5)
    assert model.get_param("clae.goalY") == 0.0  # never sent: the queue is stuck
    assert drones[0].stats["param_write"] == 1


def test_silence_goes_unnoticed_and_resume_brings_data_back(swarm, connect) -> None:
    """While a server is silent cflib gets no data, but reports nothing: no
    ``connection_lost``, no ``disconnected``, ``is_connected()`` stays true and only its
    ping latency stops updating. After ``resume()`` the same log block delivers again."""
    drones = swarm(1)
    scf = connect(drones.uris[0])
    seen = _events(scf.cf)
    pings: list[float] = []
    scf.cf.link_statistics.latency_updated.add_callback(lambda ms: pings.append(ms))
    arrivals = _logging(scf)
    time.sleep(0.3)
    assert arrivals and pings
    drones[0].silence()
    time.sleep(0.05)
    pings.clear()
    assert _count_during(arrivals, 1.5) == 0
    assert pings == [] and seen == [] and scf.cf.is_connected() and scf.cf.link is not None
    drones[0].resume()
    assert _count_during(arrivals, 0.5) >= 30
    assert pings and seen == []


def test_closed_server_is_reported_as_connection_lost(swarm, connect) -> None:
    """A server that is gone (socket closed) is noticed within about one ping: ICMP port
    unreachable makes cflib's UDP receive fail, and cflib calls ``connection_lost``."""
    drones = swarm(1)
    scf = connect(drones.uris[0])
    seen = _events(scf.cf)
    lost = threading.Event()
    scf.cf.connection_lost.add_callback(lambda uri, msg: lost.set())
    start = time.monotonic()
    drones[0].close()
    assert lost.wait(3.0), "cflib did not report the closed server"
    print(f"\nconnection_lost {time.monotonic() - start:.2f} s after the server closed")
    assert ("disconnected", "") in seen
    assert any(kind == "connection_lost" and "refused" in msg for kind, msg in seen)


def test_latency_delays_every_reply(swarm, connect) -> None:
    """``latency_ms`` delays outgoing packets: cflib's ping latency rises past it and log
    data keeps its rate (every packet the server sent meanwhile arrives)."""
    drones = swarm(1)
    scf = connect(drones.uris[0])
    pings: list[float] = []
    scf.cf.link_statistics.latency_updated.add_callback(lambda ms: pings.append(ms))
    arrivals = _logging(scf)
    time.sleep(0.2)
    drones[0].faults.set_latency(60.0)
    time.sleep(0.3)
    pings.clear()
    sent, got = _delivered(drones[0], arrivals, 1.0)
    assert pings and min(pings) >= 55.0, pings
    assert sent >= 25 and got >= sent - 2, (sent, got)


def test_silent_server_blocks_open_link() -> None:
    """Against a server that never answers, cflib's ``open_link`` does not return (there
    is no connect timeout over UDP): callers need their own watchdog."""
    with SoftSwarm(1, free_ports(1)) as drones:
        drones[0].silence()
        scf = SyncCrazyflie(drones.uris[0], cf=Crazyflie())
        thread = threading.Thread(target=lambda: _quiet(scf.open_link), daemon=True)
        thread.start()
        thread.join(1.0)
        assert thread.is_alive(), "open_link returned against a silent server"
        assert drones[0].faults.dropped_in >= 1
        scf._connect_event.set()  # unblock it (cflib has no public way), it then fails
        thread.join(3.0)
        assert not thread.is_alive()


def _quiet(fn) -> None:
    try:
        fn()
    except Exception:
        pass
