"""``clae hw sim`` through the plugin's entry point and hook."""

from __future__ import annotations

import threading
from importlib import metadata

import clae_hw
import typer
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from hw_helpers import free_ports, wait_until, watchdog
from typer.testing import CliRunner


def test_plugin_entry_point_and_hw_sim_command() -> None:
    """The ``clae`` entry point ``hw`` is this package; its hook adds ``clae hw``; ``clae
    hw sim --hover --drones 2`` serves two drones cflib connects to, then stops after
    --seconds."""
    points = {ep.name: ep.value for ep in metadata.entry_points(group="clae")}
    assert points.get("hw") == "clae_hw"
    app = typer.Typer()

    @app.callback()
    def _root() -> None:
        """root"""

    clae_hw.clae_register_commands(app=app)
    base = free_ports(2)
    result: dict[str, object] = {}

    def run() -> None:
        result["out"] = CliRunner().invoke(app, ["hw", "sim", "--hover", "--drones", "2",
                                                 "--base-port", str(base), "--seconds", "2.5"])

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    links = []
    try:
        for port in (base, base + 1):
            scf = SyncCrazyflie(f"udp://127.0.0.1:{port}", cf=Crazyflie())
            assert wait_until(lambda s=scf: _try_open(s), 5.0), f"no server on {port}"
            links.append(scf)
            assert scf.cf.param.get_value("clae.goalZ") is not None
    finally:
        for scf in links:
            watchdog(scf.close_link, 5.0)
    thread.join(10.0)
    out = result["out"]
    assert out.exit_code == 0, out.output
    assert f"udp://127.0.0.1:{base + 1}" in out.output and "stopped" in out.output


def _try_open(scf: SyncCrazyflie) -> bool:
    """Open the link (False while the command has not bound its port yet)."""
    try:
        watchdog(scf.open_link, 5.0)
        watchdog(scf.wait_for_params, 5.0)
        return True
    except Exception:
        return False


def test_fly_s_link_timeout_default_is_the_safety_policy_s() -> None:
    """``clae hw fly --link-timeout`` defaults to the safety policy's link limit, 0.5 s as
    hw_bridge/README.md documents, for both the data age and the stopped clock."""
    from clae_hw.bridge.safety import SafetyPolicy
    from clae_hw.cli import hw_app

    fly = typer.main.get_command(hw_app).commands["fly"]
    default = next(p.default for p in fly.params if p.name == "link_timeout")
    assert default == SafetyPolicy().max_age == SafetyPolicy().stale_after == 0.5
