"""The software Crazyflie under the firmware's supervisor and commander rules, on the
drone's own clock (a fake one here: every figure is drone time, none is wall time)."""

from __future__ import annotations

import pytest
from clae_hw.commands import (
    EmergencyStop,
    GenericSetpoint,
    GoTo,
    Land,
    NotifySetpointStop,
    Setpoint,
    Stop,
    Takeoff,
)
from clae_hw.sitl import HoverModel
from clae_hw.sitl.commander import PRIORITY_CRTP, PRIORITY_HIGHLEVEL
from clae_hw.sitl.supervisor import State, Supervisor


class Clock:
    """A drone clock the test moves by hand."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def hover_model() -> tuple[HoverModel, Clock]:
    clock = Clock()
    return HoverModel(clock=clock), clock


def run(model: HoverModel, clock: Clock, seconds: float) -> dict[str, float]:
    clock.t += seconds
    return model.state()


def takeoff(model: HoverModel, clock: Clock, height: float = 1.0) -> None:
    model.on_command(Takeoff(height=height, duration=1.0, yaw=0.0, use_current_yaw=True))
    assert run(model, clock, 1.5)["z"] == pytest.approx(height)
    assert model.supervisor.state == State.FLYING


def test_a_drone_arms_itself_and_flies_the_high_level_commander() -> None:
    """Boot: NotInitialized -> PreFlChecksNotPassed -> Passed -> (auto-arm) Arming ->
    ReadyToFly in four ticks; a take-off makes it Flying, fed by the planner."""
    model, clock = hover_model()
    assert model.supervisor.state == State.NOT_INITIALIZED
    run(model, clock, 0.04)
    assert model.supervisor.state == State.READY_TO_FLY and model.supervisor.armed
    takeoff(model, clock)
    assert model.commander.priority == PRIORITY_HIGHLEVEL
    assert model.commander.age_ms(model.clock_ms()) <= 10
    assert model.supervisor_info() & 0b11010 == 0b11010  # armed, can fly, flying
    assert model.supervisor_info() & 1 << 8  # the planner flies a trajectory


def test_a_high_level_stop_in_the_air_cuts_the_motors_and_the_drone_falls() -> None:
    """Stop: the planner commands the motors off (a null setpoint, kept fresh), so the
    drone falls to the floor; after 2 s without thrust the supervisor says Landed."""
    model, clock = hover_model()
    run(model, clock, 0.05)
    takeoff(model, clock)
    model.on_command(Stop())
    state = run(model, clock, 0.2)
    assert 0.0 < state["z"] < 1.0 and state["vz"] < -1.0 and not model.motors_on
    assert run(model, clock, 1.0)["z"] == 0.0
    run(model, clock, 1.5)
    assert model.supervisor.state == State.LANDED


def test_a_landing_ends_with_the_motors_off() -> None:
    """A finished high-level landing stops the planner: the motors stop."""
    model, clock = hover_model()
    run(model, clock, 0.05)
    takeoff(model, clock)
    model.on_command(Land(height=0.0, duration=1.0, yaw=0.0, use_current_yaw=True))
    assert run(model, clock, 1.2)["z"] == 0.0
    assert not model.motors_on and not model.flying


def test_low_level_setpoints_fly_and_take_the_commander_from_the_planner() -> None:
    """Hover, position and velocity setpoints move the drone and have CRTP priority (the
    planner stops); the planner's setpoints cannot take over until notify-stop."""
    model, clock = hover_model()
    run(model, clock, 0.05)
    for _ in range(100):  # cflib's send_hover_setpoint(0.5, 0, 0, 0.8) at 100 Hz for 1 s
        model.on_command(GenericSetpoint("hover", (0.5, 0.0, 0.0, 0.8)))
        state = run(model, clock, 0.01)
    assert state["z"] == pytest.approx(0.8) and state["x"] == pytest.approx(0.5, abs=0.02)
    assert model.commander.priority == PRIORITY_CRTP and not model.flying
    for _ in range(200):
        model.on_command(GenericSetpoint("position", (1.0, -1.0, 1.2, 90.0)))
        state = run(model, clock, 0.01)
    assert (state["x"], state["y"], state["z"], state["yaw"]) == pytest.approx(
        (1.0, -1.0, 1.2, 90.0), abs=1e-6)
    for _ in range(50):
        model.on_command(GenericSetpoint("velocity_world", (0.0, 0.4, 0.0, 0.0)))
        state = run(model, clock, 0.01)
    assert state["y"] == pytest.approx(-0.8, abs=0.02) and state["vy"] == pytest.approx(0.4)
    model.on_command(Takeoff(height=2.0, duration=0.5, yaw=0.0, use_current_yaw=True))
    run(model, clock, 0.3)
    assert model.commander.target.kind == "velocity"  # the planner was not let in
    model.on_command(NotifySetpointStop(0))
    model.on_command(Takeoff(height=2.0, duration=0.5, yaw=0.0, use_current_yaw=True))
    assert run(model, clock, 0.8)["z"] == pytest.approx(2.0)


def test_attitude_thrust_setpoints_climb_and_zero_thrust_stops() -> None:
    """Port 3 roll / pitch / yaw rate / thrust: above hover thrust it climbs, 0 stops."""
    model, clock = hover_model()
    run(model, clock, 0.05)
    for _ in range(50):
        model.on_command(Setpoint(roll=0.0, pitch=0.0, yawrate=0.0, thrust=45000))
        state = run(model, clock, 0.01)
    assert state["z"] > 0.1 and state["vz"] > 0.0 and model.motors_on
    for _ in range(100):
        model.on_command(Setpoint(roll=0.0, pitch=0.0, yawrate=0.0, thrust=0))
        state = run(model, clock, 0.01)
    assert state["z"] == 0.0 and not model.motors_on


def test_two_seconds_without_a_setpoint_in_flight_cut_the_motors_and_lock() -> None:
    """The commander watchdog: low-level setpoints that stop arriving level the drone out
    after 500 ms (height kept), then cut the motors after 2 s; it falls and stays locked."""
    model, clock = hover_model()
    run(model, clock, 0.05)
    for _ in range(150):
        model.on_command(GenericSetpoint("hover", (0.3, 0.0, 0.0, 1.0)))
        run(model, clock, 0.01)
    assert model.supervisor.state == State.FLYING
    state = run(model, clock, 0.7)
    assert model.supervisor.state == State.WARNING_LEVEL_OUT
    assert state["z"] == pytest.approx(1.0) and state["vx"] == 0.0
    run(model, clock, 1.4)  # 2.1 s since the last setpoint
    assert model.supervisor.state == State.LOCKED and not model.motors_on
    assert run(model, clock, 1.0)["z"] == 0.0
    model.on_command(Takeoff(height=1.0, duration=0.5, yaw=0.0, use_current_yaw=True))
    assert run(model, clock, 1.0)["z"] == 0.0  # locked until a reboot
    assert model.supervisor_info() & 1 << 6


@pytest.mark.parametrize("how", ["request", "param", "watchdog"])
def test_an_emergency_stop_locks_a_flying_drone(how: str) -> None:
    """The supervisor's emergency stop, param stabilizer.stop, or a fed emergency-stop
    watchdog left unfed for 1 s: motors off, locked."""
    model, clock = hover_model()
    run(model, clock, 0.05)
    takeoff(model, clock)
    if how == "request":
        model.on_command(EmergencyStop())
    elif how == "param":
        model.set_param("stabilizer.stop", 1)
    else:
        model.on_command(EmergencyStop(watchdog=True))
        run(model, clock, 0.9)
        assert model.supervisor.state == State.FLYING  # fed less than 1 s ago
    run(model, clock, 0.2)
    assert model.supervisor.state == State.LOCKED and not model.motors_on


def test_a_tumbled_drone_crashes_and_recovers_only_upright() -> None:
    """Tilted past 60 degrees (body-z force < 0.5 g) for over 1 s in flight: Crashed;
    crash recovery is refused while tumbled, accepted upright."""
    sup = Supervisor()
    t = 0
    for _ in range(4):
        sup.update(t, thrust_over_idle=False, acc_z=1.0, setpoint_age_ms=0)
        t += 10
    assert sup.state == State.READY_TO_FLY
    sup.update(t, thrust_over_idle=True, acc_z=1.0, setpoint_age_ms=0)
    assert sup.state == State.FLYING
    for _ in range(90):
        t += 10
        sup.update(t, thrust_over_idle=True, acc_z=0.3, setpoint_age_ms=0)
    assert sup.state == State.FLYING  # 0.9 s tilted is allowed
    for _ in range(20):
        t += 10
        sup.update(t, thrust_over_idle=True, acc_z=0.3, setpoint_age_ms=0)
    assert sup.state == State.CRASHED and not sup.motors_may_run
    assert not sup.request_crash_recovery()
    t += 10
    sup.update(t, thrust_over_idle=False, acc_z=1.0, setpoint_age_ms=0)
    assert sup.request_crash_recovery()
    for _ in range(5):
        t += 10
        sup.update(t, thrust_over_idle=False, acc_z=1.0, setpoint_age_ms=0)
    assert sup.state != State.CRASHED and sup.motors_may_run and sup.armed


def test_setpoints_are_refused_until_the_drone_can_fly() -> None:
    """Before the supervisor lets it fly (boot), CRTP setpoints are blocked."""
    model, _ = hover_model()
    model.on_command(GenericSetpoint("hover", (0.0, 0.0, 0.0, 1.0)))
    assert model.commander.target.kind == "null"


def test_go_to_on_the_planner_after_takeoff_holds_the_commander_fed() -> None:
    """A drone holding a go_to target keeps a fresh setpoint for as long as it hovers."""
    model, clock = hover_model()
    run(model, clock, 0.05)
    takeoff(model, clock)
    model.on_command(GoTo(x=0.5, y=0.0, z=1.0, yaw=0.0, duration=1.0, relative=False,
                          linear=True))
    for _ in range(30):
        run(model, clock, 0.5)
        assert model.commander.age_ms(model.clock_ms()) <= 10
    assert model.supervisor.state == State.FLYING and model.state()["x"] == pytest.approx(0.5)
