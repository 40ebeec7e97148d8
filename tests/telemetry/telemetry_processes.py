"""Subprocess entry points for the cross-process tests: ``python telemetry_processes.py ...``.

``subscribe COUNT``: listen on a free loopback port (printed on stderr), receive COUNT state
messages (iterator and a callback), print per-robot sequence numbers as JSON, and return
*without closing anything*: the process must still exit by itself.
``publish ENDPOINT STEPS ENCODING``: connect, publish STEPS steps of 8 robots, close.
"""

from __future__ import annotations

import json
import sys

from telemetry_helpers import publish_stream

from clae_sdk.telemetry import (
    TelemetryPublisher,
    TelemetrySubscriber,
    listening_endpoints,
    loopback_options,
)


def subscribe(count: int) -> None:
    sub = TelemetrySubscriber.open(loopback_options(listen=["tcp/127.0.0.1:0"]))
    print(f"zenoh: listening on {listening_endpoints(sub.session)[0]}", file=sys.stderr,
          flush=True)
    called = []
    sub.on_state(lambda msg: called.append(1))
    seqs: dict[str, list[int]] = {}
    for msg in sub.messages(timeout=10.0):
        if msg.kind == "state":
            seqs.setdefault(msg.key, []).append(msg.payload["seq"])
            if sum(map(len, seqs.values())) >= count:
                break
    print(json.dumps({"seqs": seqs, "callbacks": len(called), "invalid": sub.stats.invalid}))


def publish(endpoint: str, steps: int, encoding: str) -> None:
    with TelemetryPublisher.open(loopback_options(connect=[endpoint]), "proc",
                                 encoding=encoding) as pub:
        if not pub.wait_for_subscribers(10.0):
            sys.exit("no subscriber")
        publish_stream(pub, steps)
    print(json.dumps({"published": pub.stats.published, "dropped": pub.stats.dropped}))


if __name__ == "__main__":
    if sys.argv[1] == "subscribe":
        subscribe(int(sys.argv[2]))
    else:
        publish(sys.argv[2], int(sys.argv[3]), sys.argv[4])
