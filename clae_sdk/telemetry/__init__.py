"""Live swarm telemetry over zenoh: publish from episode loops, watch, record, replay, serve.

Key layout and payload schema: see :mod:`clae_sdk.telemetry.keys`,
:mod:`clae_sdk.telemetry.schema` and ``docs/telemetry.md``.
"""

from clae_sdk.telemetry.options import TelemetryOptions, build_publisher, with_telemetry_options
from clae_sdk.telemetry.publisher import PublisherStats, TelemetryPublisher
from clae_sdk.telemetry.recorder import TelemetryRecorder, read_recording
from clae_sdk.telemetry.replay import replay
from clae_sdk.telemetry.schema import SCHEMA_VERSION, SchemaError, decode, encode
from clae_sdk.telemetry.session import ZenohOptions, listening_endpoints, loopback_options
from clae_sdk.telemetry.snapshot import SwarmSnapshot
from clae_sdk.telemetry.subscriber import SubscriberStats, TelemetryMessage, TelemetrySubscriber

__all__ = [
    "SCHEMA_VERSION", "PublisherStats", "SchemaError", "SubscriberStats", "SwarmSnapshot",
    "TelemetryMessage", "TelemetryOptions", "TelemetryPublisher", "TelemetryRecorder",
    "TelemetrySubscriber", "ZenohOptions", "build_publisher", "decode", "encode",
    "listening_endpoints", "loopback_options", "read_recording", "replay",
    "with_telemetry_options",
]
