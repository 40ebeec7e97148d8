"""One thread that serves many UDP sockets and timers (a tiny event loop).

All software Crazyflies of a ``SoftSwarm`` share one reactor: every packet handler, log
block and delayed send runs on its thread, so 8 drones cost one thread, not 16, and the
model is only ever called from there.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import selectors
import socket
import threading
import time
from collections import deque
from collections.abc import Callable

logger = logging.getLogger(__name__)


class TimerHandle:
    """A scheduled call; ``cancel()`` makes it a no-op."""

    __slots__ = ("when", "fn", "cancelled")

    def __init__(self, when: float, fn: Callable[[], None]) -> None:
        self.when = when
        self.fn = fn
        self.cancelled = False

    def cancel(self) -> None:
        """Do not run it."""
        self.cancelled = True


class Reactor:
    """A selector over sockets plus a heap of timers, run by one daemon thread.

    ``register``, ``call_at``, ``call_later`` and ``call_soon`` may be called from any
    thread. Exceptions raised by callbacks are logged and the loop goes on.
    """

    def __init__(self, name: str = "clae-hw-reactor") -> None:
        self._selector = selectors.DefaultSelector()
        self._timers: list[tuple[float, int, TimerHandle]] = []
        self._seq = itertools.count()
        self._soon: deque[Callable[[], None]] = deque()
        self._lock = threading.Lock()
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._wake_w.setblocking(False)
        self._selector.register(self._wake_r, selectors.EVENT_READ, self._drain_wake)
        self._stopping = False
        self._cpu_s = 0.0
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    @property
    def cpu_seconds(self) -> float:
        """CPU time the reactor thread has used (updated every loop turn)."""
        return self._cpu_s

    def in_thread(self) -> bool:
        """Whether the caller runs on the reactor thread."""
        return threading.current_thread() is self._thread

    def _wake(self) -> None:
        if not self.in_thread():
            try:
                self._wake_w.send(b"\0")
            except (BlockingIOError, OSError):
                pass

    def _drain_wake(self) -> None:
        try:
            while self._wake_r.recv(4096):
                pass
        except (BlockingIOError, OSError):
            pass

    def call_soon(self, fn: Callable[[], None]) -> None:
        """Run ``fn`` on the reactor thread as soon as possible."""
        self._soon.append(fn)
        self._wake()

    def call_at(self, when: float, fn: Callable[[], None]) -> TimerHandle:
        """Run ``fn`` at ``time.monotonic() == when``."""
        handle = TimerHandle(when, fn)
        with self._lock:
            heapq.heappush(self._timers, (when, next(self._seq), handle))
        self._wake()
        return handle

    def call_later(self, delay_s: float, fn: Callable[[], None]) -> TimerHandle:
        """Run ``fn`` in ``delay_s`` seconds."""
        return self.call_at(time.monotonic() + delay_s, fn)

    def register(self, sock: socket.socket, on_readable: Callable[[], None]) -> None:
        """Call ``on_readable()`` whenever ``sock`` can be read (it is made non-blocking)."""
        sock.setblocking(False)
        self.call_soon(lambda: self._selector.register(sock, selectors.EVENT_READ, on_readable))

    def unregister(self, sock: socket.socket) -> None:
        """Stop watching ``sock`` (after any callback already running)."""
        def drop() -> None:
            try:
                self._selector.unregister(sock)
            except (KeyError, ValueError):
                pass
        if self.in_thread() or not self._thread.is_alive():
            drop()
        else:
            done = threading.Event()
            self.call_soon(lambda: (drop(), done.set()))
            done.wait(2.0)

    def _safe(self, fn: Callable[[], None]) -> None:
        try:
            fn()
        except Exception:  # a broken handler must not stop every drone
            logger.exception("reactor callback failed")

    def _run(self) -> None:
        while not self._stopping:
            with self._lock:
                timeout = self._timers[0][0] - time.monotonic() if self._timers else 0.5
            timeout = 0 if self._soon else min(max(timeout, 0.0), 0.5)
            for key, _ in self._selector.select(timeout):
                self._safe(key.data)
            while self._soon:
                self._safe(self._soon.popleft())
            now = time.monotonic()
            while True:
                with self._lock:
                    if not self._timers or self._timers[0][0] > now:
                        break
                    handle = heapq.heappop(self._timers)[2]
                if not handle.cancelled:
                    self._safe(handle.fn)
            self._cpu_s = time.thread_time()
        self._selector.close()
        self._wake_r.close()
        self._wake_w.close()

    def close(self) -> None:
        """Stop the thread (pending timers are dropped) and free its sockets."""
        if self._stopping:
            return
        self._stopping = True
        self._wake()
        if not self.in_thread():
            self._thread.join(timeout=5.0)
