"""Publishing the telemetry of a run without holding it up.

``publish_step`` encodes the step of all robots at once in the caller's thread and appends
the payloads to a bounded queue; it never waits. A background thread hands them to zenoh
with ``CongestionControl.BLOCK``, so a burst faster than the network or a subscriber is
delivered late rather than lost, and only that thread ever waits. When the queue is full
(sustained congestion) new steps are dropped and counted in :class:`PublisherStats`.
The thread wakes at once when idle and otherwise every :data:`BATCH_SECONDS`, because
every wake-up and zenoh call makes it compete with the episode loop for the GIL.
``rate_hz`` caps the steps published per second of wall-clock time (evaluations usually
run faster than real time); ``congestion="drop"`` lets zenoh drop instead of waiting.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import zenoh

from clae_sdk.telemetry import keys
from clae_sdk.telemetry.drain import close_at_exit, release
from clae_sdk.telemetry.retained import RetainedReplies
from clae_sdk.telemetry.schema import (
    EDITS,
    ENCODINGS,
    VECTORS,
    config_message,
    encode,
    encode_states,
    episode_message,
    world_message,
)
from clae_sdk.telemetry.session import ZenohOptions

BATCH_SECONDS = 0.005  # while busy, the sender thread wakes this often to send what queued
_STOP = object()
_CONGESTION = {"block": zenoh.CongestionControl.BLOCK, "drop": zenoh.CongestionControl.DROP}


def zenoh_encoding(encoding: str) -> zenoh.Encoding:
    """The zenoh ``Encoding`` metadata that goes with a telemetry encoding."""
    if encoding == "json":
        return zenoh.Encoding.APPLICATION_JSON
    return zenoh.Encoding.APPLICATION_OCTET_STREAM.with_schema("clae-telemetry")


@dataclass
class PublisherStats:
    """Counters: messages handed to zenoh, messages dropped because the queue was full, steps
    skipped by the rate limit, puts that failed."""

    published: int = 0
    dropped: int = 0
    decimated: int = 0
    errors: int = 0


class TelemetryPublisher:
    """Publish one run's telemetry under ``clae/<run>/...``.

    ``session``: an open zenoh session (closed by :meth:`close` when ``owns_session``).
    ``encoding``: ``json`` or ``binary``. ``rate_hz``: publish at most this many steps per
    env per second of wall-clock time (``None``: every step). ``config``: the run
    configuration, put on ``clae/<run>/config`` and answered to queries. ``queue_size``:
    steps (or other messages) waiting for the network before new ones are dropped.
    ``congestion``: ``block`` (default) or ``drop``, zenoh's congestion control for the
    sender thread; the episode loop never waits either way.
    """

    def __init__(self, session: zenoh.Session, run: str = "default", *, encoding: str = "json",
                 rate_hz: float | None = None, config: Mapping[str, Any] | None = None,
                 queue_size: int = 1024, congestion: str = "block",
                 owns_session: bool = False):
        if encoding not in ENCODINGS:
            raise ValueError(f"unknown telemetry encoding {encoding!r}; use one of {ENCODINGS}")
        if congestion not in _CONGESTION:
            raise ValueError(f"congestion must be one of {sorted(_CONGESTION)}")
        if rate_hz is not None and rate_hz <= 0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        self.run = keys.check_run(run)
        self.encoding = encoding
        self.stats = PublisherStats()
        self._session, self._owns_session = session, owns_session
        self._period = 0.0 if rate_hz is None else 1.0 / rate_hz
        self._next_time: dict[int, float] = {}
        self._episodes: dict[int, int] = {}
        self._seq: list[int] = []
        self._state_keys: list[str] = []
        self._zenoh_encoding = zenoh_encoding(encoding)
        self._congestion = _CONGESTION[congestion]
        self._queue_size = queue_size
        self._pending: deque = deque()
        self._wake = threading.Event()
        self._busy = False
        self._closed = False
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._tokens: list[zenoh.LivelinessToken] = []
        self._world = RetainedReplies(session, keys.world_key(self.run))
        self._config = RetainedReplies(session, keys.config_key(self.run))
        self._sender = threading.Thread(target=self._send_forever, daemon=True,
                                        name="clae-telemetry-publisher")
        self._sender.start()
        close_at_exit(self)
        if config is not None:
            payload = encode(config_message(config), encoding)
            self._config.retain("config", payload, self._zenoh_encoding)
            self._push(1, [(keys.config_key(self.run), payload)])

    @classmethod
    def open(cls, options: ZenohOptions, run: str = "default", **kwargs: Any) -> TelemetryPublisher:
        """A publisher on a new session opened from ``options`` (closed with the publisher)."""
        return cls(options.open(), run, owns_session=True, **kwargs)

    def wait_for_subscribers(self, timeout: float = 5.0, settle: float = 0.1) -> bool:
        """Wait until some subscriber matches this run's keys, then ``settle`` s more;
        ``False`` after ``timeout``.

        The match alone does not mean the data path is up: on loopback peers, about 1 % of
        fresh sessions lost every put made right after it (0 of 800 with the 0.1 s settle).
        """
        probe = self._session.declare_publisher(keys.episode_key(self.run))
        try:
            deadline = time.monotonic() + timeout
            while not probe.matching_status:
                if time.monotonic() > deadline:
                    return False
                time.sleep(0.01)
        finally:
            probe.undeclare()
        time.sleep(settle)
        return True

    # ------------------------------------------------------------------ episode loop API
    def publish_world(self, world: Mapping[str, Any] | Any, env: int = 0) -> bool:
        """Publish the map of a new episode of ``env`` (see :func:`schema.world_message`)."""
        payload = encode(world_message(world, env), self.encoding)
        self._world.retain(str(env), payload, self._zenoh_encoding)
        return self._push(1, [(keys.world_key(self.run), payload)])

    def due(self, env: int = 0) -> bool:
        """Whether a step of ``env`` published now would pass the rate limit (a loop may skip
        gathering its arrays otherwise)."""
        return not self._period or time.monotonic() >= self._next_time.get(env, 0.0)

    def publish_step(self, t: float, drones: Mapping[str, Any], env: int = 0) -> bool:
        """Publish one step of all robots of ``env``; ``False`` if skipped or dropped.

        ``drones`` maps ``pos``, ``vel``, ``goal`` [N, 3] and ``thrusts`` [N, 4] (required),
        ``gains``/``offsets`` [N, K], ``latents`` [K] or [N, K] and ``collision`` [N]
        (optional) to numpy arrays, torch tensors or lists; ``t`` is the sim time in seconds.
        """
        if self._period:
            if not self.due(env):
                self.stats.decimated += 1
                return False
            self._next_time[env] = time.monotonic() + self._period
        values = _state_values({name: _as_array(value) for name, value in drones.items()})
        n = len(values["pos"])
        while len(self._seq) < n:
            self._seq.append(0)
            self._state_keys.append(keys.state_key(self.run, len(self._state_keys)))
        seqs = self._seq[:n]
        self._seq[:n] = [seq + 1 for seq in seqs]  # advance even when dropped: gaps show
        if self._full(n):  # checked before encoding, to spend nothing on a dropped step
            return False
        payloads = encode_states(float(t), env, range(n), seqs, values, self.encoding)
        return self._push(n, list(zip(self._state_keys, payloads, strict=False)))

    def publish_episode(self, metrics: Mapping[str, Any], env: int = 0,
                        episode: int | None = None) -> bool:
        """Publish the metrics of a finished episode of ``env`` (numbered from 0 if not given)."""
        number = self._episodes.get(env, 0) if episode is None else episode
        self._episodes[env] = number + 1
        payload = encode(episode_message(metrics, env, number), self.encoding)
        return self._push(1, [(keys.episode_key(self.run), payload)])

    def close(self, timeout: float = 5.0) -> None:
        """Send what is queued (waiting at most ``timeout`` s), withdraw the liveliness tokens
        and the publishers (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._pending.append(_STOP)
        self._wake.set()
        self._sender.join(timeout=timeout)
        self._world.close()
        self._config.close()
        release(self, (*self._tokens, *self._publishers.values()),
                session=self._session if self._owns_session else None)

    def __enter__(self) -> TelemetryPublisher:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -------------------------------------------------------------------- sender thread
    def _full(self, count: int) -> bool:
        """Whether the queue is full (then ``count`` messages are counted as dropped)."""
        if self._closed:
            raise RuntimeError("the telemetry publisher is closed")
        if len(self._pending) < self._queue_size:
            return False
        self.stats.dropped += count
        return True

    def _push(self, count: int, messages: list[tuple[str, bytes]]) -> bool:
        """Queue ``messages`` (``count`` of them) for the sender unless the queue is full."""
        if self._full(count):
            return False
        self._pending.append(messages)
        if not self._busy:
            self._wake.set()
        return True

    def _send_forever(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            self._busy = True
            while self._pending:
                messages = self._pending.popleft()
                if messages is _STOP:
                    return
                for key, payload in messages:
                    self._put(key, payload)
                if not self._pending:
                    time.sleep(BATCH_SECONDS)  # let a busy loop queue a batch meanwhile
            self._busy = False
            if self._pending:  # queued between the last check and "not busy"
                self._wake.set()

    def _put(self, key: str, payload: bytes) -> None:
        try:
            publisher = self._publishers.get(key)
            if publisher is None:
                publisher = self._declare(key)
            publisher.put(payload)
            self.stats.published += 1
        except Exception:  # e.g. the session was closed under us: count and go on
            self.stats.errors += 1

    def _declare(self, key: str) -> zenoh.Publisher:
        publisher = self._session.declare_publisher(
            key, encoding=self._zenoh_encoding, congestion_control=self._congestion)
        self._publishers[key] = publisher
        robot = keys.robot_of(key)
        if robot is not None:  # the first state of a robot: it is alive
            alive = keys.alive_key(self.run, robot)
            self._tokens.append(self._session.liveliness().declare_token(alive))
        return publisher


def _as_array(value: Any) -> Any:
    """``value`` itself if it is an array or a tensor, else a numpy array of it."""
    return value if hasattr(value, "shape") else np.asarray(value)


def _state_values(arrays: dict[str, Any]) -> dict[str, Any]:
    """The arrays of one step, checked, with absent edits (k = 0) and collisions filled in."""
    missing = [name for name in VECTORS if name not in arrays]
    if missing:
        raise ValueError(f"publish_step needs {', '.join(missing)}")
    unknown = set(arrays) - {*VECTORS, *EDITS, "collision"}
    if unknown:
        raise ValueError(f"publish_step got unknown fields {sorted(unknown)}")
    pos = arrays["pos"]
    n = pos.shape[0]
    for name, length in VECTORS.items():
        if tuple(arrays[name].shape) != (n, length):
            raise ValueError(f"{name} must have shape ({n}, {length}), "
                             f"got {tuple(arrays[name].shape)}")
    edits = [name for name in EDITS if name in arrays]
    if edits and len(edits) != len(EDITS):
        raise ValueError("gains, offsets and latents must be given together")
    if not edits:  # same array kind as pos, so that torch inputs stay on the torch path
        zeros = pos.new_zeros((n, 0)) if hasattr(pos, "new_zeros") else np.zeros((n, 0))
        arrays.update(gains=zeros, offsets=zeros, latents=[])
        return arrays | {"collision": arrays.get("collision", [False] * n)}
    k = arrays["latents"].shape[-1]
    if tuple(arrays["latents"].shape) not in ((k,), (n, k)):
        raise ValueError(f"latents must have shape ({k},) or ({n}, {k})")
    for name in ("gains", "offsets"):
        if tuple(arrays[name].shape) != (n, k):
            raise ValueError(f"{name} must have shape ({n}, {k}) like the latents, "
                             f"got {tuple(arrays[name].shape)}")
    if "collision" not in arrays:
        arrays["collision"] = [False] * n
    elif tuple(arrays["collision"].shape) != (n,):
        raise ValueError(f"collision must have shape ({n},)")
    return arrays
