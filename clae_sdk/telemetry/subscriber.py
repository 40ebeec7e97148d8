"""Receiving telemetry: an iterator and callbacks over decoded, validated messages."""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import zenoh

from clae_sdk.telemetry import keys
from clae_sdk.telemetry.drain import close_at_exit, drain, release
from clae_sdk.telemetry.schema import SchemaError, decode
from clae_sdk.telemetry.session import ZenohOptions

log = logging.getLogger(__name__)
Callback = Callable[["TelemetryMessage"], None]


@dataclass(frozen=True)
class TelemetryMessage:
    """One received message: its key, kind, decoded payload and receive time (``time.time``).

    ``kind`` is a schema kind (``state``, ``episode``, ``world``, ``config``) or ``alive``
    for a robot's liveliness change (payload ``{"alive": bool}``).
    """

    key: str
    kind: str
    payload: dict[str, Any]
    received: float

    @property
    def run(self) -> str:
        return keys.run_of(self.key)

    @property
    def robot(self) -> int | None:
        return keys.robot_of(self.key)


@dataclass
class SubscriberStats:
    """Counters: messages received per kind, payloads rejected (with the last reason),
    messages dropped because the iterator queue was full, callbacks that raised."""

    received: Counter = field(default_factory=Counter)
    invalid: int = 0
    last_invalid: str = ""
    overflow: int = 0
    callback_errors: int = 0


class TelemetrySubscriber:
    """Subscribe to the telemetry of ``run`` (``*``: every run).

    Iterate (``for msg in sub``, :meth:`recv`, :meth:`messages`) or register callbacks
    (:meth:`on_state`, :meth:`on_message`, ...). Callbacks run on background threads (data
    messages in arrival order on one thread), so keep them short and thread-safe. Malformed
    or wrong-version payloads are counted in ``stats.invalid`` and skipped.
    ``queue_size=0`` turns off the iterator queue (callbacks only). Call
    :meth:`fetch_retained` to get the config and world of publishers already running.
    """

    def __init__(self, session: zenoh.Session, run: str = "*", *, queue_size: int = 100_000,
                 owns_session: bool = False):
        self.run = keys.check_run(run, wildcard=True)
        self.stats = SubscriberStats()
        self._session, self._owns_session = session, owns_session
        self._queue: queue.Queue | None = queue.Queue(queue_size) if queue_size else None
        self._callbacks: list[tuple[str | None, Callback]] = []
        self._lock = threading.Lock()
        self._closed = threading.Event()
        self._data = session.declare_subscriber(keys.run_selector(self.run),
                                                zenoh.handlers.FifoChannel(4096))
        self._alive = session.liveliness().declare_subscriber(
            keys.alive_selector(self.run), zenoh.handlers.FifoChannel(256), history=True)
        self._threads = [drain(self._data, self._on_sample, "clae-telemetry-subscriber"),
                         drain(self._alive, self._on_alive, "clae-telemetry-liveliness")]
        close_at_exit(self)

    @property
    def session(self) -> zenoh.Session:
        """The zenoh session this subscriber receives on."""
        return self._session

    @classmethod
    def open(cls, options: ZenohOptions, run: str = "*", **kwargs: Any) -> TelemetrySubscriber:
        """A subscriber on a new session opened from ``options`` (closed with it)."""
        return cls(options.open(), run, owns_session=True, **kwargs)

    # ----------------------------------------------------------------------- callbacks
    def on_message(self, fn: Callback, kind: str | None = None) -> Callback:
        """Call ``fn(msg)`` for every message (of ``kind`` if given); returns ``fn``."""
        with self._lock:
            self._callbacks.append((kind, fn))
        return fn

    def on_state(self, fn: Callback) -> Callback:
        """Call ``fn(msg)`` for every robot state message."""
        return self.on_message(fn, "state")

    def on_episode(self, fn: Callback) -> Callback:
        """Call ``fn(msg)`` for every episode-metrics message."""
        return self.on_message(fn, "episode")

    def on_world(self, fn: Callback) -> Callback:
        """Call ``fn(msg)`` for every world (map) message."""
        return self.on_message(fn, "world")

    # ------------------------------------------------------------------------ iterator
    def recv(self, timeout: float | None = None) -> TelemetryMessage | None:
        """The next message, or ``None`` after ``timeout`` seconds or once closed."""
        if self._queue is None:
            raise RuntimeError("this subscriber was opened with queue_size=0 (callbacks only)")
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._closed.is_set() or not self._queue.empty():
            wait = 0.1 if deadline is None else min(0.1, deadline - time.monotonic())
            if wait <= 0:
                return None
            try:
                return self._queue.get(timeout=wait)
            except queue.Empty:
                continue
        return None

    def messages(self, timeout: float | None = None,
                 duration: float | None = None) -> Iterator[TelemetryMessage]:
        """Messages until none came for ``timeout`` s, ``duration`` s passed, or closed."""
        end = None if duration is None else time.monotonic() + duration
        while True:
            wait = timeout
            if end is not None:
                left = end - time.monotonic()
                if left <= 0:
                    return
                wait = left if wait is None else min(wait, left)
            msg = self.recv(wait)
            if msg is None:
                return
            yield msg

    def __iter__(self) -> Iterator[TelemetryMessage]:
        return self.messages()

    # ----------------------------------------------------------------------- retained
    def fetch_retained(self, timeout: float = 1.0) -> int:
        """Ask running publishers for their config and world; returns the replies handled."""
        count = 0
        for key in (keys.config_key(self.run), keys.world_key(self.run)):
            for reply in self._session.get(key, timeout=timeout,
                                           consolidation=zenoh.ConsolidationMode.NONE):
                if reply.ok is not None:
                    self._on_sample(reply.ok)
                    count += 1
        return count

    def close(self) -> None:
        """Stop receiving (and close the session if this subscriber opened it)."""
        if self._closed.is_set():
            return
        self._closed.set()
        release(self, (self._data, self._alive), self._threads,
                self._session if self._owns_session else None)

    def __enter__(self) -> TelemetrySubscriber:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------------ internal
    def _on_sample(self, sample: zenoh.Sample) -> None:
        received = time.time()
        try:
            payload = decode(sample.payload.to_bytes())
        except SchemaError as exc:
            with self._lock:
                self.stats.invalid += 1
                self.stats.last_invalid = f"{sample.key_expr}: {exc}"
            return
        self._dispatch(TelemetryMessage(str(sample.key_expr), payload["kind"], payload, received))

    def _on_alive(self, sample: zenoh.Sample) -> None:
        alive = sample.kind == zenoh.SampleKind.PUT
        self._dispatch(TelemetryMessage(str(sample.key_expr), "alive", {"alive": alive},
                                        time.time()))

    def _dispatch(self, msg: TelemetryMessage) -> None:
        with self._lock:
            self.stats.received[msg.kind] += 1
            callbacks = list(self._callbacks)
        for kind, fn in callbacks:
            if kind is None or kind == msg.kind:
                try:
                    fn(msg)
                except Exception:
                    self.stats.callback_errors += 1
                    log.exception("telemetry callback %r failed", fn)
        if self._queue is not None:
            try:
                self._queue.put_nowait(msg)
            except queue.Full:
                self.stats.overflow += 1
