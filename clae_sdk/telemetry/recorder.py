"""Recording telemetry to an append-only JSON-lines file, and reading it back.

One line per message: ``{"key": ..., "received": <unix time>, "payload": {...}}`` where
``payload`` is the decoded message (its ``enc`` field says how it travelled). Every line is
written and flushed to the OS on its own, so killing the recorder (even with SIGKILL)
loses at most the messages still in flight; a reader drops a final partial line.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from pathlib import Path

from clae_sdk.errors import ClaeError
from clae_sdk.telemetry.subscriber import TelemetryMessage

RECORDED_KINDS = ("state", "episode", "world", "config")


class TelemetryRecorder:
    """Append messages to ``path`` (created if missing); use as ``sub.on_message(rec.write)``.

    Liveliness changes (kind ``alive``) are not recorded.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        try:
            self._file = self.path.open("a", encoding="utf-8", buffering=1)  # line-buffered
        except OSError as exc:
            raise ClaeError(f"--out {self.path}: cannot write ({exc.strerror})") from None
        self._lock = threading.Lock()
        self.count = 0

    def write(self, msg: TelemetryMessage) -> None:
        """Append one message as one flushed line."""
        if msg.kind not in RECORDED_KINDS:
            return
        line = json.dumps({"key": msg.key, "received": msg.received, "payload": msg.payload},
                          separators=(",", ":"))
        with self._lock:
            if not self._file.closed:
                self._file.write(line + "\n")
                self.count += 1

    def close(self) -> None:
        """Flush and close the file."""
        with self._lock:
            self._file.close()

    def __enter__(self) -> TelemetryRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_recording(path: str | Path) -> Iterator[TelemetryMessage]:
    """The messages of a recording in file order; a final line cut short is skipped.

    ``ClaeError`` names the file and line of any complete line that is not a record.
    """
    path = Path(path)
    try:
        handle = path.open("r", encoding="utf-8", errors="replace")
    except OSError as exc:
        raise ClaeError(f"{path}: cannot read the recording ({exc.strerror})") from None
    with handle:
        for number, line in enumerate(handle, start=1):
            if not line.endswith("\n"):
                return  # the recorder was stopped in the middle of this line
            try:
                record = json.loads(line)
                yield TelemetryMessage(record["key"], record["payload"]["kind"],
                                       record["payload"], float(record["received"]))
            except (ValueError, KeyError, TypeError):
                raise ClaeError(f"{path}:{number}: not a telemetry record") from None
