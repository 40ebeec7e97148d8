"""``Supervisor``: the Crazyflie firmware's supervisor state machine, for a software drone.

The states, conditions, transitions and timings of ``supervisor.c`` /
``supervisor_state_machine.c`` (crazyflie-firmware 2a18fc29, Crazyflie 2.1 defaults:
auto-arming, no idle thrust, tumble check on):

* conditions each tick: armed; flying (a motor over idle thrust in the last 2 s); tumbled
  (body-z specific force below 0.5 g for over 1 s, or below -0.2 g for over 0.1 s);
  commander watchdog warning (the setpoint older than 500 ms) and timeout (2 s);
  emergency stop (a supervisor request, param ``stabilizer.stop``, or an emergency-stop
  watchdog not fed for 1 s after it was first fed); crashed; pre-flight timeout (ready to
  fly for 30 s without flying); landed timeout (landed for 3 s);
* the motors may run in Arming, ReadyToFly, Flying, WarningLevelOut and Landed; every other
  state stops them, whatever the controller (the CLAE app's force mode included) asks;
* WarningLevelOut levels the drone and keeps its height; a commander timeout, an emergency
  stop in flight, ends in ExceptFreeFall and then Locked (motors off until a reboot);
  a tumble in flight is Crashed until a crash-recovery request while upright.

``update(now_ms, ...)`` advances it one tick (the firmware runs it at 1 kHz in the
stabilizer loop; a software drone runs it at its own tick).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


class State(IntEnum):
    """``supervisorState_t``, in the firmware's order."""

    NOT_INITIALIZED = 0
    PRE_FLIGHT_CHECKS_NOT_PASSED = 1
    PRE_FLIGHT_CHECKS_PASSED = 2
    ARMING = 3
    READY_TO_FLY = 4
    FLYING = 5
    LANDED = 6
    RESET = 7
    WARNING_LEVEL_OUT = 8
    EXCEPT_FREE_FALL = 9
    LOCKED = 10
    CRASHED = 11


# condition bits, in the firmware's order
ARMED, IS_FLYING, IS_TUMBLED, WDT_WARNING, WDT_TIMEOUT, EMERGENCY_STOP, CRASHED, \
    PREFLIGHT_TIMEOUT, LANDING_TIMEOUT, DECK_FAULT, RPM_AT_ARMING_VALID, SPINUP_TIMEOUT, \
    MOTORS_NOT_RESPONDING = (1 << i for i in range(13))

COMMANDER_WDT_WARNING_MS = 500
COMMANDER_WDT_TIMEOUT_MS = 2000
IS_FLYING_HYSTERESIS_MS = 2000
EMERGENCY_STOP_WATCHDOG_MS = 1000
TUMBLE_TILT_ACC_Z, TUMBLE_TILT_MS = 0.5, 1000
TUMBLE_UPSIDE_DOWN_ACC_Z, TUMBLE_UPSIDE_DOWN_MS = -0.2, 100

MOTORS_MAY_RUN = frozenset({State.ARMING, State.READY_TO_FLY, State.FLYING,
                            State.WARNING_LEVEL_OUT, State.LANDED})
CAN_FLY = frozenset({State.READY_TO_FLY, State.FLYING, State.WARNING_LEVEL_OUT, State.LANDED})
STAYS_ARMED = frozenset({State.ARMING, State.READY_TO_FLY, State.FLYING,
                         State.WARNING_LEVEL_OUT, State.LANDED})


@dataclass(frozen=True)
class Transition:
    """To ``new`` when the triggers hold (``any`` / ``all`` of the set bits and the
    negated bits clear; ``always``) and no blocker does (``any`` of ``blockers`` set)."""

    new: State
    triggers: int = 0
    negated: int = 0
    combiner: str = "any"          # "any", "all", "always", "never"
    blockers: int = 0

    def fires(self, conditions: int) -> bool:
        """Whether it is taken under ``conditions``."""
        if self.combiner == "always":
            met = True
        elif self.combiner == "never":
            met = False
        elif self.combiner == "all":
            met = (conditions & self.triggers) == self.triggers and \
                not conditions & self.negated
        else:
            met = bool(conditions & self.triggers) or bool(~conditions & self.negated)
        return met and not conditions & self.blockers


S = State
TRANSITIONS: dict[State, tuple[Transition, ...]] = {
    S.NOT_INITIALIZED: (Transition(S.PRE_FLIGHT_CHECKS_NOT_PASSED, combiner="always"),),
    S.PRE_FLIGHT_CHECKS_NOT_PASSED: (
        Transition(S.EXCEPT_FREE_FALL, EMERGENCY_STOP),
        Transition(S.PRE_FLIGHT_CHECKS_PASSED, combiner="always",
                   blockers=IS_TUMBLED | DECK_FAULT)),
    S.PRE_FLIGHT_CHECKS_PASSED: (
        Transition(S.EXCEPT_FREE_FALL, EMERGENCY_STOP),
        Transition(S.PRE_FLIGHT_CHECKS_NOT_PASSED, IS_TUMBLED | DECK_FAULT),
        Transition(S.ARMING, ARMED, combiner="all", blockers=IS_TUMBLED)),
    S.ARMING: (
        Transition(S.EXCEPT_FREE_FALL, EMERGENCY_STOP),
        Transition(S.PRE_FLIGHT_CHECKS_NOT_PASSED, IS_TUMBLED | SPINUP_TIMEOUT, ARMED),
        Transition(S.READY_TO_FLY, RPM_AT_ARMING_VALID, combiner="all")),
    S.READY_TO_FLY: (
        Transition(S.EXCEPT_FREE_FALL, EMERGENCY_STOP | MOTORS_NOT_RESPONDING),
        Transition(S.PRE_FLIGHT_CHECKS_NOT_PASSED, IS_TUMBLED | PREFLIGHT_TIMEOUT | DECK_FAULT,
                   ARMED),
        Transition(S.FLYING, IS_FLYING, combiner="all")),
    S.FLYING: (
        Transition(S.EXCEPT_FREE_FALL, WDT_TIMEOUT | EMERGENCY_STOP | DECK_FAULT
                   | MOTORS_NOT_RESPONDING),
        Transition(S.CRASHED, IS_TUMBLED),
        Transition(S.RESET, 0, ARMED, combiner="all"),
        Transition(S.WARNING_LEVEL_OUT, WDT_WARNING, combiner="all"),
        Transition(S.LANDED, 0, IS_FLYING, combiner="all")),
    S.LANDED: (
        Transition(S.RESET, LANDING_TIMEOUT, ARMED),
        Transition(S.EXCEPT_FREE_FALL, MOTORS_NOT_RESPONDING, combiner="all"),
        Transition(S.FLYING, IS_FLYING, combiner="all")),
    S.RESET: (Transition(S.PRE_FLIGHT_CHECKS_NOT_PASSED, combiner="always"),),
    S.WARNING_LEVEL_OUT: (
        Transition(S.EXCEPT_FREE_FALL, WDT_TIMEOUT | IS_TUMBLED | EMERGENCY_STOP | DECK_FAULT),
        Transition(S.EXCEPT_FREE_FALL, MOTORS_NOT_RESPONDING, combiner="all"),
        Transition(S.FLYING, 0, WDT_WARNING | WDT_TIMEOUT, combiner="all")),
    S.EXCEPT_FREE_FALL: (Transition(S.LOCKED, combiner="always"),),
    S.LOCKED: (Transition(S.LOCKED, combiner="never"),),
    S.CRASHED: (
        Transition(S.PRE_FLIGHT_CHECKS_NOT_PASSED, 0, CRASHED | IS_TUMBLED, combiner="all"),
        Transition(S.LOCKED, EMERGENCY_STOP, combiner="all")),
}


class Supervisor:
    """One drone's supervisor. Requests (arming, emergency stop, its watchdog, crash
    recovery) arrive from the ground; ``update`` takes each tick's sensor view."""

    def __init__(self, *, preflight_timeout_ms: int = 30_000, landed_timeout_ms: int = 3000,
                 tumble_check: bool = True) -> None:
        self.state = State.NOT_INITIALIZED
        self.conditions = 0
        self.armed = False
        self.crashed = False
        self.tumbled = False
        self.emergency_stop_requested = False
        self.param_stop = False
        self.preflight_timeout_ms = preflight_timeout_ms
        self.landed_timeout_ms = landed_timeout_ms
        self.tumble_check = tumble_check
        self.max_age_in_flight_ms = 0   # the oldest setpoint seen while flying
        self._watchdog_fed_ms: int | None = None
        self._thrust_ms: int | None = None
        self._tilt_since: int | None = None
        self._upside_down_since: int | None = None
        self._armed_ms = 0
        self._landed_ms = 0

    # ------------------------------------------------------------ requests
    def request_arming(self, on: bool) -> bool:
        """Arm (only from PreFlChecksPassed) or disarm; whether it was accepted."""
        if on == self.armed:
            return True
        if on and self.state != State.PRE_FLIGHT_CHECKS_PASSED:
            return False
        self.armed = on
        return True

    def request_emergency_stop(self) -> None:
        """The supervisor's emergency stop: the motors stop and the drone locks."""
        self.emergency_stop_requested = True

    def feed_emergency_stop_watchdog(self, now_ms: int) -> None:
        """Once fed, the watchdog stops the drone 1 s after the last feed."""
        self._watchdog_fed_ms = now_ms

    def request_crash_recovery(self) -> bool:
        """Clear a crash, unless still tumbled."""
        if self.crashed and self.tumbled:
            return False
        self.crashed = False
        return True

    # ------------------------------------------------------------ views
    @property
    def motors_may_run(self) -> bool:
        """``supervisorAreMotorsAllowedToRun``."""
        return self.state in MOTORS_MAY_RUN

    @property
    def can_fly(self) -> bool:
        """``supervisorCanFly``: the commander's setpoints are flown."""
        return self.state in CAN_FLY

    @property
    def level_out(self) -> bool:
        """The commander watchdog's warning: level attitude, height kept."""
        return self.state == State.WARNING_LEVEL_OUT

    @property
    def is_flying(self) -> bool:
        """Log ``sys.isFlying``."""
        return self.state in (State.FLYING, State.WARNING_LEVEL_OUT)

    @property
    def info(self) -> int:
        """Log ``supervisor.info``: can arm, armed, auto-arm, can fly, flying, tumbled,
        locked, crashed (bits 0-7)."""
        bits = (self.state == State.PRE_FLIGHT_CHECKS_PASSED, self.armed, True, self.can_fly,
                self.is_flying, self.tumbled, self.state == State.LOCKED, self.crashed)
        return sum(1 << i for i, on in enumerate(bits) if on)

    # ------------------------------------------------------------ tick
    def _tumbled(self, acc_z: float, now_ms: int) -> bool:
        if acc_z < TUMBLE_UPSIDE_DOWN_ACC_Z:
            self._upside_down_since = self._upside_down_since if \
                self._upside_down_since is not None else now_ms
        else:
            self._upside_down_since = None
        if acc_z < TUMBLE_TILT_ACC_Z:
            self._tilt_since = self._tilt_since if self._tilt_since is not None else now_ms
        else:
            self._tilt_since = None
        return (self._upside_down_since is not None
                and now_ms - self._upside_down_since > TUMBLE_UPSIDE_DOWN_MS) or \
            (self._tilt_since is not None and now_ms - self._tilt_since > TUMBLE_TILT_MS)

    def update(self, now_ms: int, *, thrust_over_idle: bool, acc_z: float,
               setpoint_age_ms: int) -> State:
        """One tick: the conditions from this tick's view, then at most one transition
        (with its actions: disarm outside the armed states, re-arm automatically)."""
        if thrust_over_idle:
            self._thrust_ms = now_ms
        self.tumbled = self._tumbled(acc_z, now_ms)
        c = ARMED if self.armed else 0
        if self._thrust_ms is not None and now_ms - self._thrust_ms < IS_FLYING_HYSTERESIS_MS:
            c |= IS_FLYING
        if self.tumbled and self.tumble_check:
            c |= IS_TUMBLED
        if setpoint_age_ms > COMMANDER_WDT_WARNING_MS:
            c |= WDT_WARNING
        if setpoint_age_ms > COMMANDER_WDT_TIMEOUT_MS:
            c |= WDT_TIMEOUT
        watchdog_starved = self._watchdog_fed_ms is not None and \
            now_ms >= self._watchdog_fed_ms + EMERGENCY_STOP_WATCHDOG_MS
        if self.emergency_stop_requested or self.param_stop or watchdog_starved:
            c |= EMERGENCY_STOP
        if self.crashed:
            c |= CRASHED
        if self.state == State.READY_TO_FLY and \
                now_ms - self._armed_ms > self.preflight_timeout_ms:
            c |= PREFLIGHT_TIMEOUT
        if self.state == State.LANDED and now_ms - self._landed_ms > self.landed_timeout_ms:
            c |= LANDING_TIMEOUT
        c |= RPM_AT_ARMING_VALID  # brushed motors: no RPM check
        self.conditions = c
        if self.state in (State.FLYING, State.WARNING_LEVEL_OUT):
            self.max_age_in_flight_ms = max(self.max_age_in_flight_ms, setpoint_age_ms)
        for transition in TRANSITIONS[self.state]:
            if transition.fires(c):
                if transition.new != self.state:
                    self._enter(transition.new, now_ms)
                break
        return self.state

    def _enter(self, new: State, now_ms: int) -> None:
        self.state = new
        if new == State.READY_TO_FLY:
            self._armed_ms = now_ms
        elif new == State.LANDED:
            self._landed_ms = now_ms
        elif new == State.CRASHED:
            self.crashed = True
        if new not in STAYS_ARMED:
            self.armed = False
        if new == State.PRE_FLIGHT_CHECKS_PASSED:  # auto-arming (no arming required)
            self.request_arming(True)
