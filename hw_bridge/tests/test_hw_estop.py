"""``clae hw stop``, the emergency stop: launched as ``clae`` itself against software
Crazyflies (no torch, no SDK module on that path; the drone's side measures launch to the
first stop packet), reachability (a drone up, a silent one, a port with nothing there),
the packets against cflib's own, the radio path against a fake Crazyradio; and ``clae hw
sim`` on a port in use."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from bridge_helpers import soft_swarm
from clae_hw import estop
from clae_hw.commands import Arm, EmergencyStop, GenericSetpoint, NotifySetpointStop, Stop, decode
from clae_hw.sitl import ClaeAppModel
from hw_helpers import free_ports, watchdog

#: top-level packages the stop must not import (torch and what the SDK's commands pull in)
HEAVY = {"torch", "numpy", "typer", "click", "rich", "cflib", "zenoh", "pydantic", "usb",
         "scipy", "pandas"}
#: the only SDK modules on that path (the package, its entry point, the plugin hookspec)
SDK_ALLOWED = {"clae_sdk", "clae_sdk.cli", "clae_sdk.hookspecs", "clae_sdk.errors"}


class TimedModel(ClaeAppModel):
    """A ``ClaeAppModel`` that notes (``time.monotonic()``, the machine-wide clock) when a
    command or a param write first reaches it once ``watch`` is set."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.watch = False
        self.first: float | None = None
        super().__init__(*args, **kwargs)

    def _stamp(self) -> None:
        if self.watch and self.first is None:
            self.first = time.monotonic()

    def on_command(self, command: Any) -> None:
        self._stamp()
        super().on_command(command)

    def set_param(self, name: str, value: float) -> None:
        self._stamp()
        super().set_param(name, value)


def _clae(*args: str, importtime: bool = False,
          timeout: float = 120.0) -> tuple[subprocess.CompletedProcess[str], float]:
    """Run ``clae ARGS`` (the console script, else ``python -m clae_sdk``) as a fresh
    process; the completed process and its launch time (``time.monotonic()``)."""
    script = Path(sys.executable).with_name("clae")
    entry = [str(script)] if script.exists() else ["-m", "clae_sdk"]
    command = [sys.executable, *(["-X", "importtime"] if importtime else []), *entry, *args]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPROFILEIMPORTTIME"}
    launched = time.monotonic()
    done = subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env)
    return done, launched


def _imported(stderr: str) -> set[str]:
    """Module names of ``-X importtime``'s report."""
    return {line.split("|")[-1].strip() for line in stderr.splitlines()
            if line.startswith("import time:") and "|" in line} - {"package"}


def test_stop_from_launch_imports_nothing_heavy_and_stops_the_drone() -> None:
    """``clae hw stop URI`` as a fresh process: neither torch nor any heavy package nor an
    SDK module beyond the entry point is imported (``-X importtime``), cflib neither (UDP
    goes out on a plain socket); the software Crazyflie gets the supervisor emergency stop,
    CLAE off, high-level stop, stop setpoint, notify-stop and disarm, repeated; the line
    says reached, exit 0. Launch to first stop packet is measured on the drone's side and
    printed (no bound: machines are loaded)."""
    with soft_swarm(1, None, model=TimedModel) as drones:
        server = drones[0]
        server.model.set_param("clae.enable", 1)
        server.model.watch = True
        done, launched = _clae("hw", "stop", server.uri, importtime=True)
        ended = time.monotonic()
        first = server.model.first
        stats = dict(server.stats)
        enable = server.model.get_param("clae.enable")
    assert done.returncode == 0, (done.stdout, done.stderr[-3000:])
    modules = _imported(done.stderr)
    assert "clae_hw.estop" in modules, "the fast path was not taken"
    heavy = sorted(m for m in modules if m.split(".")[0] in HEAVY)
    assert not heavy, heavy
    sdk = sorted(m for m in modules if m.split(".")[0] == "clae_sdk" and m not in SDK_ALLOWED)
    assert not sdk, sdk
    lines = done.stdout.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{server.uri}: stop sent, reached ("), lines
    assert enable == 0
    assert stats["EmergencyStop"] >= estop.ROUNDS and stats["Stop"] >= estop.ROUNDS
    assert stats["NotifySetpointStop"] >= estop.ROUNDS and stats["Arm"] >= 2 * estop.ROUNDS
    assert stats["GenericSetpoint"] >= estop.ROUNDS and stats["echo"] >= estop.ROUNDS
    assert first is not None
    print(f"\nclae hw stop (under -X importtime): launch to first stop packet at the drone "
          f"{1000 * (first - launched):.0f} ms; process ran {1000 * (ended - launched):.0f} ms")


def test_stop_exits_1_naming_every_drone_it_could_not_reach(tmp_path) -> None:
    """Three drones of a swarm file (only their URIs are read) through ``clae``: one up
    (reached, stopped), a silent one (bound, never answers) and a port with nothing there
    (ICMP port unreachable): one line each, exit 1, the error line naming exactly the two
    not reached."""
    dead = f"udp://127.0.0.1:{free_ports(1)}"
    with soft_swarm(2, None) as drones:
        drones[1].silence()
        swarm = tmp_path / "swarm.toml"
        swarm.write_text('bundle = "no such bundle"\n' + "".join(
            f'[[drones]]\nuri = "{uri}"\n' for uri in (*drones.uris, dead)))
        done, _ = _clae("hw", "stop", "--swarm", str(swarm))
        stopped = drones[0].stats["Stop"]
    assert done.returncode == 1, (done.stdout, done.stderr)
    lines = done.stdout.splitlines()
    assert len(lines) == 3, lines
    assert lines[0].startswith(f"{drones.uris[0]}: stop sent, reached (answered ")
    assert lines[1].startswith(f"{drones.uris[1]}: NOT reached: no answer within 1.2 s")
    assert lines[2].startswith(f"{dead}: NOT reached: nothing listens on that UDP port "
                               "(ICMP port unreachable)")
    assert done.stderr.strip().splitlines()[-1] == \
        f"error: 2 of 3 drone(s) NOT reached: {drones.uris[1]}, {dead}"
    assert stopped >= estop.ROUNDS


def test_typer_command_runs_the_same_stop_and_help_goes_through_typer(capsys,
                                                                      monkeypatch) -> None:
    """``clae hw stop`` through typer (``clae_sdk.cli.main``) reports as the fast path does
    (exit 1, the unreached port named); ``clae hw stop --help`` is not taken by the fast
    path and shows the typer command's options."""
    from clae_sdk.cli import _emergency_stop, main, run

    dead = f"udp://127.0.0.1:{free_ports(1)}"
    with soft_swarm(1, None) as drones:
        code = watchdog(lambda: main(["hw", "stop", drones.uris[0], dead]), 30.0, what="stop")
        stopped = drones[0].stats["EmergencyStop"]
    out, err = capsys.readouterr()
    assert code == 1 and stopped >= estop.ROUNDS
    assert f"{drones.uris[0]}: stop sent, reached" in out
    assert f"{dead}: NOT reached: nothing listens" in out
    assert f"error: 1 of 2 drone(s) NOT reached: {dead}" in err
    assert _emergency_stop(["hw", "stop", "--help"]) is None
    assert _emergency_stop(["hw", "fly", "udp://127.0.0.1:1"]) is None
    monkeypatch.setattr(sys, "argv", ["clae", "hw", "stop", "--help"])
    with pytest.raises(SystemExit) as exited:
        run()
    out = capsys.readouterr().out
    assert exited.value.code == 0
    assert "--swarm" in out and "--cache" in out and "Emergency stop" in out


def test_fast_path_usage_errors_are_one_line(tmp_path, capsys) -> None:
    """No drones, URIs and --swarm, an unknown option, a swarm file without drones: one
    ``error:`` line, exit 2, nothing sent."""
    empty = tmp_path / "swarm.toml"
    empty.write_text('behavior = "velocity"\n')
    cases = [([], "no drones: give URIs or --swarm FILE"),
             (["udp://127.0.0.1:1", "--swarm", str(empty)], "give either URIs or --swarm"),
             (["--bogus"], "unrecognized arguments: --bogus"),
             (["--swarm", str(empty)], "drones")]
    for argv, message in cases:
        assert estop.main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error:") and message in err[0], err


class _FakeCf:
    """What cflib's commanders need of a ``Crazyflie``: ``send_packet`` and a platform
    that reports CRTP protocol 12."""

    def __init__(self) -> None:
        self.sent: list[bytes] = []
        self.platform = self

    def get_protocol_version(self) -> int:
        return 12

    def add_port_callback(self, port: int, callback: Any) -> None:
        pass

    def send_packet(self, pk: Any) -> None:
        self.sent.append(bytes((pk.header,)) + bytes(pk.data))


def test_packets_are_cflibs_own() -> None:
    """Each packet of a round is byte for byte what cflib sends for the same request
    (supervisor emergency stop, high-level stop, stop setpoint, notify-stop, disarm), and
    the software Crazyflie's decoder reads the intended command from each."""
    from cflib.crazyflie.commander import Commander
    from cflib.crazyflie.high_level_commander import HighLevelCommander
    from cflib.crazyflie.supervisor import Supervisor

    cf = _FakeCf()
    Supervisor(cf).send_emergency_stop()
    HighLevelCommander(cf).stop()
    Commander(cf).send_stop_setpoint()
    Commander(cf).send_notify_setpoint_stop()
    Supervisor(cf).send_arming_request(False)
    ours = estop.stop_packets(("clae.enable", 0x08))
    assert [ours[0], *ours[3:7]] == cf.sent
    assert ours[2] == b"\x2f\x00clae\x00enable\x00\x08\x00"   # set by name, uint8 0
    decoded = [decode(p[0] >> 4, p[0] & 3, p[1:]) for p in ours]
    assert decoded == [EmergencyStop(), None, None, Stop(group_mask=0),
                       GenericSetpoint(kind="stop", values=()),
                       NotifySetpointStop(remain_valid_ms=0), Arm(arm=False), Arm(arm=False)]
    assert len(estop.stop_packets(None)) == len(ours) - 1


class FakeRadio:
    """A Crazyradio whose air holds the drones at ``acking`` (channel, address) pairs; a
    drone with ``safelink`` answers ``ff 05 01`` and runs the nRF's 1-bit counters."""

    opened: list[FakeRadio] = []
    acking: dict[tuple[int, tuple[int, ...]], bool] = {}

    def __init__(self, devid: int = 0, serial: str | None = None) -> None:
        if devid != 0:
            raise Exception("Cannot find a Crazyradio Dongle")
        self.channel = self.address = self.rate = None
        self.sent: list[tuple[int, tuple[int, ...], bytes]] = []
        self.closed = False
        self.expect_up = 0
        FakeRadio.opened.append(self)

    def set_channel(self, channel: int) -> None:
        self.channel = channel

    def set_data_rate(self, rate: int) -> None:
        self.rate = rate

    def set_address(self, address: tuple[int, ...]) -> None:
        self.address = tuple(address)

    def send_packet(self, data: Any) -> Any:
        data = bytes(data)
        ack = type("Ack", (), {"ack": False, "data": b"", "retry": 3})()
        safelink = FakeRadio.acking.get((self.channel, self.address))
        if safelink is None:
            return ack
        ack.ack = True
        if data == b"\xff\x05\x01":
            ack.data = data if safelink else b""
            self.expect_up = 0
            return ack
        if safelink:  # the nRF drops a packet whose up bit repeats the last one
            assert (data[0] >> 3) & 1 == self.expect_up, "safelink up bit out of step"
            self.expect_up ^= 1
        self.sent.append((self.channel, self.address, data))
        return ack

    def close(self) -> None:
        self.closed = True


def test_radio_path_counts_the_radio_ack(monkeypatch) -> None:
    """``radio://`` URIs go through cflib's bare Crazyradio driver (no cflib.crtp): a drone
    that acks (with safelink: counters in step) is reached and gets every packet of every
    round; one that never acks and one on a missing dongle are NOT reached, each named with
    the reason; the dongle is closed."""
    import cflib.drivers.crazyradio as crazyradio

    monkeypatch.setattr(crazyradio, "Crazyradio", FakeRadio)
    monkeypatch.setattr(FakeRadio, "opened", [])
    monkeypatch.setattr(FakeRadio, "acking", {(80, (0xE7, 0xE7, 0xE7, 0xE7, 0x01)): True,
                                              (90, (0xE7, 0xE7, 0xE7, 0xE7, 0x03)): False})
    uris = ["radio://0/80/2M/E7E7E7E701", "radio://0/80/2M/E7E7E7E702",
            "radio://0/90/250K/E7E7E7E703", "radio://1/80/2M/E7E7E7E701"]
    outcomes = watchdog(lambda: estop.stop(uris, ("clae.enable", 0x08), wait=0.1), 20.0,
                        what="radio stop")
    assert [o.reached for o in outcomes] == [True, False, True, False]
    assert "radio acked" in outcomes[0].detail and "no safelink" in outcomes[2].detail
    assert outcomes[1].detail.startswith("no radio ack in ")
    assert outcomes[3].detail.startswith("cannot open Crazyradio 1: Cannot find")
    radio, = FakeRadio.opened
    assert radio.closed
    packets = estop.stop_packets(("clae.enable", 0x08))
    got = [d for ch, addr, d in radio.sent if addr[-1] == 0x01]
    assert len(got) == len(packets) * estop.ROUNDS
    assert all((a[0] & 0xF3) == (b[0] & 0xF3) and a[1:] == b[1:]
               for a, b in zip(got, packets * estop.ROUNDS, strict=True))
    plain = [d for ch, addr, d in radio.sent if addr[-1] == 0x03]
    assert plain == packets * estop.ROUNDS    # no safelink: headers as cflib sets them


def test_sim_on_a_port_in_use_is_one_line_exit_2(capsys) -> None:
    """``clae hw sim`` whose second port is taken: one ``error:`` line naming the port and
    the ways out (another --base-port, or stop the process using it), exit 2, no
    traceback, nothing left bound."""
    from clae_sdk.cli import main

    base = free_ports(2)
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", base + 1))
    try:
        code = watchdog(lambda: main(["hw", "sim", "--hover", "--drones", "2",
                                      "--base-port", str(base), "--seconds", "0.1"]),
                        60.0, what="hw sim")
    finally:
        taken.close()
    out, err = capsys.readouterr()
    assert code == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"error: UDP port {base + 1} on 127.0.0.1 is in use")
    assert "--base-port" in lines[0] and "stop the process using it" in lines[0]
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", base))   # the first port was not kept
    probe.close()

