"""Log blocks through real cflib: 100 Hz data from 8 drones, stop, delete, and the
firmware's refusals (E2BIG, ENOENT, EEXIST, ENOMEM)."""

from __future__ import annotations

import errno
import statistics
import threading
import time

import pytest
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.swarm import CachedCfFactory, Swarm
from cflib.crtp.crtpstack import CRTPPacket
from hw_helpers import close_all, wait_until, watchdog

EDIT = [f"claeEdit.p{i}" for i in range(6)]
STATE = ["stateEstimate.x", "stateEstimate.y", "stateEstimate.z"]
SECONDS = 2.0


def _block(name: str, variables: list[str], period_ms: int = 10) -> LogConfig:
    config = LogConfig(name=name, period_in_ms=period_ms)
    for var in variables:
        config.add_variable(var, "float")
    return config


def test_eight_drones_log_two_blocks_at_100hz(swarm, tmp_path) -> None:
    """Each of 8 drones delivers ~200 packets in 2 s for a stateEstimate.x/y/z block and a
    claeEdit.p0..p5 block, with the model's values and timestamps 10 ms apart; stop ends
    the data and delete frees the block on the server."""
    drones = swarm(8)
    for i, model in enumerate(drones.models):
        for j, name in enumerate(EDIT):
            model.set_log(name, 10.0 * i + j + 0.5)
    cfs = Swarm(drones.uris, factory=CachedCfFactory(rw_cache=str(tmp_path)))
    watchdog(cfs.open_links, 20.0, what="Swarm.open_links")
    links = list(cfs._cfs.values())
    received: dict[tuple[int, str], list[tuple[int, dict]]] = {}
    lock = threading.Lock()
    configs = []
    try:
        for i, scf in enumerate(links):
            for name, variables in (("state", STATE), ("edit", EDIT)):
                config = _block(name, variables)
                received[(i, name)] = []

                def on_data(ts: int, data: dict, _conf: LogConfig, key=(i, name)) -> None:
                    with lock:
                        received[key].append((ts, data))

                config.data_received_cb.add_callback(on_data)
                scf.cf.log.add_config(config)
                configs.append((i, config))
        cpu0, t0 = drones.reactor.cpu_seconds, time.monotonic()
        sent0 = [server.stats["log_data"] for server in drones]
        for _, config in configs:
            config.start()
        time.sleep(SECONDS)
        for _, config in configs:
            config.stop()
        cpu = (drones.reactor.cpu_seconds - cpu0) / (time.monotonic() - t0)
        assert wait_until(lambda: all(not c.started for _, c in configs), 3.0)
        sent = [server.stats["log_data"] - s0 for server, s0 in zip(drones, sent0, strict=True)]
        time.sleep(0.3)  # the last ones in flight
        with lock:
            counts = {k: len(v) for k, v in received.items()}
        time.sleep(0.2)
        with lock:
            assert {k: len(v) for k, v in received.items()} == counts, "data after stop"
        print(f"\n8 drones x 2 blocks at 100 Hz: {sum(counts.values()) / SECONDS:.0f} packets/s,"
              f" server reactor CPU {100 * cpu:.0f} % of one core;"
              f" per block min {min(counts.values())} max {max(counts.values())}")
        for i in range(len(drones)):  # every packet a server sent arrived
            assert counts[(i, "state")] + counts[(i, "edit")] >= sent[i] - 2, (i, sent, counts)
        for (i, name), packets in received.items():
            # never faster than 100 Hz; as fast on an idle machine (~200 packets, steps of
            # 10 ms); a loaded one (two CPU hogs on 2 cores) sends fewer, later samples: the
            # count only asks that the block streamed, the steps that they are not shorter
            assert 0.2 * SECONDS * 100 <= len(packets) <= 1.1 * SECONDS * 100 + 2, (
                i, name, len(packets))
            stamps = [ts for ts, _ in packets]
            steps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
            assert all(s > 0 for s in steps), "timestamps must increase"
            assert statistics.median(steps) >= 9, steps
            expected = ({"stateEstimate.x": 0.5 * i, "stateEstimate.y": 0.0,
                         "stateEstimate.z": 0.0} if name == "state" else
                        {var: 10.0 * i + j + 0.5 for j, var in enumerate(EDIT)})
            for _, data in packets:
                assert data == pytest.approx(expected)
        for _, config in configs:
            config.delete()
        assert wait_until(lambda: all(not s.logs.blocks for s in drones), 3.0)
    finally:
        close_all(links)


def _settings_replies(scf) -> tuple[list[bytes], threading.Event]:
    replies: list[bytes] = []
    got = threading.Event()

    def on_packet(pk) -> None:
        replies.append(bytes(pk.data))
        got.set()

    scf.cf.add_header_callback(on_packet, 5, 1)
    return replies, got


def _send_raw(scf, data: bytes) -> None:
    pk = CRTPPacket()
    pk.set_header(5, 1)
    pk.data = data
    scf.cf.send_packet(pk)


def test_refusals_are_the_firmwares(swarm, connect) -> None:
    """A block over 26 bytes gets E2BIG and an unknown variable id ENOENT, both reported
    through cflib's ``error_cb``; an unknown variable name is refused by cflib itself; a
    repeated id gets EEXIST, a 17th block ENOMEM and starting a missing block ENOENT."""
    drones = swarm(1)
    scf = connect(drones.uris[0])
    errors: list[tuple[str, str]] = []
    done = threading.Event()

    def on_error(conf: LogConfig, message: str) -> None:
        errors.append((conf.name, message))
        done.set()

    big = _block("big", EDIT)  # 24 bytes: cflib accepts it
    big.error_cb.add_callback(on_error)
    scf.cf.log.add_config(big)
    big.variables += _block("more", ["pm.vbat"]).variables  # now 28 bytes, one packet
    big.start()
    assert done.wait(3.0), "no E2BIG from the server"
    assert big.err_no == errno.E2BIG and errors[-1] == ("big", "Block too large")

    with pytest.raises(KeyError):
        scf.cf.log.add_config(_block("unknown", ["claeEdit.nope"]))

    done.clear()
    ghost = _block("ghost", ["pm.vbat"])
    ghost.error_cb.add_callback(on_error)
    scf.cf.log.add_config(ghost)
    scf.cf.log.toc.get_element_by_complete_name("pm.vbat").ident = 4000  # an id not served
    ghost.start()
    assert done.wait(3.0), "no ENOENT from the server"
    assert ghost.err_no == errno.ENOENT

    replies, _ = _settings_replies(scf)
    vbat = drones.tocs.logs.id_of("pm.vbat")
    op = bytes((7, vbat & 0xFF, vbat >> 8))
    _send_raw(scf, bytes((6, 200)) + op)
    _send_raw(scf, bytes((6, 200)) + op)
    _send_raw(scf, bytes((3, 201, 10)))
    assert wait_until(lambda: len(replies) >= 3, 3.0)
    assert replies[:3] == [bytes((6, 200, 0)), bytes((6, 200, errno.EEXIST)),
                           bytes((3, 201, errno.ENOENT))]
    used = len(drones[0].logs.blocks)
    for block_id in range(210, 210 + 16 - used):
        _send_raw(scf, bytes((6, block_id)) + op)
    _send_raw(scf, bytes((6, 250)) + op)
    assert wait_until(lambda: len(replies) >= 3 + 17 - used, 3.0)
    assert all(r[2] == 0 for r in replies[3:-1]) and replies[-1] == bytes((6, 250, errno.ENOMEM))
