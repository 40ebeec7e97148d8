"""Commands from real cflib arrive decoded at the model; appchannel packets go both ways."""

from __future__ import annotations

import math
import threading

import pytest
from clae_hw.commands import (
    Arm,
    GenericSetpoint,
    GoTo,
    Land,
    NotifySetpointStop,
    SetGroupMask,
    Setpoint,
    Stop,
    Takeoff,
    decode,
)
from clae_hw.sitl import HoverModel
from hw_helpers import wait_until


def test_high_level_commander_reaches_the_model(swarm, connect) -> None:
    """takeoff / go_to / land / stop arrive decoded with their values, move the
    HoverModel's state estimate, and commands for another group are ignored."""
    drones = swarm(1)
    model = drones[0].model
    hlc = connect(drones.uris[0]).cf.high_level_commander
    hlc.takeoff(1.25, 0.0, yaw=0.5)
    assert wait_until(lambda: model.log_value("stateEstimate.z") == pytest.approx(1.25), 2.0)
    hlc.go_to(1.0, -2.0, 1.5, math.pi / 2, 0.3, relative=False, linear=True)
    assert wait_until(lambda: model.log_value("stateEstimate.x") > 0.2, 2.0)
    assert wait_until(lambda: model.log_value("stateEstimate.y") == pytest.approx(-2.0), 2.0)
    assert model.log_value("stateEstimate.yaw") == pytest.approx(90.0)  # degrees
    hlc.go_to(0.5, 0.0, 0.0, 0.0, 0.0, relative=True, group_mask=2)  # not our group
    hlc.land(0.0, 0.2)
    assert wait_until(lambda: model.log_value("stateEstimate.z") == 0.0, 2.0)
    hlc.stop()
    assert wait_until(lambda: len(model.commands) >= 4, 2.0)
    takeoff, go_to, land, stop = model.commands[:4]
    assert takeoff == Takeoff(height=1.25, duration=0.0, yaw=0.5, use_current_yaw=False)
    assert isinstance(go_to, GoTo) and not go_to.relative and go_to.linear
    assert (go_to.x, go_to.y, go_to.z, go_to.duration) == pytest.approx((1.0, -2.0, 1.5, 0.3))
    assert go_to.yaw == pytest.approx(math.pi / 2)
    assert isinstance(land, Land) and land.height == 0.0 and land.duration == pytest.approx(0.2)
    assert stop == Stop()
    assert drones[0].stats["hl_other_group"] == 1 and len(model.commands) == 4
    state = model.state()
    assert (state["x"], state["y"], state["vz"]) == pytest.approx((1.0, -2.0, 0.0), abs=1e-5)
    hlc.set_group_mask(2)
    hlc.go_to(0.5, 0.0, 0.0, 0.0, 0.0, relative=True, group_mask=2)
    assert wait_until(lambda: len(model.commands) == 6, 2.0)
    assert model.commands[4] == SetGroupMask(2) and model.commands[5].relative


def test_setpoints_and_arming_reach_the_model(swarm, connect) -> None:
    """send_setpoint (port 3, pitch sign restored), a position setpoint and notify-stop
    (port 7), and supervisor arming (port 9, answered) are decoded."""
    drones = swarm(1)
    model = drones[0].model
    cf = connect(drones.uris[0]).cf
    cf.commander.send_setpoint(1.5, -2.5, 10.0, 30000)
    cf.commander.send_position_setpoint(0.1, 0.2, 0.3, 45.0)
    cf.commander.send_notify_setpoint_stop(250)
    cf.supervisor.send_arming_request(True)
    assert wait_until(lambda: len(model.commands) >= 4, 2.0)
    assert model.commands[0] == Setpoint(roll=1.5, pitch=-2.5, yawrate=10.0, thrust=30000)
    position = model.commands[1]
    assert isinstance(position, GenericSetpoint) and position.kind == "position"
    assert position.values == pytest.approx((0.1, 0.2, 0.3, 45.0))
    assert model.commands[2] == NotifySetpointStop(250)
    assert model.commands[3] == Arm(True)
    assert wait_until(lambda: drones[0].armed, 1.0)
    # a Crazyflie 2.1 arms itself (auto-arming): armed and able to fly, no longer "can be
    # armed" (only the one tick of PreFlChecksPassed is; a few ticks of re-arming after the
    # landed timeout cannot fly, so the test asks again rather than once)
    assert cf.supervisor.is_armed and cf.supervisor.is_auto_armed
    assert wait_until(lambda: cf.supervisor.can_fly and not cf.supervisor.can_be_armed, 2.0)


def test_appchannel_both_ways(swarm, connect) -> None:
    """cflib's appchannel packets reach the model; the server's reach cflib's callback."""
    drones = swarm(1)
    cf = connect(drones.uris[0]).cf
    got: list[bytes] = []
    arrived = threading.Event()

    def on_app(data: bytes) -> None:
        got.append(bytes(data))
        arrived.set()

    cf.appchannel.packet_received.add_callback(on_app)
    cf.appchannel.send_packet(b"\x01hello")
    cf.appchannel.send_packet(bytes(range(30)))
    assert wait_until(lambda: len(drones[0].model.appchannel) == 2, 2.0)
    assert drones[0].model.appchannel == [b"\x01hello", bytes(range(30))]
    drones[0].send_appchannel(b"\x02world")
    assert arrived.wait(2.0) and got == [b"\x02world"]
    with pytest.raises(ValueError):
        drones[0].send_appchannel(bytes(31))


def test_decoders_refuse_short_packets() -> None:
    """Truncated packets decode to None (the server counts them), not to garbage."""
    assert decode(8, 0, bytes((7, 0, 0))) is None
    assert decode(8, 0, bytes((12,)) + bytes(10)) is None
    assert decode(3, 0, bytes(5)) is None
    assert decode(7, 1, bytes((0, 1))) is None
    assert decode(9, 1, bytes((1,))) is None


def test_hover_model_moves_linearly() -> None:
    """HoverModel: a go_to of duration T moves at constant speed and holds at the target;
    relative go_to adds to the position; yaw is logged in degrees."""
    now = [0.0]
    model = HoverModel(start=(1.0, 0.0, 0.0), clock=lambda: now[0])
    model.on_command(Takeoff(height=1.0, duration=0.0, yaw=0.0, use_current_yaw=True))
    model.on_command(GoTo(x=3.0, y=0.0, z=1.0, yaw=math.pi, duration=2.0, relative=False,
                          linear=True))
    now[0] = 0.5
    state = model.state()
    assert (state["x"], state["z"], state["vx"], state["yaw"]) == pytest.approx(
        (1.5, 1.0, 1.0, 45.0))
    now[0] = 3.0
    model.on_command(GoTo(x=0.0, y=1.0, z=0.0, yaw=0.0, duration=0.0, relative=True,
                          linear=False))
    now[0] = 3.01  # the next 10 ms tick flies it
    state = model.state()
    assert (state["x"], state["y"], state["vx"], state["yaw"]) == pytest.approx(
        (3.0, 1.0, 0.0, 180.0))
    assert model.clock_ms() == 3010 and model.flying
