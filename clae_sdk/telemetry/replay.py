"""Republishing a recording with its recorded timing (optionally scaled)."""

from __future__ import annotations

import time
from collections.abc import Iterable

import zenoh

from clae_sdk.telemetry import keys
from clae_sdk.telemetry.publisher import zenoh_encoding
from clae_sdk.telemetry.retained import RetainedReplies
from clae_sdk.telemetry.schema import encode
from clae_sdk.telemetry.subscriber import TelemetryMessage


def replay(session: zenoh.Session, messages: Iterable[TelemetryMessage], *, speed: float = 1.0,
           run: str | None = None, delay: float = 0.5) -> int:
    """Publish ``messages`` again in order; returns how many were published.

    Message ``i`` goes out ``(received_i - received_0) / speed`` seconds after the first
    (``speed=0``: as fast as possible), re-encoded in the encoding it was recorded in, on
    its recorded key (with the run renamed to ``run`` if given). Config and world messages
    are also answered to queries while the replay lasts. ``delay``: seconds to wait first,
    so that subscribers on freshly linked peers are known.
    """
    if speed < 0:
        raise ValueError(f"speed must be >= 0, got {speed}")
    if run is not None:
        keys.check_run(run)
    publishers: dict[str, zenoh.Publisher] = {}
    retained: dict[str, RetainedReplies] = {}
    time.sleep(delay)
    start = time.monotonic()
    first = None
    count = 0
    try:
        for msg in messages:
            first = msg.received if first is None else first
            if speed > 0:
                wait = start + (msg.received - first) / speed - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
            key = _rename(msg.key, run)
            encoding = zenoh_encoding(msg.payload["enc"])
            payload = encode(msg.payload, msg.payload["enc"])
            if msg.kind in ("world", "config"):
                if key not in retained:
                    retained[key] = RetainedReplies(session, key)
                retained[key].retain(str(msg.payload.get("env", 0)), payload, encoding)
            if key not in publishers:
                publishers[key] = session.declare_publisher(
                    key, encoding=encoding, congestion_control=zenoh.CongestionControl.BLOCK)
            publishers[key].put(payload, encoding=encoding)
            count += 1
    finally:
        for answerer in retained.values():
            answerer.close()
        for publisher in publishers.values():
            publisher.undeclare()
    return count


def _rename(key: str, run: str | None) -> str:
    if run is None:
        return key
    prefix, _, rest = key.split("/", 2)
    return f"{prefix}/{run}/{rest}"
