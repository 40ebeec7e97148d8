"""The latest log data of one drone, as the safety monitor and the telemetry read it.

cflib delivers log packets on its incoming thread; ``DroneState.update`` stores the values
with the ground-station receive time and the drone's own timestamp, under a lock. The
timestamps are the drone's clock (ms, 24 bits, unwrapped here): ``DroneState`` keeps how
fast that clock ran against the ground station's over the last few seconds (``rate``; a
real Crazyflie's runs at wall speed, a software swarm on a loaded machine slower). The
state estimate is "fresh" while its newest packet is younger than the policy's age limit,
and "stale" when packets keep coming but the drone's timestamp has stopped advancing; both
ages are kept in wall seconds and in the drone's own seconds (wall seconds times its clock
rate, at most 1).

``SwarmClock`` is the drones' time for the flight's phases: how far the furthest drone
clock advanced since it was made.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

from clae_hw.bridge.names import STATE

STATE_BLOCK = "state"  # the block that carries the position (its age is the link's age)
STAMP_WRAP = 1 << 24   # cflib's log timestamps are 24-bit milliseconds
RATE_WINDOW = 3.0      # s of wall time over which a drone clock's rate is measured
RATE_SPAN = 0.5        # s: a shorter history gives no rate (taken as 1: wall speed)


@dataclass(frozen=True)
class StateView:
    """A consistent copy of a drone's latest data."""

    values: dict[str, float]
    age: float              # s since the newest state-estimate packet (inf: none yet)
    frozen_for: float       # s the drone's timestamp has not advanced while packets came
    packets: dict[str, int]
    seq: int                # state-estimate packets so far
    rate: float = 1.0       # the drone clock's rate against the wall (last RATE_WINDOW s)
    drone_ms: int | None = None   # the drone's clock (unwrapped ms) in its newest packet

    def finite(self) -> bool:
        """Whether every state-estimate value received so far is finite (and all arrived)."""
        return all(name in self.values and math.isfinite(self.values[name]) for name in STATE)

    def vector(self, names: tuple[str, ...], default: float = 0.0) -> list[float]:
        """The values of ``names`` (``default`` for one not received yet)."""
        return [self.values.get(name, default) for name in names]

    @property
    def drone_age(self) -> float:
        """``age`` in the drone's seconds (its clock rate, at most 1, times the wall age)."""
        return self.age * min(self.rate, 1.0)

    @property
    def drone_frozen_for(self) -> float:
        """``frozen_for`` in the drone's seconds (at the rate its clock ran before)."""
        return self.frozen_for * min(self.rate, 1.0)


class DroneState:
    """Latest values of every logged variable of one drone, thread-safe."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._lock = threading.Lock()
        self._values: dict[str, float] = {}
        self._received: dict[str, float] = {}
        self._packets: dict[str, int] = {}
        self._stamp: int | None = None
        self._stamp_changed = 0.0
        self._seq = 0
        self._raw: int | None = None      # the last raw (24-bit) timestamp
        self._ms: int | None = None       # the drone clock, unwrapped
        self._history: deque[tuple[float, int]] = deque()  # (wall, drone ms) at changes

    def update(self, block: str, timestamp: int, values: Mapping[str, float]) -> None:
        """Store one log packet of ``block`` (called on cflib's incoming thread)."""
        now = self._clock()
        with self._lock:
            self._values.update(values)
            self._received[block] = now
            self._packets[block] = self._packets.get(block, 0) + 1
            self._advance(int(timestamp), now)
            if block == STATE_BLOCK:
                self._seq += 1
                if timestamp != self._stamp:
                    self._stamp = timestamp
                    self._stamp_changed = now

    def _advance(self, raw: int, now: float) -> None:
        """The drone clock from one packet's timestamp (every block carries it)."""
        raw %= STAMP_WRAP
        if self._ms is None or self._raw is None:
            self._ms = raw
        else:
            step = (raw - self._raw) % STAMP_WRAP
            if step >= STAMP_WRAP // 2:  # an older packet, delivered late: no step back
                return
            self._ms += step
        self._raw = raw
        history = self._history
        if not history or history[-1][1] != self._ms:
            history.append((now, self._ms))
            while len(history) > 2 and history[1][0] < now - RATE_WINDOW:
                history.popleft()

    def _rate(self) -> float:
        history = self._history
        if len(history) < 2:
            return 1.0
        (w0, m0), (w1, m1) = history[0], history[-1]
        if w1 - w0 < RATE_SPAN:
            return 1.0
        return (m1 - m0) / 1000.0 / (w1 - w0)

    def received_since(self, block: str, since: float) -> bool:
        """Whether a packet of ``block`` arrived after time ``since`` (the state's clock)."""
        with self._lock:
            return self._received.get(block, -math.inf) > since

    def view(self) -> StateView:
        """A copy of everything, with ages computed now."""
        now = self._clock()
        with self._lock:
            last = self._received.get(STATE_BLOCK)
            age = math.inf if last is None else now - last
            frozen = 0.0
            if last is not None and self._stamp is not None:
                frozen = max(last - self._stamp_changed, 0.0)
            return StateView(dict(self._values), age, frozen, dict(self._packets), self._seq,
                             self._rate(), self._ms)

    def drone_ms(self) -> int | None:
        """The drone's clock (unwrapped ms) in its newest packet; None before any."""
        with self._lock:
            return self._ms

    def now(self) -> float:
        """The clock this state uses."""
        return self._clock()


class SwarmClock:
    """The drones' time: seconds by which the furthest of their clocks advanced since
    this was made (each drone counted from its first timestamp seen after that). A drone
    that sends nothing adds nothing; with no data at all the time stands still."""

    def __init__(self, states: Iterable[DroneState]) -> None:
        self.states = list(states)
        self._origin: list[int | None] = [s.drone_ms() for s in self.states]

    def now(self) -> float:
        """Seconds of drone time since the clock was made."""
        best = 0
        for i, state in enumerate(self.states):
            ms = state.drone_ms()
            if ms is None:
                continue
            if self._origin[i] is None:
                self._origin[i] = ms
            best = max(best, ms - self._origin[i])  # type: ignore[operator]
        return best / 1000.0
