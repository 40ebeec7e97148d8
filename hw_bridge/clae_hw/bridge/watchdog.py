"""Bounded calls: every blocking cflib call of the bridge runs under a timeout; and
deadlines in the drones' own time.

cflib has no timeouts of its own over UDP (``open_link`` can block forever when a reply is
lost), so the bridge runs such calls in daemon threads and stops waiting after a deadline.

A flight's waits (take-off, to the starts, the steered seconds, the landing) are in the
drones' time (``DroneDeadline``, on a ``SwarmClock``: their log timestamps): a real
Crazyflie's clock runs at wall speed, a software swarm on a loaded machine slower, and then
the flight stretches with it instead of failing. A wall-clock backstop (the same seconds
at ``BACKSTOP_RATE`` of wall speed, plus ``BACKSTOP_SLACK``) ends a wait whose drones send
nothing at all.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from clae_hw.bridge.errors import LinkTimeout

T = TypeVar("T")
K = TypeVar("K")

BACKSTOP_RATE = 0.1   # a drone-time wait ends in wall time once the drones ran this slow
BACKSTOP_SLACK = 2.0  # s of wall time added to every backstop


class DroneDeadline:
    """``seconds`` of drone time from now on ``clock`` (anything with ``now()`` in
    seconds, such as ``SwarmClock``), or the wall-clock backstop, whichever comes first."""

    def __init__(self, clock: Any, seconds: float, *, backstop_rate: float = BACKSTOP_RATE,
                 backstop_slack: float = BACKSTOP_SLACK,
                 wall: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self.seconds = seconds
        self._wall = wall
        self.start = clock.now()
        self.wall_start = wall()
        self.backstop = seconds / backstop_rate + backstop_slack

    def elapsed(self) -> float:
        """Drone seconds since the deadline was set."""
        return max(self.clock.now() - self.start, 0.0)

    def remaining(self) -> float:
        """Drone seconds left (0 once passed)."""
        return max(self.seconds - self.elapsed(), 0.0)

    def wall_elapsed(self) -> float:
        """Wall seconds since the deadline was set."""
        return self._wall() - self.wall_start

    def backstopped(self) -> bool:
        """Whether the wall-clock backstop has passed."""
        return self.wall_elapsed() >= self.backstop

    def passed(self) -> bool:
        """Whether ``seconds`` of drone time, or the backstop, have passed."""
        return self.elapsed() >= self.seconds or self.backstopped()


def call_with_timeout(fn: Callable[[], T], timeout: float, what: str) -> T:
    """``fn()`` in a daemon thread; its value, its exception, or ``LinkTimeout`` after
    ``timeout`` s (the thread is left behind: cflib gives no way to cancel it)."""
    box: dict[str, Any] = {}
    done = threading.Event()

    def target() -> None:
        try:
            box["value"] = fn()
        except BaseException as exc:  # handed to the caller's thread
            box["error"] = exc
        finally:
            done.set()

    threading.Thread(target=target, daemon=True, name=f"clae-hw:{what}").start()
    if not done.wait(timeout):
        raise LinkTimeout(f"{what} did not return within {timeout:g} s")
    if "error" in box:
        raise box["error"]
    return box["value"]


@dataclass
class Outcome(Generic[T]):
    """What one parallel call gave: its value, or the exception it raised (a
    ``LinkTimeout`` if it ran past the deadline)."""

    value: T | None = None
    error: BaseException | None = None

    @property
    def ok(self) -> bool:
        """Whether it returned."""
        return self.error is None


def parallel(items: Iterable[K], fn: Callable[[K], T], timeout: float,
             what: str) -> dict[K, Outcome[T]]:
    """``fn(item)`` for every item at once, each in its own daemon thread; waits at most
    ``timeout`` s in all and never raises: each item's ``Outcome``."""
    items = list(items)
    boxes: dict[int, Outcome[T]] = {}
    threads = []
    for i, item in enumerate(items):
        def target(i: int = i, item: K = item) -> None:
            try:
                boxes[i] = Outcome(value=fn(item))
            except BaseException as exc:  # reported per item
                boxes[i] = Outcome(error=exc)

        thread = threading.Thread(target=target, daemon=True, name=f"clae-hw:{what}:{i}")
        thread.start()
        threads.append(thread)
    deadline = time.monotonic() + timeout
    for thread in threads:
        thread.join(max(deadline - time.monotonic(), 0.0))
    return {item: boxes.get(i, Outcome(error=LinkTimeout(
        f"{what} did not return within {timeout:g} s"))) for i, item in enumerate(items)}
