"""Obstacles and cameras, uploaded over the CRTP app channel as the firmware app reads them
(``firmware/app/src/clae_app_obstacles.c``), and confirmed by the counts it logs.

Obstacles: ``[1, first, total, n, x0, y0, ...]``, up to 3 float32 pairs a packet (the list
applies when ``first + n == total``), ``[2]`` clears. Cameras: ``[3, first, total, n, x,
y, fx, fy]``, one row a packet, ``[4]`` clears. The app logs how many of each it uses
(``claeCtl.obstacles`` / ``claeCtl.cameras``); the bridge sends each list twice (a packet
lost in the middle of the first pass leaves a stale row) and resends until the logged
counts match. The counts cannot show a wrong row: see hw_bridge/README.md.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Sequence
from typing import Any

from clae_hw.bridge.errors import LinkTimeout
from clae_hw.bridge.state import DroneState

OBSTACLES_SET, OBSTACLES_CLEAR, CAMERAS_SET, CAMERAS_CLEAR = 1, 2, 3, 4
OBSTACLES_PER_PACKET, CAMERAS_PER_PACKET = 3, 1
CONTROL_BLOCK = "control"


def obstacle_packets(xy: Sequence[Sequence[float]]) -> list[bytes]:
    """The app-channel packets of an obstacle list (``[2]`` for none)."""
    total = len(xy)
    if total == 0:
        return [bytes((OBSTACLES_CLEAR,))]
    out = []
    for first in range(0, total, OBSTACLES_PER_PACKET):
        rows = xy[first:first + OBSTACLES_PER_PACKET]
        out.append(bytes((OBSTACLES_SET, first, total, len(rows))) +
                   b"".join(struct.pack("<ff", float(x), float(y)) for x, y in rows))
    return out


def camera_packets(rows: Sequence[Sequence[float]]) -> list[bytes]:
    """The app-channel packets of a camera list (``[4]`` for none)."""
    total = len(rows)
    if total == 0:
        return [bytes((CAMERAS_CLEAR,))]
    return [bytes((CAMERAS_SET, first, total, 1)) + struct.pack("<ffff", *map(float, row))
            for first, row in enumerate(rows)]


def upload_world(cf: Any, state: DroneState, label: str, obstacles: Sequence, cameras: Sequence,
                 count_names: tuple[str, str], *, passes: int = 2, rounds: int = 4,
                 wait: float = 0.6) -> int:
    """Send both lists (``passes`` times each) until the drone's logged counts
    (``count_names``: obstacles, cameras; from its running control block) match, at most
    ``rounds`` times; the number of rounds it took, or ``LinkTimeout``."""
    packets = obstacle_packets(obstacles) + camera_packets(cameras)
    expected = (len(obstacles), len(cameras))
    seen: tuple[float, float] | None = None
    for round_number in range(1, rounds + 1):
        for _ in range(passes):
            for packet in packets:
                cf.appchannel.send_packet(packet)
        sent = state.now()
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline:
            if state.received_since(CONTROL_BLOCK, sent + 0.02):
                values = state.view().values
                seen = (values.get(count_names[0], -1), values.get(count_names[1], -1))
                if seen == expected:
                    return round_number
            time.sleep(0.02)
    raise LinkTimeout(f"{label}: the app reports {seen} obstacles/cameras after {rounds} "
                      f"uploads, expected {expected}" if seen is not None else
                      f"{label}: no control log data to confirm the obstacle/camera upload")
