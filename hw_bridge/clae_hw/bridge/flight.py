"""``clae hw fly``: take off with the high-level commander, hand the motors to CLAE
(``clae.enable = 1``), fly for a while under the safety policy, land.

Phases (every drone in parallel; the safety checks and the telemetry run throughout):

1. **preflight**: log blocks running, a fresh and finite state estimate from every drone,
   each within ``start_tolerance`` (xy) of its swarm-file ``start`` (if given), armed. Any
   failure: nothing takes off. From here to the end the heartbeat runs (``Heartbeat``: the
   firmware lands a drone on its own when it stops).
2. **take-off**: high-level ``takeoff(height, takeoff_seconds)``, resent to a drone whose
   estimate has not started to climb (every 1/8 of the take-off time, ``TAKEOFF_SENDS``
   sends at most: a link that loses 20 % of its packets loses all 8 once in 400,000
   take-offs); a drone still below half the height
   ``CLIMB_GRACE`` (1 s) after the end is excluded (and landed) instead of being handed to
   CLAE. Drones with an airborne ``start`` (z > 0) then fly there (``go_to`` in
   ``position_seconds``, heading kept).
3. **run**: ``clae.enable = 1`` (written to every drone in parallel, each confirmed) and
   ``seconds`` of flight.
4. **landing**: every drone still flying gets the land sequence and the bridge waits
   until all are down (or ``land_seconds`` + 2 s), then stops their motors
   (high-level ``stop``) and disarms.

The **land sequence** of one drone (``Lander``): high-level ``land`` (planned by the firmware
from where the drone is), ``clae.enable = 0`` (confirmed when the link answers, else sent
blind) so that the PID controller flies that landing, then ``land`` again. Repeated every
``land_repeat`` s while the link is down or the drone does not descend, until it reports
itself below 10 cm. Ctrl-C lands everything; a second Ctrl-C is the emergency stop.

**Time.** Every wait of the phases (preflight, take-off and its grace, to the starts, the
steered ``seconds``, the landing) is in the drones' own time: their log packets'
timestamps (``SwarmClock``), with only a generous wall-clock backstop (``DroneDeadline``)
for drones that send nothing at all; the safety checks' ages are in drone time too
(``safety``). A real Crazyflie's clock runs at wall speed, so on hardware nothing changes;
a software swarm on a loaded machine runs slower, and the flight stretches with it instead
of failing. ``ClockMonitor`` warns, once per episode, when the drones' clocks run below
``LAG_RATIO`` of wall time over ``LAG_WINDOW`` s (or the software swarm's ``sitl.lagMs``
grows that fast); each episode is in the report (``FlightReport.clock_lags``).
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from clae_hw.bridge import commands
from clae_hw.bridge.errors import BridgeError
from clae_hw.bridge.heartbeat import Heartbeat
from clae_hw.bridge.link import Drone, SwarmLink
from clae_hw.bridge.logs import SITL_LAG
from clae_hw.bridge.names import AppNames
from clae_hw.bridge.safety import ESTIMATE, LINK, SafetyPolicy, assess, fresh
from clae_hw.bridge.state import SwarmClock
from clae_hw.bridge.swarmfile import FlightSettings, SwarmSpec
from clae_hw.bridge.watchdog import DroneDeadline

TICK = 0.01
LANDED_Z = 0.1       # m: a drone this low (fresh estimate) is down
CLIMBED = 0.5        # fraction of the take-off height that counts as airborne
TAKEOFF_SENDS = 8    # take-off commands at most per drone, one each 1/8 of the take-off time
CLIMB_GRACE = 1.0    # s past the take-off time a drone still below CLIMBED may take to get there
DESCENT = 0.02       # m: a landing drone that dropped less than this per check gets it again
LAG_RATIO = 0.8      # drone clocks below this fraction of wall time: the bridge warns
LAG_OK = 0.9         # at or above it again: that episode of lag is over
LAG_WINDOW = 3.0     # s of wall time the clocks' rate is measured over
PREFLIGHT_BACKSTOP = 0.25  # the preflight's wait ends in wall time at this drone-clock rate
SETTLE_SECONDS = 2.5  # drone s after the motors stop until the supervisor says "landed"
SETTLE_POLL = 0.05    # s between looks at the drones' clock while settling


@dataclass
class FlightEvent:
    """Something the bridge did or saw: seconds since the flight started, the drone."""

    t: float
    drone: int | None
    kind: str
    message: str


@dataclass
class ClockLag:
    """One episode of the drones' clocks behind wall time: when it was noticed (wall s
    since the flight started), the rate then and the lowest seen (drone s per wall s), the
    software swarm's ``sitl.lagMs`` then and at its end, and when it ended (None: lasted)."""

    t: float
    ratio: float
    min_ratio: float
    lag_ms: float | None = None
    end_lag_ms: float | None = None
    ended: float | None = None


@dataclass
class FlightReport:
    """How a flight went."""

    outcome: str = "completed"          # completed | interrupted | landed early | emergency stop
    events: list[FlightEvent] = field(default_factory=list)
    excluded: dict[int, str] = field(default_factory=dict)   # drone -> why
    landed: dict[int, bool] = field(default_factory=dict)    # drone -> reported down
    land_attempts: dict[int, int] = field(default_factory=dict)
    seconds_flown: float = 0.0
    telemetry_steps: int = 0
    packets: dict[int, dict[str, int]] = field(default_factory=dict)
    max_age: dict[int, float] = field(default_factory=dict)   # drone s, at the end
    clock_lags: list[ClockLag] = field(default_factory=list)
    clock_ratio: float | None = None    # drone s per wall s from the take-off to the end

    def first(self, kind: str, drone: int | None = None) -> FlightEvent | None:
        """The first event of ``kind`` (for ``drone``)."""
        for event in self.events:
            if event.kind == kind and (drone is None or event.drone == drone):
                return event
        return None


class Lander(threading.Thread):
    """The land sequence of one drone, repeated until it is down or the flight gives up."""

    def __init__(self, flight: Flight, drone: Drone, reason: str) -> None:
        super().__init__(daemon=True, name=f"clae-hw:land:{drone.uri}")
        self.flight = flight
        self.drone = drone
        self.reason = reason
        self.attempts = 0
        self.enable_off = False
        self.landed_at: float | None = None
        self.halt = threading.Event()

    def _height(self) -> tuple[float | None, bool]:
        view = self.drone.state.view()
        z = view.values.get("stateEstimate.z")
        return (z if z is not None and math.isfinite(z) else None), \
            fresh(view, self.flight.policy)

    def _wait(self, seconds: float) -> bool:
        """``seconds`` of this drone's time (wall time while its link is down, 4 x in any
        case); True if the flight halted the landing meanwhile."""
        deadline = DroneDeadline(SwarmClock([self.drone.state]), seconds, backstop_rate=0.25,
                                 backstop_slack=0.0)
        while not deadline.passed():
            if self.halt.wait(TICK):
                return True
            if deadline.wall_elapsed() >= seconds and not self._height()[1]:
                break
        return self.halt.is_set()

    def _send_land(self, z: float | None) -> None:
        settings = self.flight.settings
        duration = settings.land_seconds
        if z is not None and settings.height > 0:  # same speed from wherever it is
            duration = max(settings.land_seconds * min(z / settings.height, 1.0), 0.3)
        for _ in range(2):  # unanswered packets: twice
            commands.land(self.drone.cf, duration)

    def _attempt(self) -> None:
        z, is_fresh = self._height()
        self.attempts += 1
        self._send_land(z)
        params = self.drone.params
        enable = self.flight.names.param("enable")
        if params is not None and not self.enable_off:
            if is_fresh:
                try:
                    params.write(enable, 0)
                    self.enable_off = True
                except Exception as exc:  # keep landing; the next attempt tries again
                    self.flight.event(self.drone.index, "warning",
                                      f"{self.drone.label}: {enable} = 0 not confirmed ({exc})")
            else:
                params.send_write(enable, 0)
        self._send_land(z)
        what = "land commanded" if self.attempts == 1 else "land resent"
        if is_fresh or self.attempts % 8 == 1:  # blind repeats: one line every 8th
            link = "" if is_fresh else " (link down: sent blind)"
            self.flight.event(self.drone.index, what, f"{self.drone.label}: {what} (attempt "
                                                      f"{self.attempts}){link}: {self.reason}")

    def run(self) -> None:
        repeat = self.flight.policy.land_repeat
        last_z: float | None = None
        try:
            self._attempt()
            while not self._wait(repeat):
                z, is_fresh = self._height()
                if is_fresh and z is not None and z < LANDED_Z and self.enable_off:
                    self.landed_at = time.monotonic()
                    self.flight.event(self.drone.index, "landed", f"{self.drone.label}: down "
                                                                  f"(z = {z:.2f} m)")
                    return
                stuck = last_z is not None and z is not None and last_z - z < DESCENT
                if not is_fresh or not self.enable_off or stuck:
                    self._attempt()
                last_z = z
        except Exception as exc:  # a closed link: nothing more to send
            self.flight.event(self.drone.index, "warning", f"{self.drone.label}: landing "
                                                           f"stopped ({exc})")


class Flight:
    """One flight of an open, deployed swarm (``SwarmLink``) with log blocks running."""

    def __init__(self, link: SwarmLink, spec: SwarmSpec, names: AppNames, *,
                 policy: SafetyPolicy = SafetyPolicy(), settings: FlightSettings | None = None,
                 telemetry: Any = None, log: Callable[[str], None] = print) -> None:
        self.link = link
        self.spec = spec
        self.names = names
        self.policy = policy
        self.settings = settings or spec.flight
        self.telemetry = telemetry
        self.log = log
        self.report = FlightReport()
        self.active: list[Drone] = list(link.drones)
        self.landers: dict[int, Lander] = {}
        self.abort = threading.Event()
        self.emergency = threading.Event()
        self._t0 = time.monotonic()
        self._lock = threading.Lock()
        self._land_all_reason: str | None = None
        self.heartbeat = Heartbeat(link.drones)
        self.clock = SwarmClock([d.state for d in link.drones])
        self.monitor = ClockMonitor(self)

    # ------------------------------------------------------------------ events
    def event(self, drone: int | None, kind: str, message: str) -> None:
        """Record (and print) an event."""
        event = FlightEvent(time.monotonic() - self._t0, drone, kind, message)
        with self._lock:
            self.report.events.append(event)
            self.log(f"[{event.t:7.2f} s] {message}")

    def interrupt(self) -> None:
        """What Ctrl-C does: the first lands everything, the second stops every motor."""
        if self.abort.is_set():
            self.emergency.set()
        self.abort.set()

    # ------------------------------------------------------------------ run
    def run(self, seconds: float) -> FlightReport:
        """Fly; the report (``BridgeError`` before take-off if a preflight check fails)."""
        previous = None
        if threading.current_thread() is threading.main_thread():
            previous = signal.signal(signal.SIGINT, lambda *_: self.interrupt())
        try:
            self._preflight()
            if self.abort.is_set():  # Ctrl-C before take-off: nothing flies
                self.report.outcome = "interrupted"
                self.event(None, "interrupted", "Ctrl-C before take-off: nothing took off")
                return self.report
            self._t0 = time.monotonic()
            self._flight_start = (self._t0, self.clock.now())
            self.heartbeat.start()
            if self.telemetry is not None:
                self.telemetry.start()
            airborne = self._takeoff() and self._to_starts()
            if airborne and not self.abort.is_set():
                self._fly(seconds)
            self._land_everything()
        except KeyboardInterrupt:  # no handler installed (not the main thread): same as ours
            self.interrupt()
            self._land_everything()
        finally:
            self.heartbeat.stop()
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
        if self.abort.is_set() and self.report.outcome not in ("interrupted", "emergency stop"):
            self.report.outcome = "interrupted"
        self._summarize()
        return self.report

    # ------------------------------------------------------------------ phases
    def _preflight(self, timeout: float = 3.0) -> None:
        deadline = DroneDeadline(self.clock, timeout, backstop_rate=PREFLIGHT_BACKSTOP)
        while not deadline.passed() and not self.abort.is_set():
            views = {d: d.state.view() for d in self.link.drones}
            if all(fresh(v, self.policy) and v.finite() and
                   v.packets.get("control", 0) > 0 for v in views.values()):
                break
            self.monitor.check()
            time.sleep(0.02)
        problems = []
        for drone in self.link.drones:
            view = drone.state.view()
            verdict = assess(view, self.policy, drone.lost_reason)
            if not view.seq:
                problems.append(f"{drone.label}: no state estimate received")
            elif verdict is not None:
                problems.append(f"{drone.label}: {verdict[1]}")
            start = self.spec.drones[drone.index].start
            if start is not None and view.finite():
                pos = view.vector(("stateEstimate.x", "stateEstimate.y", "stateEstimate.z"))
                off = math.dist(pos[:2], start[:2])
                if off > self.settings.start_tolerance:
                    problems.append(
                        f"{drone.label}: at ({pos[0]:.2f}, {pos[1]:.2f}, {pos[2]:.2f}), "
                        f"{off:.2f} m (xy) from its start {list(start)} (limit "
                        f"{self.settings.start_tolerance:g} m; swapped URIs?)")
        if problems:
            raise BridgeError("preflight failed, nothing took off: " + "; ".join(problems))

        def ensure_armed(drone: Drone) -> bool:
            return commands.arm(drone.cf, drone.label)

        self.link.require(self.link.each(ensure_armed, 5.0, "arm"), "arming")

    def _takeoff(self) -> bool:
        height, duration = self.settings.height, self.settings.takeoff_seconds
        for drone in self.active:
            commands.takeoff(drone.cf, height, duration)
        self.event(None, "takeoff", f"take-off to {height:g} m in {duration:g} s "
                                    f"({len(self.active)} drones)")
        start_z = {d.index: _z(d) for d in self.active}
        deadline = DroneDeadline(self.clock, duration)  # the drones' time from here on
        gap = duration / TAKEOFF_SENDS
        sent = {d.index: (1, 0.0) for d in self.active}  # sends so far, the last one's time
        while not deadline.passed() and not self.abort.is_set():
            self._tick()
            now = deadline.elapsed()
            for drone in list(self.active):  # resend to a drone that has not started to climb
                count, last = sent[drone.index]
                if count < TAKEOFF_SENDS and now - last >= gap \
                        and _z(drone) - start_z[drone.index] < 0.05 * height:
                    commands.takeoff(drone.cf, height, max(deadline.remaining(), 0.2))
                    sent[drone.index] = (count + 1, now)
            time.sleep(TICK)

        def low() -> list[Drone]:
            return [d for d in self.active if not _z(d) >= CLIMBED * height]

        # a late packet, a lagging estimate: wait a little for a drone still low
        self._tick_for(CLIMB_GRACE, until=lambda: not low())
        for drone in low() if not self.abort.is_set() else []:
            self._exclude(drone, ESTIMATE, f"did not take off (z = {_z(drone):.2f} m after "
                                           f"{duration + CLIMB_GRACE:g} s)")
        return bool(self.active)

    def _to_starts(self) -> bool:
        """Fly each drone with an airborne start there (heading kept); True if any flies."""
        duration = self.settings.position_seconds
        moving = [d for d in self.active if (start := self.spec.drones[d.index].start)
                  is not None and start[2] > 0]
        if not moving or self.abort.is_set():
            return bool(self.active)
        for drone in moving:
            x, y, z = self.spec.drones[drone.index].start  # type: ignore[misc]
            yaw = math.radians(drone.state.view().values.get("stateEstimate.yaw", 0.0))
            for _ in range(2):  # unanswered packets: twice
                drone.cf.high_level_commander.go_to(x, y, z, yaw, duration)
        self.event(None, "position", f"to the starts in {duration:g} s ({len(moving)} drones)")
        self._tick_for(duration + 0.3)
        return bool(self.active)

    def _fly(self, seconds: float) -> None:
        enable = self.names.param("enable")
        pending: dict[int, threading.Thread] = {}
        failures: dict[int, str] = {}

        def switch_on(drone: Drone) -> None:
            try:
                assert drone.params is not None
                if drone.index in self.landers:  # landing already: never switch CLAE on
                    return
                drone.params.write(enable, 1)
                if drone.index in self.landers:  # it began landing meanwhile: undo
                    drone.params.write(enable, 0)
            except Exception as exc:  # the main loop excludes it
                failures[drone.index] = str(exc)

        for drone in self.active:
            thread = threading.Thread(target=switch_on, args=(drone,), daemon=True)
            thread.start()
            pending[drone.index] = thread
        self.event(None, "steering", f"{enable} = 1: CLAE flies ({seconds:g} s)")
        deadline = DroneDeadline(self.clock, seconds)  # seconds of the drones' time
        while not deadline.passed() and not self.abort.is_set() and self.active and \
                self._land_all_reason is None:
            for index, thread in list(pending.items()):
                if not thread.is_alive():
                    del pending[index]
                    if index in failures:
                        drone = self.link.drones[index]
                        if drone in self.active:
                            self._exclude(drone, ESTIMATE, f"{enable} = 1 not confirmed "
                                                           f"({failures[index]})")
            self._tick()
            time.sleep(TICK)
        self.report.seconds_flown = min(deadline.elapsed(), seconds)
        if deadline.backstopped() and deadline.elapsed() < seconds:
            self.event(None, "warning", f"the drones' clocks advanced {deadline.elapsed():.2f} "
                                        f"s in {deadline.wall_elapsed():.1f} s of wall time: "
                                        "the steered run ended by the wall-clock backstop")
        if self.abort.is_set():
            self.report.outcome = "interrupted"
            self.event(None, "interrupted", "Ctrl-C: landing every drone")
        elif self._land_all_reason is not None or not self.active:
            self.report.outcome = "landed early"

    def _tick_for(self, seconds: float, until: Callable[[], bool] = lambda: False) -> None:
        """Run the safety checks and the telemetry every tick for ``seconds``, or until
        ``until()`` or an abort."""
        deadline = DroneDeadline(self.clock, seconds)
        while not until() and not deadline.passed() and not self.abort.is_set():
            self._tick()
            time.sleep(TICK)

    def _tick(self) -> None:
        for drone in list(self.active):
            verdict = assess(drone.state.view(), self.policy, drone.lost_reason)
            if verdict is not None:
                self._exclude(drone, *verdict)
        if self.telemetry is not None:
            self.telemetry.publish()
        self.monitor.check()

    def _exclude(self, drone: Drone, kind: str, why: str) -> None:
        if drone not in self.active:
            return
        self.active.remove(drone)
        self.report.excluded[drone.index] = why
        self.event(drone.index, "excluded", f"{drone.label}: excluded: {why}")
        self._land(drone, why)
        if kind == LINK and self.policy.on_link_loss == "land" and self.active:
            self._land_all_reason = f"{drone.label} lost its link (--on-link-loss land)"
            self.event(None, "land all", f"landing the others: {self._land_all_reason}")
            for other in list(self.active):
                self.active.remove(other)
                self._land(other, self._land_all_reason)

    def _land(self, drone: Drone, reason: str) -> None:
        if drone.index not in self.landers:
            lander = Lander(self, drone, reason)
            self.landers[drone.index] = lander
            lander.start()

    def _land_everything(self) -> None:
        for drone in list(self.active):
            self.active.remove(drone)
            self._land(drone, "end of the run" if not self.abort.is_set() else "Ctrl-C")
        deadline = DroneDeadline(self.clock, self.settings.land_seconds + 2.0)
        while not deadline.passed():
            if self.emergency.is_set():
                self._emergency_stop()
                return
            if all(not lander.is_alive() for lander in self.landers.values()):
                break
            if self.telemetry is not None:
                self.telemetry.publish()
            self.monitor.check()
            time.sleep(TICK)
        for lander in self.landers.values():
            lander.halt.set()
        down = [d for d in self.link.drones if d.index in self.landers and
                self.landers[d.index].landed_at is not None]

        def finish(drone: Drone) -> None:
            drone.cf.high_level_commander.stop()
            commands.arm(drone.cf, drone.label, on=False, attempts=3)

        for drone, outcome in self.link.each(finish, 3.0, "stop motors", down).items():
            if not outcome.ok:
                self.event(drone.index, "warning", f"{drone.label}: disarm not confirmed "
                                                   f"({outcome.error})")
        self._settle(down)
        for drone in self.link.drones:
            if drone.index in self.landers and self.landers[drone.index].landed_at is None:
                self.event(drone.index, "warning", f"{drone.label}: landing NOT confirmed "
                                                   "(no data from it): check it")

    def _settle(self, drones: list[Drone]) -> None:
        """Keep the links open ``SETTLE_SECONDS`` of drone time after the motors of the
        landed ``drones`` stopped. The firmware's supervisor counts a drone as flying for 2 s
        after its motors stop, and locks a flying drone whose setpoint is 2 s old until a
        reboot; cflib's ``close_link`` leaves such a setpoint behind. (Asking the supervisor
        is no shortcut: cflib reads an unanswered query as "not flying".)"""
        if not drones:
            return
        deadline = DroneDeadline(self.clock, SETTLE_SECONDS)
        while not deadline.passed():
            time.sleep(SETTLE_POLL)

    def _emergency_stop(self) -> None:
        self.report.outcome = "emergency stop"
        self.event(None, "emergency stop", "second Ctrl-C: emergency stop, motors off")
        for lander in self.landers.values():
            lander.halt.set()
        from clae_hw.bridge.stop import stop_drones

        enable = self.names.param("enable")
        stop_drones([d.cf for d in self.link.drones], (enable, self.names.param_type(enable)))

    def _summarize(self) -> None:
        report = self.report
        for drone in self.link.drones:
            view = drone.state.view()
            report.packets[drone.index] = view.packets
            report.max_age[drone.index] = view.drone_age
            lander = self.landers.get(drone.index)
            report.landed[drone.index] = lander is not None and lander.landed_at is not None
            report.land_attempts[drone.index] = lander.attempts if lander else 0
        if self.telemetry is not None:
            report.telemetry_steps = self.telemetry.steps
        start = getattr(self, "_flight_start", None)
        if start is not None:
            wall = time.monotonic() - start[0]
            if wall > 0:
                report.clock_ratio = (self.clock.now() - start[1]) / wall
        self.monitor.close()


class ClockMonitor:
    """Whether the drones' clocks keep up with wall time: samples of the swarm's drone
    time (and the largest ``sitl.lagMs``, where the drones log it) at most every 0.2 s;
    over the last ``LAG_WINDOW`` s, a rate below ``LAG_RATIO`` (or ``sitl.lagMs`` growing by
    more than ``1 - LAG_RATIO`` of the wall time) starts an episode of lag, warned about
    once; a rate of ``LAG_OK`` or more again ends it. Only while some drone's data is
    fresh (a lost link is not a slow clock)."""

    def __init__(self, flight: Flight, wall: Callable[[], float] = time.monotonic) -> None:
        self.flight = flight
        self._wall = wall
        self._samples: list[tuple[float, float, float | None]] = []
        self.current: ClockLag | None = None

    def _lag_ms(self) -> float | None:
        values = [d.state.view().values.get(SITL_LAG) for d in self.flight.link.drones]
        known = [v for v in values if v is not None and math.isfinite(v)]
        return max(known) if known else None

    def check(self) -> float | None:
        """Sample; the rate over the window (None: too little data yet)."""
        now = self._wall()
        samples = self._samples
        if samples and now - samples[-1][0] < 0.2:
            return None
        views = [d.state.view() for d in self.flight.link.drones]
        if not any(fresh(v, self.flight.policy) for v in views):
            samples.clear()  # no data: nothing to say about the clocks
            return None
        samples.append((now, self.flight.clock.now(), self._lag_ms()))
        while len(samples) > 2 and samples[1][0] <= now - LAG_WINDOW:
            samples.pop(0)
        (w0, d0, l0), (w1, d1, l1) = samples[0], samples[-1]
        span = w1 - w0
        if span < 0.9 * LAG_WINDOW:
            return None
        ratio = (d1 - d0) / span
        growing = l0 is not None and l1 is not None and \
            (l1 - l0) / 1000.0 > (1.0 - LAG_RATIO) * span
        self._judge(ratio, span, d1 - d0, l1, growing)
        return ratio

    def _judge(self, ratio: float, span: float, drone_s: float, lag_ms: float | None,
               growing: bool) -> None:
        flight = self.flight
        t = now = self._wall() - flight._t0
        lag = f"; sitl.lagMs {lag_ms:.0f} ms" if lag_ms else ""  # software swarms only
        if self.current is None and (ratio < LAG_RATIO or growing):
            self.current = ClockLag(t, ratio, ratio, lag_ms)
            flight.report.clock_lags.append(self.current)
            flight.event(None, "clock lag",
                         f"WARNING: the drones' clocks run behind wall time: {ratio:.2f} of "
                         f"wall speed ({drone_s:.2f} s of drone time in {span:.2f} s{lag}); "
                         "a loaded machine? The flight's waits follow the drones' clocks "
                         "(it stretches)")
        elif self.current is not None:
            self.current.min_ratio = min(self.current.min_ratio, ratio)
            self.current.end_lag_ms = lag_ms
            if ratio >= LAG_OK and not growing:
                self.current.ended = now
                flight.event(None, "clock ok", f"the drones' clocks keep up again: "
                                               f"{ratio:.2f} of wall speed (lowest "
                                               f"{self.current.min_ratio:.2f}{lag})")
                self.current = None

    def close(self) -> None:
        """The last figures of an episode still going on."""
        if self.current is not None:
            self.current.end_lag_ms = self._lag_ms()


def _z(drone: Drone) -> float:
    """The drone's last estimated height (0 before any estimate)."""
    return drone.state.view().values.get("stateEstimate.z", 0.0)
