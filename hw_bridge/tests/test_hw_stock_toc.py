"""Plain cflib, as an operator uses it on a real Crazyflie 2.1, against the software
Crazyflie: the stock log and param groups with their real names and types, SyncLogger,
param set / get, Swarm.reset_estimators, low-level setpoints that fly, a high-level stop
that cuts the motors, and the docs' plain-cflib example run verbatim."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.swarm import CachedCfFactory, Swarm
from cflib.crazyflie.syncLogger import SyncLogger
from clae_hw.sitl import SoftSwarm
from clae_hw.sitl.supervisor import State
from hw_helpers import scan_ports_lock, udp_free, wait_until, watchdog

DOCS = Path(__file__).resolve().parents[2] / "docs" / "hardware.md"

#: (name, cflib's type name) as crazyflie-firmware 2a18fc29 declares them
STOCK_LOGS = [("stabilizer.roll", "float"), ("stabilizer.thrust", "float"),
              ("stateEstimate.qw", "float"), ("pm.state", "int8_t"),
              ("pm.batteryLevel", "uint8_t"), ("kalman.varPX", "float"), ("gyro.x", "float"),
              ("acc.z", "float"), ("motor.m1", "uint16_t"), ("radio.rssi", "uint8_t"),
              ("supervisor.info", "uint16_t"), ("sys.canfly", "uint8_t")]
STOCK_PARAMS = [("kalman.resetEstimation", "uint8_t"), ("stabilizer.estimator", "uint8_t"),
                ("stabilizer.stop", "uint8_t"), ("supervisor.tmblChckEn", "uint8_t"),
                ("motorPowerSet.m1", "uint16_t"), ("deck.bcFlow2", "uint8_t"),
                ("firmware.revision0", "uint32_t"), ("cpu.flash", "uint16_t"),
                ("system.selftestPassed", "int8_t")]


def _log_one(scf, names: list[str], period_ms: int = 20) -> dict[str, float]:
    config = LogConfig(name="probe", period_in_ms=period_ms)
    for name in names:
        config.add_variable(name)
    with SyncLogger(scf, config) as logger:
        for _, data, _ in logger:
            return data
    raise AssertionError("no log data")


def _z(scf) -> float:
    return _log_one(scf, ["stateEstimate.z"])["stateEstimate.z"]


def test_the_stock_tocs_have_the_real_names_and_types(swarm, connect) -> None:
    """cflib's downloaded TOCs list the stock groups with the firmware's types."""
    drones = swarm(1)
    cf = connect(drones.uris[0]).cf
    for name, ctype in STOCK_LOGS:
        group, var = name.split(".")
        assert cf.log.toc.get_element(group, var).ctype == ctype, name
    for name, ctype in STOCK_PARAMS:
        group, var = name.split(".")
        assert cf.param.toc.get_element(group, var).ctype == ctype, name
    assert cf.param.toc.get_element("firmware", "revision0").access == 1  # read-only


def test_sync_logger_param_set_get_and_the_supervisor_bits(swarm, connect) -> None:
    """SyncLogger on stabilizer.roll and friends gives the drone's values; a param set
    reads back; stabilizer.stop is the supervisor's emergency stop (locked, bit 6)."""
    drones = swarm(1)
    scf = connect(drones.uris[0])
    cf = scf.cf
    data = _log_one(scf, ["stabilizer.roll", "stabilizer.pitch", "stateEstimate.qw",
                          "acc.z", "pm.batteryLevel", "sys.canfly"])
    assert data["stabilizer.roll"] == 0.0 and data["stabilizer.pitch"] == 0.0
    assert data["stateEstimate.qw"] == pytest.approx(1.0) and data["acc.z"] == pytest.approx(1.0)
    assert data["pm.batteryLevel"] == 83 and data["sys.canfly"] == 1  # 4.0 V; armed itself
    cf.param.set_value("stabilizer.estimator", 3)
    assert wait_until(lambda: cf.param.get_value("stabilizer.estimator") == "3", 2.0)
    assert drones[0].model.params["stabilizer.estimator"] == 3
    cf.param.set_value("stabilizer.stop", 1)
    assert wait_until(lambda: drones[0].model.supervisor_info() & 1 << 6, 2.0)  # locked
    assert drones[0].model.supervisor.state == State.LOCKED
    info = int(_log_one(scf, ["supervisor.info"])["supervisor.info"])
    assert info & 1 << 6 and not info & 1 << 3  # locked, cannot fly


def test_swarm_reset_estimators_returns(swarm) -> None:
    """cflib's Swarm.reset_estimators(): resetEstimation 1 then 0, then it waits for the
    kalman.varP* logs to settle, which the software drones' estimate does."""
    drones = swarm(2)
    with Swarm(drones.uris, factory=CachedCfFactory()) as cf_swarm:
        watchdog(cf_swarm.reset_estimators, 30.0, what="reset_estimators")
    for model in drones.models:
        assert model.estimator_reset_s > 0
        assert model.params["kalman.resetEstimation"] == 0


def test_low_level_setpoints_fly_and_a_high_level_stop_cuts_the_motors(swarm, connect) -> None:
    """send_hover_setpoint climbs to its height, send_position_setpoint flies there; after
    notify-setpoint-stop the high-level commander takes over again; its stop() in the air
    cuts the motors and the drone drops to the floor (a real one does)."""
    drones = swarm(1)
    scf = connect(drones.uris[0])
    cf = scf.cf
    model = drones[0].model
    for _ in range(150):
        cf.commander.send_hover_setpoint(0.0, 0.0, 0.0, 0.6)
        time.sleep(0.01)
    assert _z(scf) == pytest.approx(0.6, abs=0.02)
    for _ in range(150):
        cf.commander.send_position_setpoint(0.4, 0.0, 0.8, 0.0)
        time.sleep(0.01)
    state = model.state()
    assert (state["x"], state["z"]) == pytest.approx((0.4, 0.8), abs=0.02)
    cf.commander.send_notify_setpoint_stop()
    cf.high_level_commander.go_to(0.0, 0.0, 1.0, 0.0, 0.3)
    assert wait_until(lambda: model.state()["z"] == pytest.approx(1.0, abs=1e-3), 5.0)
    assert model.supervisor.state == State.FLYING
    cf.high_level_commander.stop()
    assert wait_until(lambda: model.state()["z"] == 0.0, 5.0)
    assert not model.motors_on


def _docs_example() -> str:
    text = DOCS.read_text()
    match = re.search(r"<!-- plain-cflib-example -->\s*```python\n(.*?)```", text, re.S)
    assert match, "docs/hardware.md lost its plain-cflib example"
    return match.group(1)


def test_the_docs_plain_cflib_example_runs_verbatim(tmp_path) -> None:
    """The plain-cflib example of docs/hardware.md, run as it is written against software
    drones on clae hw sim's ports (19850, 19851)."""
    with scan_ports_lock():
        if not all(udp_free(p) for p in (19850, 19851)):
            pytest.skip("UDP ports 19850-19851 are in use (a running clae hw sim?)")
        with SoftSwarm(2, 19850) as drones:
            script = tmp_path / "example.py"
            script.write_text(_docs_example())
            done = subprocess.run([sys.executable, str(script)], capture_output=True,
                                  text=True, timeout=180, cwd=tmp_path)
            heights = [m.state()["z"] for m in drones.models]
    assert done.returncode == 0, done.stdout + done.stderr
    assert "landed" in done.stdout, done.stdout
    assert heights == [0.0, 0.0]
    assert all(any(type(c).__name__ == "Takeoff" for c in m.commands) for m in drones.models)
