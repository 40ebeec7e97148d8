"""``clae hw scan / deploy / fly / stop`` on the command line, against the software swarm,
with telemetry into a real zenoh session on loopback."""

from __future__ import annotations

import pytest
from bridge_helpers import VELOCITY, flew, kinds, soft_swarm
from clae_hw.cli import hw_app
from clae_hw.commands import Stop
from clae_hw.sitl import SoftSwarm
from hw_helpers import scan_ports_lock, udp_free, watchdog
from typer.testing import CliRunner

from clae_sdk.cli import main
from clae_sdk.telemetry import TelemetrySubscriber, listening_endpoints
from clae_sdk.telemetry.session import loopback_options

SCAN_PORTS = (19850, 19851)


def _invoke(args: list[str], timeout: float = 40.0):
    return watchdog(lambda: CliRunner().invoke(hw_app, args), timeout, what=" ".join(args[:2]))


def test_scan_lists_the_software_drones() -> None:
    """``clae hw scan --address 127.0.0.1`` prints the URIs cflib's scan finds (UDP
    19850-19859; skipped when those ports are taken, e.g. by a running ``clae hw sim``)."""
    with scan_ports_lock():
        if not all(udp_free(p) for p in SCAN_PORTS):
            pytest.skip("UDP ports 19850-19851 are in use")
        with SoftSwarm(2, SCAN_PORTS[0]) as drones:
            result = _invoke(["scan", "--address", "127.0.0.1"])
    assert result.exit_code == 0, result.output
    assert all(uri in result.output for uri in drones.uris)


def test_deploy_fly_stop_from_a_swarm_file(tmp_path, velocity_bundle) -> None:
    """A swarm file for 2 software drones: ``deploy`` confirms and arms, ``fly --telemetry``
    takes off, lands and streams ``clae/cli/cf<i>/state`` to a zenoh subscriber, ``stop``
    reaches both."""
    listener = loopback_options(listen=["tcp/127.0.0.1:0"]).open()
    endpoint = listening_endpoints(listener)[0]
    subscriber = TelemetrySubscriber(listener, "cli")
    try:
        with soft_swarm(2, velocity_bundle.weights_hash) as drones:
            swarm = tmp_path / "swarm.toml"
            swarm.write_text(
                f'behavior = "velocity"\nbundle = "{VELOCITY}"\n'
                "[obstacles]\nxy = [[1.0, 1.0]]\n"
                "[flight]\ntakeoff_seconds = 0.3\nland_seconds = 0.3\n"
                + "".join(f'[[drones]]\nuri = "{uri}"\ngoal = [{0.5 * i}, 1.0, 1.0]\n'
                          f"start = [{0.5 * i}, 0.0, 0.0]\n" for i, uri in enumerate(drones.uris)))
            cache = ["--cache", str(tmp_path / "cache")]
            result = _invoke(["deploy", "--swarm", str(swarm), *cache])
            assert result.exit_code == 0, (result.output, result.exception)
            assert "deployed 2 drone(s)" in result.output and result.output.count("armed") == 2
            result = _invoke(["fly", "--swarm", str(swarm), "--seconds", "0.5", *cache,
                              "--telemetry", "--run", "cli", "--connect", endpoint,
                              "--no-scouting"])
            assert result.exit_code == 0, (result.output, result.exception)
            assert "completed" in result.output and "2/2 reported down" in result.output
            assert all(flew(s.model) for s in drones)
            result = _invoke(["stop", "--swarm", str(swarm), *cache])
            assert result.exit_code == 0, result.output
            assert result.output.count("stop sent") == 2
            assert all(kinds(s.model, Stop) for s in drones)
        states = [m for m in subscriber.messages(timeout=0.5) if m.kind == "state"]
    finally:
        subscriber.close()
        listener.close()
    assert {m.robot for m in states} == {0, 1} and len(states) > 20


def test_errors_are_one_line(tmp_path, capsys) -> None:
    """Through ``clae``'s own entry point: a bad swarm file, URIs without --bundle, no
    drones at all: one ``error:`` line each, exit code 2."""
    bad = tmp_path / "swarm.toml"
    bad.write_text('behavior = "hover"\nbundle = "x"\n[[drones]]\nuri = "udp://h:1"\n'
                   "goal = [0, 0, 1]\n")
    cases = [(["hw", "deploy", "--swarm", str(bad)], "behavior: 'hover' is not one of"),
             (["hw", "fly", "udp://127.0.0.1:19999"], "--bundle DIR is needed with URIs"),
             (["hw", "stop"], "no drones: give URIs or --swarm FILE"),
             (["hw", "deploy", "udp://127.0.0.1:19999", "--bundle", str(VELOCITY)],
              "--goal: 0 given for 1 URI(s)")]
    for argv, message in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert any(line.startswith("error:") and message in line
                   for line in err.splitlines()), err
