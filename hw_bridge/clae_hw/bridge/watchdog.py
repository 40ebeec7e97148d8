"""Bounded calls: every blocking cflib call of the bridge runs under a timeout.

cflib has no timeouts of its own over UDP (``open_link`` can block forever when a reply is
lost), so the bridge runs such calls in daemon threads and stops waiting after a deadline.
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
