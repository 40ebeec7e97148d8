"""The latest log data of one drone, as the safety monitor and the telemetry read it.

cflib delivers log packets on its incoming thread; ``DroneState.update`` stores the values
with the ground-station receive time and the drone's own timestamp, under a lock. The
state estimate is "fresh" while its newest packet is younger than the policy's age limit,
and "stale" when packets keep coming but the drone's timestamp has stopped advancing.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from clae_hw.bridge.names import STATE

STATE_BLOCK = "state"  # the block that carries the position (its age is the link's age)


@dataclass(frozen=True)
class StateView:
    """A consistent copy of a drone's latest data."""

    values: dict[str, float]
    age: float              # s since the newest state-estimate packet (inf: none yet)
    frozen_for: float       # s the drone's timestamp has not advanced while packets came
    packets: dict[str, int]
    seq: int                # state-estimate packets so far

    def finite(self) -> bool:
        """Whether every state-estimate value received so far is finite (and all arrived)."""
        return all(name in self.values and math.isfinite(self.values[name]) for name in STATE)

    def vector(self, names: tuple[str, ...], default: float = 0.0) -> list[float]:
        """The values of ``names`` (``default`` for one not received yet)."""
        return [self.values.get(name, default) for name in names]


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

    def update(self, block: str, timestamp: int, values: Mapping[str, float]) -> None:
        """Store one log packet of ``block`` (called on cflib's incoming thread)."""
        now = self._clock()
        with self._lock:
            self._values.update(values)
            self._received[block] = now
            self._packets[block] = self._packets.get(block, 0) + 1
            if block == STATE_BLOCK:
                self._seq += 1
                if timestamp != self._stamp:
                    self._stamp = timestamp
                    self._stamp_changed = now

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
            return StateView(dict(self._values), age, frozen, dict(self._packets), self._seq)

    def now(self) -> float:
        """The clock this state uses."""
        return self._clock()
