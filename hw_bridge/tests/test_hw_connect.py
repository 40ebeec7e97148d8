"""Real cflib finds, connects to and sets params on software Crazyflies over UDP."""

from __future__ import annotations

import struct
import threading
from pathlib import Path

import cflib.crtp
import pytest
from cflib.crazyflie.swarm import CachedCfFactory, Swarm
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from cflib.crtp.crtpstack import CRTPPacket
from clae_hw.appsource import FirmwareTocs
from clae_hw.sitl import SoftSwarm
from clae_hw.stock_toc import STANDARD_LOGS
from clae_hw.toc import PARAM_EXTENDED, PARAM_RONLY, Toc, TocEntry
from hw_helpers import close_all, scan_ports_lock, udp_free, wait_until, watchdog

SCAN_PORTS = range(19850, 19852)  # cflib's UDP scan only probes 19850-19859


def test_scan_finds_servers_and_not_a_silent_one(monkeypatch: pytest.MonkeyPatch) -> None:
    """``scan_interfaces()`` lists servers on 19850-19851 (skipped when those ports are
    taken, e.g. by a running ``clae hw sim``); a silenced one does not answer the probe."""
    monkeypatch.setenv("SCAN_ADDRESS", "127.0.0.1")
    with scan_ports_lock():
        if not all(udp_free(p) for p in SCAN_PORTS):
            pytest.skip("UDP ports 19850-19851 are in use")
        with SoftSwarm(len(SCAN_PORTS), SCAN_PORTS[0]) as swarm:
            found = [uri for uri, _ in watchdog(cflib.crtp.scan_interfaces, 30.0)]
            assert set(swarm.uris) <= set(found), found
            swarm[1].silence()
            found = [uri for uri, _ in watchdog(cflib.crtp.scan_interfaces, 30.0)]
            assert swarm.uris[0] in found and swarm.uris[1] not in found


def _set_and_confirm(scf: SyncCrazyflie, name: str, value: float) -> str:
    """``set_value`` confirmed by the update callback; the confirmed string."""
    done = threading.Event()
    seen: list[str] = []
    group, param = name.split(".")

    def updated(_name: str, text: str) -> None:
        seen.append(text)
        done.set()

    scf.cf.param.add_update_callback(group=group, name=param, cb=updated)
    scf.cf.param.set_value(name, value)
    assert done.wait(5.0), f"no update callback for {name}"
    scf.cf.param.remove_update_callback(group=group, name=param, cb=updated)
    return seen[-1]


def test_eight_drones_connect_read_and_write_params_with_cache(swarm, tmp_path: Path) -> None:
    """cflib's ``Swarm`` with ``CachedCfFactory`` connects to 8 servers at once; params read
    as the firmware defaults and written values are confirmed by cflib and stored by the
    model; a second connect takes both TOCs from the cache (no item requests)."""
    drones = swarm(8)
    factory = CachedCfFactory(rw_cache=str(tmp_path / "cache"))
    cfs = Swarm(drones.uris, factory=factory)
    watchdog(cfs.open_links, 20.0, what="Swarm.open_links")
    try:
        watchdog(cfs.parallel_safe, 20.0, lambda scf: scf.wait_for_params())
        for i, uri in enumerate(drones.uris):
            scf = cfs._cfs[uri]
            assert scf.cf.platform.get_protocol_version() == 12
            assert float(scf.cf.param.get_value("clae.goalZ")) == drones[i].model.get_param(
                "clae.goalZ")
            assert scf.cf.param.get_value("commander.enHighLevel") == "0"
            assert scf.cf.param.get_value("clae.nbrTmo") == str(
                int(drones[i].model.get_param("clae.nbrTmo")))

        def write(scf: SyncCrazyflie, i: int) -> None:
            assert _set_and_confirm(scf, "clae.goalX", i + 0.25) == str(i + 0.25)
            assert _set_and_confirm(scf, "commander.enHighLevel", 1) == "1"

        args = {uri: [i] for i, uri in enumerate(drones.uris)}
        watchdog(cfs.parallel_safe, 30.0, write, args, what="set_value on 8 drones")
        for i, server in enumerate(drones):
            assert server.model.get_param("clae.goalX") == i + 0.25
            assert server.model.get_param("commander.enHighLevel") == 1
    finally:
        close_all(list(cfs._cfs.values()))
    first = [(s.stats["log_toc_item"], s.stats["param_toc_item"]) for s in drones]
    assert all(log == len(drones.tocs.logs) and par == len(drones.tocs.params)
               for log, par in first), first
    assert len(list((tmp_path / "cache").glob("*.json"))) == 2  # one log and one param TOC

    again = Swarm(drones.uris, factory=factory)
    watchdog(again.open_links, 20.0, what="Swarm.open_links (cached)")
    try:
        watchdog(again.parallel_safe, 20.0, lambda scf: scf.wait_for_params())
        for i, uri in enumerate(drones.uris):
            assert again._cfs[uri].cf.param.get_value("clae.goalX") == str(i + 0.25)
    finally:
        close_all(list(again._cfs.values()))
    assert [(s.stats["log_toc_item"], s.stats["param_toc_item"]) for s in drones] == first
    assert all(s.stats["log_toc_info"] == 2 for s in drones)


def test_platform_queries_and_unknown_param(swarm, connect) -> None:
    """Firmware tag and device type queries (13/1 cmd 1, 2) and memory count (0 memories);
    a read of a param id past the TOC gets ENOENT, as from the firmware."""
    drones = swarm(1)
    scf = connect(drones.uris[0])
    replies: dict[tuple[int, int], list[bytes]] = {}
    got = threading.Event()

    def on_packet(pk) -> None:
        replies.setdefault((pk.port, pk.channel), []).append(bytes(pk.data))
        got.set()

    scf.cf.add_header_callback(on_packet, 13, 1)
    scf.cf.add_header_callback(on_packet, 2, 1)
    for port, channel, data in ((13, 1, b"\x01"), (13, 1, b"\x02"),
                                (2, 1, struct.pack("<H", 999))):
        pk = CRTPPacket()
        pk.set_header(port, channel)
        pk.data = data
        scf.cf.send_packet(pk)
    assert wait_until(lambda: sum(len(v) for v in replies.values()) >= 3, 5.0)
    version = replies[(13, 1)]
    assert version[0][:1] == b"\x01" and version[0][1:].decode() == drones[0].firmware_tag
    assert version[1][:1] == b"\x02" and version[1][1:].decode() == drones[0].device_type
    assert replies[(2, 1)][-1] == struct.pack("<HB", 999, 2)  # ENOENT
    assert scf.cf.mem.nbr_of_mems == 0



def test_persistent_readonly_params_defaults_and_set_by_name(swarm, connect) -> None:
    """A TOC with a persistent and a read-only param: cflib's extended-type requests are
    answered (the connect completes and marks it persistent), writes to the read-only one
    are refused by cflib, default values come back, and ``set_value_raw`` (set by name on
    the misc channel) reaches the model."""
    tocs = FirmwareTocs(
        params=Toc([TocEntry("app", "keep", 0x09 | PARAM_EXTENDED, 42),
                    TocEntry("app", "fixed", 0x08 | PARAM_RONLY, 7),
                    TocEntry("app", "gain", 0x06, 1.5)], "param"),
        logs=Toc(STANDARD_LOGS, "log"))
    drones = swarm(1, tocs=tocs)
    param = connect(drones.uris[0]).cf.param
    assert param.toc.get_element_by_complete_name("app.keep").is_persistent()
    assert not param.toc.get_element_by_complete_name("app.gain").is_persistent()
    assert (param.get_value("app.keep"), param.get_value("app.fixed")) == ("42", "7")
    with pytest.raises(AttributeError):
        param.set_value("app.fixed", 3)
    defaults: dict[str, object] = {}
    param.get_default_value("app.gain", lambda name, value: defaults.update({name: value}))
    assert wait_until(lambda: "app.gain" in defaults, 3.0) and defaults["app.gain"] == 1.5
    param.set_value_raw("app.gain", 0x06, 2.5)
    assert wait_until(lambda: drones[0].model.get_param("app.gain") == 2.5, 3.0)
    assert drones[0].stats["param_misc_7"] == 1  # one extended-type request
