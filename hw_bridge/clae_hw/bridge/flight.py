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
from clae_hw.bridge.names import AppNames
from clae_hw.bridge.safety import ESTIMATE, LINK, SafetyPolicy, assess
from clae_hw.bridge.swarmfile import FlightSettings, SwarmSpec

TICK = 0.01
LANDED_Z = 0.1       # m: a drone this low (fresh estimate) is down
CLIMBED = 0.5        # fraction of the take-off height that counts as airborne
TAKEOFF_SENDS = 8    # take-off commands at most per drone, one each 1/8 of the take-off time
CLIMB_GRACE = 1.0    # s past the take-off time a drone still below CLIMBED may take to get there
DESCENT = 0.02       # m: a landing drone that dropped less than this per check gets it again


@dataclass
class FlightEvent:
    """Something the bridge did or saw: seconds since the flight started, the drone."""

    t: float
    drone: int | None
    kind: str
    message: str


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
    max_age: dict[int, float] = field(default_factory=dict)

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
        fresh = view.age <= self.flight.policy.max_age
        return (z if z is not None and math.isfinite(z) else None), fresh

    def _send_land(self, z: float | None) -> None:
        settings = self.flight.settings
        duration = settings.land_seconds
        if z is not None and settings.height > 0:  # same speed from wherever it is
            duration = max(settings.land_seconds * min(z / settings.height, 1.0), 0.3)
        for _ in range(2):  # unanswered packets: twice
            commands.land(self.drone.cf, duration)

    def _attempt(self) -> None:
        z, fresh = self._height()
        self.attempts += 1
        self._send_land(z)
        params = self.drone.params
        enable = self.flight.names.param("enable")
        if params is not None and not self.enable_off:
            if fresh:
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
        if fresh or self.attempts % 8 == 1:  # blind repeats: one line every 8th
            link = "" if fresh else " (link down: sent blind)"
            self.flight.event(self.drone.index, what, f"{self.drone.label}: {what} (attempt "
                                                      f"{self.attempts}){link}: {self.reason}")

    def run(self) -> None:
        repeat = self.flight.policy.land_repeat
        last_z: float | None = None
        try:
            self._attempt()
            while not self.halt.wait(repeat):
                z, fresh = self._height()
                if fresh and z is not None and z < LANDED_Z and self.enable_off:
                    self.landed_at = time.monotonic()
                    self.flight.event(self.drone.index, "landed", f"{self.drone.label}: down "
                                                                  f"(z = {z:.2f} m)")
                    return
                stuck = last_z is not None and z is not None and last_z - z < DESCENT
                if not fresh or not self.enable_off or stuck:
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
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not self.abort.is_set():
            views = {d: d.state.view() for d in self.link.drones}
            if all(v.age <= self.policy.max_age and v.finite() and
                   v.packets.get("control", 0) > 0 for v in views.values()):
                break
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
        now = time.monotonic()
        end, gap = now + duration, duration / TAKEOFF_SENDS
        sent = {d.index: (1, now) for d in self.active}  # sends so far, the last one's time
        while time.monotonic() < end and not self.abort.is_set():
            self._tick()
            now = time.monotonic()
            for drone in list(self.active):  # resend to a drone that has not started to climb
                count, last = sent[drone.index]
                if count < TAKEOFF_SENDS and now - last >= gap \
                        and _z(drone) - start_z[drone.index] < 0.05 * height:
                    commands.takeoff(drone.cf, height, max(end - now, 0.2))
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
        end = time.monotonic() + seconds
        while time.monotonic() < end and not self.abort.is_set() and self.active and \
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
        self.report.seconds_flown = seconds - max(end - time.monotonic(), 0.0)
        if self.abort.is_set():
            self.report.outcome = "interrupted"
            self.event(None, "interrupted", "Ctrl-C: landing every drone")
        elif self._land_all_reason is not None or not self.active:
            self.report.outcome = "landed early"

    def _tick_for(self, seconds: float, until: Callable[[], bool] = lambda: False) -> None:
        """Run the safety checks and the telemetry every tick for ``seconds``, or until
        ``until()`` or an abort."""
        end = time.monotonic() + seconds
        while not until() and time.monotonic() < end and not self.abort.is_set():
            self._tick()
            time.sleep(TICK)

    def _tick(self) -> None:
        for drone in list(self.active):
            verdict = assess(drone.state.view(), self.policy, drone.lost_reason)
            if verdict is not None:
                self._exclude(drone, *verdict)
        if self.telemetry is not None:
            self.telemetry.publish()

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
        deadline = time.monotonic() + self.settings.land_seconds + 2.0
        while time.monotonic() < deadline:
            if self.emergency.is_set():
                self._emergency_stop()
                return
            if all(not lander.is_alive() for lander in self.landers.values()):
                break
            if self.telemetry is not None:
                self.telemetry.publish()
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
        for drone in self.link.drones:
            if drone.index in self.landers and self.landers[drone.index].landed_at is None:
                self.event(drone.index, "warning", f"{drone.label}: landing NOT confirmed "
                                                   "(no data from it): check it")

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
            report.max_age[drone.index] = view.age
            lander = self.landers.get(drone.index)
            report.landed[drone.index] = lander is not None and lander.landed_at is not None
            report.land_attempts[drone.index] = lander.attempts if lander else 0
        if self.telemetry is not None:
            report.telemetry_steps = self.telemetry.steps


def _z(drone: Drone) -> float:
    """The drone's last estimated height (0 before any estimate)."""
    return drone.state.view().values.get("stateEstimate.z", 0.0)
