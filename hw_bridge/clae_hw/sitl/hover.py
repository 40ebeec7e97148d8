"""``HoverModel``: the simplest world for a software Crazyflie (tests, ``clae hw sim``).

No physics: a kinematic drone stepped in 10 ms ticks of its own clock, flying what the
firmware's commander gives it under the firmware's supervisor (``Supervisor``) and
commander priorities (``Commander``):

* the high-level commander (takeoff, land, go_to: straight segments at constant speed,
  duration 0 jumps) feeds the commander every tick while it has the lowest priority; a
  stopped planner (after ``stop``, a finished landing, or at boot) feeds a null setpoint:
  the motors stop, and a drone in the air falls;
* low-level setpoints (port 3 attitude + thrust, port 7 position / velocity / hover /
  zdistance / manual / stop) take priority and stop the planner: position and height
  targets are approached at ``TRACK_SPEED``, velocities are flown as given, thrust gives a
  vertical acceleration ``g (thrust / HOVER_THRUST - 1)``; ``notify_setpoint_stop`` hands
  back to the high-level commander;
* the supervisor's rules hold: its commander watchdog levels the drone out after 500 ms
  without a setpoint and cuts the motors after 2 s; an emergency stop or ``stabilizer.stop``
  cuts them; a cut drone falls to the floor and stays locked.

Params live in a dict (the TOC's firmware defaults), the app's log variables in another
that a test or caller fills with ``set_log``; everything received is kept in ``commands``
and ``appchannel`` for inspection. The stock log variables (``stabilizer.*``,
``kalman.*``, ``supervisor.info``, ...) come from ``clae_hw.sitl.stock_values``.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Mapping

from clae_hw.commands import (
    Arm,
    Command,
    CrashRecovery,
    EmergencyStop,
    GenericSetpoint,
    GoTo,
    Land,
    NotifySetpointStop,
    Setpoint,
    Stop,
    Takeoff,
)
from clae_hw.sitl.commander import NULL, PRIORITY_CRTP, PRIORITY_HIGHLEVEL, Commander, Target
from clae_hw.sitl.stock_values import HOVER_THRUST, stock_log_value
from clae_hw.sitl.supervisor import Supervisor

TICK_S = 0.01
GRAVITY = 9.81
TRACK_SPEED = 1.0        # m/s toward a position or height target
FULL_THRUST = 65535
MAX_CATCH_UP_TICKS = 100_000   # a model not looked at for longer jumps ahead


def setpoint_target(command: Setpoint | GenericSetpoint) -> Target:
    """What a low-level setpoint asks for (``Target``)."""
    if isinstance(command, Setpoint):
        return Target("attitude", (command.roll, command.pitch, command.yawrate,
                                   command.thrust / FULL_THRUST))
    kind, v = command.kind, command.values
    if kind == "stop":
        return NULL
    if kind in ("position",):
        return Target("position", tuple(v[:4]))
    if kind == "full_state":  # positions in mm
        return Target("position", (v[0] / 1000.0, v[1] / 1000.0, v[2] / 1000.0, math.nan))
    if kind in ("velocity_world", "velocity_world_legacy"):
        return Target("velocity", tuple(v[:4]))
    if kind in ("hover", "hover_legacy"):
        return Target("hover", tuple(v[:4]))
    if kind in ("zdistance", "zdistance_legacy"):
        return Target("zdistance", tuple(v[:4]))
    if kind == "manual":  # roll, pitch, yaw rate, thrust percent
        return Target("attitude", (v[0], v[1], v[2], min(max(v[3] / 100.0, 0.0), 1.0)))
    return NULL


def _toward(value: float, target: float, step: float) -> float:
    return target if abs(target - value) <= step else value + math.copysign(step, target - value)


class HoverModel:
    """A ``DroneModel``: a kinematic drone under the firmware's commander and supervisor."""

    def __init__(self, params: Mapping[str, float] | None = None,
                 start: tuple[float, float, float] = (0.0, 0.0, 0.0), yaw_deg: float = 0.0,
                 vbat: float = 4.0, clock: Callable[[], float] = time.monotonic) -> None:
        self._lock = threading.RLock()
        self._clock = clock
        self._t0 = clock()
        self.params: dict[str, float] = dict(params or {})
        self.logs: dict[str, float] = {"pm.vbat": vbat}
        self.commands: list[Command] = []
        self.appchannel: list[bytes] = []
        self.supervisor = Supervisor()
        self.commander = Commander()
        self.planner_flying = False
        self.motors_on = False
        self.acc_z = 1.0             # body-z specific force (g), what the tumble check reads
        self.estimator_reset_s = -10.0
        self._pos = list(start)
        self._vel = [0.0, 0.0, 0.0]
        self._yaw = yaw_deg
        self._att = (0.0, 0.0)       # roll, pitch (deg) an attitude setpoint asks for
        self._tick = 0               # ticks stepped
        self._plan_is_landing = False  # the planner's segment is a landing
        now = self._now()
        # a high-level segment: from (t0, p0, yaw0) to (t1, p1, yaw1)
        self._seg = (now, tuple(start), yaw_deg, now, tuple(start), yaw_deg)

    def _now(self) -> float:
        return self._clock() - self._t0

    @property
    def flying(self) -> bool:
        """The high-level planner is flying a trajectory (took off, not stopped or landed)."""
        return self.planner_flying

    def supervisor_info(self) -> int:
        """The supervisor's state bitfield as the firmware reports it (port 9 and log
        ``supervisor.info``): the supervisor's bits 0-7, then the high-level commander's
        (8 flying a trajectory, 9 trajectory finished, 10 stopped)."""
        with self._lock:
            self.advance()
            finished = self.planner_flying and self._tick * TICK_S >= self._seg[3]
            return self.supervisor.info | int(self.planner_flying) << 8 | \
                int(finished) << 9 | int(not self.planner_flying) << 10

    # ------------------------------------------------------------------ DroneModel

    def clock_ms(self) -> int:
        """Milliseconds since the model was made."""
        return int(self._now() * 1000.0)

    def log_value(self, name: str) -> float:
        """The state estimate and the stock variables now, else ``logs[name]`` (0 if
        unset)."""
        with self._lock:
            self.advance()
            value = stock_log_value(self, name)
            if value is not None:
                return value
            return self.logs.get(name, 0.0)

    def get_param(self, name: str) -> float:
        """``params[name]`` (KeyError if the TOC has no such param)."""
        with self._lock:
            return self.params[name]

    def set_param(self, name: str, value: float) -> None:
        """Store ``params[name] = value``; ``stabilizer.stop`` is the supervisor's
        emergency stop, ``kalman.resetEstimation`` restarts the estimate's convergence."""
        with self._lock:
            self.advance()
            self.params[name] = value
            if name == "stabilizer.stop":
                self.supervisor.param_stop = bool(value)
            elif name == "kalman.resetEstimation" and value:
                self.estimator_reset_s = self._tick * TICK_S

    def on_command(self, command: Command) -> None:
        """Record it and hand it to the planner, the commander or the supervisor."""
        with self._lock:
            self.advance()
            self.commands.append(command)
            now_ms = self._tick_ms()
            if isinstance(command, Takeoff | Land | GoTo | Stop):
                self._plan(command)
            elif isinstance(command, Setpoint | GenericSetpoint):
                if self.supervisor.can_fly:  # the firmware blocks CRTP setpoints otherwise
                    if self.commander.set(setpoint_target(command), PRIORITY_CRTP, now_ms):
                        self.planner_flying = False  # a CRTP setpoint stops the planner
            elif isinstance(command, NotifySetpointStop):
                self.commander.relax()
            elif isinstance(command, Arm):
                self.supervisor.request_arming(command.arm)
            elif isinstance(command, EmergencyStop):
                if command.watchdog:
                    self.supervisor.feed_emergency_stop_watchdog(now_ms)
                else:
                    self.supervisor.request_emergency_stop()
            elif isinstance(command, CrashRecovery):
                self.supervisor.request_crash_recovery()

    def on_appchannel(self, data: bytes) -> None:
        """Record it."""
        with self._lock:
            self.appchannel.append(bytes(data))

    # ------------------------------------------------------------------ helpers

    def set_log(self, name: str, value: float) -> None:
        """Set a log variable the model does not compute (``claeEdit.p0``, ...)."""
        with self._lock:
            self.logs[name] = value

    def place(self, pos: tuple[float, float, float], yaw_deg: float) -> None:
        """Put the drone at ``pos`` / ``yaw_deg`` at rest (its planner holds there)."""
        with self._lock:
            self._pos, self._vel, self._yaw = list(pos), [0.0, 0.0, 0.0], yaw_deg
            now = self._tick * TICK_S
            self._seg = (now, tuple(pos), yaw_deg, now, tuple(pos), yaw_deg)

    def _tick_ms(self) -> int:
        return self._tick * int(TICK_S * 1000)

    def _plan(self, command: Takeoff | Land | GoTo | Stop) -> None:
        now = self._tick * TICK_S
        # the planner plans on from its own trajectory while it flies one, else from the state
        pos, yaw = self._position(now) if self.planner_flying else (tuple(self._pos), self._yaw)
        if isinstance(command, Stop):
            self.planner_flying = False
            return
        if isinstance(command, Takeoff | Land):
            target = (pos[0], pos[1], command.height)
            new_yaw = yaw if command.use_current_yaw else math.degrees(command.yaw)
        else:
            target = (command.x, command.y, command.z)
            new_yaw = math.degrees(command.yaw)
            if command.relative:
                target = tuple(p + d for p, d in zip(pos, target, strict=True))
                new_yaw += yaw
        self._start(now, pos, yaw, target, new_yaw, command.duration)
        self._plan_is_landing = isinstance(command, Land)
        self.planner_flying = True

    def _start(self, now: float, pos: tuple, yaw: float, target: tuple, new_yaw: float,
               duration: float) -> None:
        duration = max(float(duration), 0.0)
        self._seg = (now, tuple(pos), yaw, now + duration, tuple(target), new_yaw)

    def _position(self, t: float) -> tuple[tuple[float, ...], float]:
        t0, p0, y0, t1, p1, y1 = self._seg
        u = 1.0 if t1 <= t0 else min(max((t - t0) / (t1 - t0), 0.0), 1.0)
        return tuple(a + u * (b - a) for a, b in zip(p0, p1, strict=True)), y0 + u * (y1 - y0)

    # ------------------------------------------------------------------ ticks

    def advance(self) -> None:
        """Step every tick up to the clock's now."""
        with self._lock:
            due = int(self._now() / TICK_S + 1e-9)
            if due - self._tick > MAX_CATCH_UP_TICKS:
                self._tick = due - MAX_CATCH_UP_TICKS
            while self._tick < due:
                self._tick += 1
                self.step_tick(kinematic=True)

    def step_tick(self, *, kinematic: bool) -> None:
        """One tick: the planner feeds the commander, the supervisor updates, and (when
        ``kinematic``: nobody else flies the body) the drone moves."""
        now_ms = self._tick_ms()
        if self.supervisor.can_fly and self.commander.priority <= PRIORITY_HIGHLEVEL:
            self.commander.set(self._planner_target(), PRIORITY_HIGHLEVEL, now_ms)
        self.supervisor.update(now_ms, thrust_over_idle=self.motors_on, acc_z=self.acc_z,
                               setpoint_age_ms=self.commander.age_ms(now_ms))
        if kinematic:
            self._move(self._tick * TICK_S)

    def _planner_target(self) -> Target:
        if not self.planner_flying:
            return NULL
        if self._plan_is_landing and self._tick * TICK_S >= self._seg[3]:
            self.planner_flying = False  # a finished landing stops the planner
            return NULL
        return Target("trajectory")

    def _move(self, t: float) -> None:
        target = self.commander.target if self.supervisor.motors_may_run and \
            self.supervisor.can_fly else NULL
        before = list(self._pos)
        self.motors_on = target.kind != "null"
        self._att = (0.0, 0.0)
        if target.kind == "trajectory":
            pos, self._yaw = self._position(t)
            self._pos = list(pos)
        elif target.kind == "null" or (target.kind == "attitude" and target.values[3] <= 0):
            self.motors_on = False
            self._fall()
        elif self.supervisor.level_out:  # level, height kept
            self._vel = [0.0, 0.0, 0.0]
        else:
            self._track(target)
        if self._pos[2] <= 0.0:
            self._pos[2] = 0.0
        self._vel = [(a - b) / TICK_S for a, b in zip(self._pos, before, strict=True)]

    def _fall(self) -> None:
        vz = self._vel[2] - GRAVITY * TICK_S
        self._pos[2] += vz * TICK_S
        if self._pos[2] <= 0.0:
            self._pos = [self._pos[0], self._pos[1], 0.0]

    def _track(self, target: Target) -> None:
        v, step = target.values, TRACK_SPEED * TICK_S
        if target.kind == "position":
            d = [b - a for a, b in zip(self._pos, v[:3], strict=True)]
            dist = math.sqrt(sum(x * x for x in d))
            scale = 1.0 if dist <= step else step / dist
            self._pos = [a + scale * x for a, x in zip(self._pos, d, strict=True)]
            if math.isfinite(v[3]):
                self._yaw = v[3]
            return
        if target.kind == "velocity":
            self._pos = [a + dv * TICK_S for a, dv in zip(self._pos, v[:3], strict=True)]
            self._yaw += v[3] * TICK_S
            return
        if target.kind == "hover":
            c, s = math.cos(math.radians(self._yaw)), math.sin(math.radians(self._yaw))
            self._pos[0] += (c * v[0] - s * v[1]) * TICK_S
            self._pos[1] += (s * v[0] + c * v[1]) * TICK_S
            self._pos[2] = _toward(self._pos[2], v[3], step)
        elif target.kind == "zdistance":
            self._att = (v[0], v[1])
            self._pos[2] = _toward(self._pos[2], v[3], step)
        elif target.kind == "attitude":
            self._att = (v[0], v[1])
            accel = GRAVITY * (v[3] / HOVER_THRUST - 1.0)
            vz = self._vel[2] + accel * TICK_S
            if self._pos[2] <= 0.0 and vz < 0.0:
                vz = 0.0
            self._pos[2] += vz * TICK_S
        self._yaw += v[2] * TICK_S

    def state(self) -> dict[str, float]:
        """``x y z vx vy vz roll pitch yaw`` now (m, m/s, degrees)."""
        with self._lock:
            self.advance()
            return {"x": self._pos[0], "y": self._pos[1], "z": self._pos[2],
                    "vx": self._vel[0], "vy": self._vel[1], "vz": self._vel[2],
                    "roll": self._att[0], "pitch": self._att[1], "yaw": self._yaw}
