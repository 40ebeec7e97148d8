"""A queryable that answers with the latest payloads put on one key."""

from __future__ import annotations

import threading

import zenoh

from clae_sdk.telemetry.drain import close_at_exit, drain, release


class RetainedReplies:
    """Keep the last payload of each slot (e.g. each env) of ``key`` and answer queries.

    Used for ``clae/<run>/config`` and ``clae/<run>/world`` so a viewer that starts late
    still learns the configuration and the map of every env.
    """

    def __init__(self, session: zenoh.Session, key: str):
        self.key = key
        self._lock = threading.Lock()
        self._latest: dict[str, tuple[bytes, zenoh.Encoding]] = {}
        self._queryable = session.declare_queryable(key, zenoh.handlers.FifoChannel(64))
        self._thread = drain(self._queryable, self._answer, f"clae-telemetry-{key}")
        close_at_exit(self)

    def retain(self, slot: str, payload: bytes, encoding: zenoh.Encoding) -> None:
        """Remember ``payload`` as the answer of ``slot``."""
        with self._lock:
            self._latest[slot] = (payload, encoding)

    def _answer(self, query: zenoh.Query) -> None:
        with query:
            with self._lock:
                answers = list(self._latest.values())
            for payload, encoding in answers:
                query.reply(self.key, payload, encoding=encoding)

    def close(self) -> None:
        """Stop answering."""
        release(self, (self._queryable,), (self._thread,), join_timeout=1.0)
