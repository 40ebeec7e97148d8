"""The ground station's heartbeat: an app-channel packet ``[5]`` to every drone every 0.1 s
while the bridge flies them.

The firmware app's ground-link watchdog (``firmware/app/src/clae_app_link.c``) lands a
drone on its own once heartbeats have stopped for ``clae.linkTmo`` ms (1 s by default):
a bridge that dies mid-flight leaves no drone flying. ``HEARTBEAT`` is the app's
``CLAE_APP_HEARTBEAT`` (``clae_app.h``).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from types import TracebackType
from typing import Any

HEARTBEAT = 5
PERIOD = 0.1


class Heartbeat:
    """Sends ``[HEARTBEAT]`` to each drone (objects with a cflib ``cf``) every ``period`` s
    on a thread of its own, from ``start()`` (or ``with``) to ``stop()``."""

    def __init__(self, drones: Sequence[Any], period: float = PERIOD) -> None:
        self.drones = list(drones)
        self.period = period
        self.sent = 0
        self._halt = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="clae-hw:heartbeat")

    def _run(self) -> None:
        packet = bytes([HEARTBEAT])
        while not self._halt.is_set():
            for drone in self.drones:
                try:
                    drone.cf.appchannel.send_packet(packet)
                    self.sent += 1
                except Exception:  # a closed link: the others still get theirs
                    pass
            self._halt.wait(self.period)

    def start(self) -> Heartbeat:
        """Start sending."""
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop sending (the drones' watchdogs then land them after ``clae.linkTmo``)."""
        self._halt.set()
        if self._thread.is_alive():
            self._thread.join(1.0)

    def __enter__(self) -> Heartbeat:
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()
