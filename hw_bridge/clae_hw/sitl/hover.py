"""``HoverModel``: the simplest world for a software Crazyflie (tests, ``clae hw sim``).

No physics: the high-level commander moves the drone along straight lines at constant
speed (takeoff, land, go_to; duration 0 jumps), ``stop`` freezes it where it is. Params
live in a dict (the TOC's firmware defaults), the app's log variables in another that a test
or caller fills with ``set_log``; everything received is kept in ``commands`` and
``appchannel`` for inspection.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Mapping

from clae_hw.commands import Command, GoTo, Land, Stop, Takeoff


class HoverModel:
    """A ``DroneModel`` that flies straight segments on high-level commands."""

    def __init__(self, params: Mapping[str, float] | None = None,
                 start: tuple[float, float, float] = (0.0, 0.0, 0.0), yaw_deg: float = 0.0,
                 vbat: float = 4.0, clock: Callable[[], float] = time.monotonic) -> None:
        self._lock = threading.Lock()
        self._clock = clock
        self._t0 = clock()
        self.params: dict[str, float] = dict(params or {})
        self.logs: dict[str, float] = {"pm.vbat": vbat}
        self.commands: list[Command] = []
        self.appchannel: list[bytes] = []
        self.flying = False
        now = self._now()
        # a segment: from (t0, p0, yaw0) to (t1, p1, yaw1)
        self._seg = (now, tuple(start), yaw_deg, now, tuple(start), yaw_deg)
        self._cache: tuple[int, dict[str, float]] | None = None

    def _now(self) -> float:
        return self._clock() - self._t0

    # ------------------------------------------------------------------ DroneModel

    def clock_ms(self) -> int:
        """Milliseconds since the model was made."""
        return int(self._now() * 1000.0)

    def log_value(self, name: str) -> float:
        """The state estimate from the current segment, else ``logs[name]`` (0 if unset)."""
        if name.startswith("stateEstimate."):
            return self.state().get(name[len("stateEstimate."):], 0.0)
        with self._lock:
            return self.logs.get(name, 0.0)

    def get_param(self, name: str) -> float:
        """``params[name]`` (KeyError if the TOC has no such param)."""
        with self._lock:
            return self.params[name]

    def set_param(self, name: str, value: float) -> None:
        """Store ``params[name] = value``."""
        with self._lock:
            self.params[name] = value

    def on_command(self, command: Command) -> None:
        """Record it; takeoff / land / go_to start a segment, stop freezes."""
        with self._lock:
            self.commands.append(command)
            now = self._now()
            pos, yaw = self._position(now)
            if isinstance(command, Takeoff | Land):
                target = (pos[0], pos[1], command.height)
                new_yaw = yaw if command.use_current_yaw else math.degrees(command.yaw)
                self._start(now, pos, yaw, target, new_yaw, command.duration)
                self.flying = isinstance(command, Takeoff)
            elif isinstance(command, GoTo):
                target = (command.x, command.y, command.z)
                new_yaw = math.degrees(command.yaw)
                if command.relative:
                    target = tuple(p + d for p, d in zip(pos, target, strict=True))
                    new_yaw += yaw
                self._start(now, pos, yaw, target, new_yaw, command.duration)
            elif isinstance(command, Stop):
                self._start(now, pos, yaw, pos, yaw, 0.0)
                self.flying = False
            self._cache = None

    def on_appchannel(self, data: bytes) -> None:
        """Record it."""
        with self._lock:
            self.appchannel.append(bytes(data))

    # ------------------------------------------------------------------ helpers

    def set_log(self, name: str, value: float) -> None:
        """Set a log variable the model does not compute (``claeEdit.p0``, ...)."""
        with self._lock:
            self.logs[name] = value

    def _start(self, now: float, pos: tuple, yaw: float, target: tuple, new_yaw: float,
               duration: float) -> None:
        duration = max(float(duration), 0.0)
        self._seg = (now, tuple(pos), yaw, now + duration, tuple(target), new_yaw)

    def _position(self, t: float) -> tuple[tuple[float, ...], float]:
        t0, p0, y0, t1, p1, y1 = self._seg
        u = 1.0 if t1 <= t0 else min(max((t - t0) / (t1 - t0), 0.0), 1.0)
        return tuple(a + u * (b - a) for a, b in zip(p0, p1, strict=True)), y0 + u * (y1 - y0)

    def _velocity(self, t: float) -> tuple[float, ...]:
        t0, p0, _, t1, p1, _ = self._seg
        moving = t0 <= t < t1
        return tuple((b - a) / (t1 - t0) if moving else 0.0 for a, b in zip(p0, p1, strict=True))

    def state(self) -> dict[str, float]:
        """``x y z vx vy vz roll pitch yaw`` now (m, m/s, degrees)."""
        ms = self.clock_ms()
        with self._lock:
            if self._cache is not None and self._cache[0] == ms:
                return self._cache[1]
            t = ms / 1000.0
            pos, yaw = self._position(t)
            vel = self._velocity(t)
            state = {"x": pos[0], "y": pos[1], "z": pos[2], "vx": vel[0], "vy": vel[1],
                     "vz": vel[2], "roll": 0.0, "pitch": 0.0, "yaw": yaw}
            self._cache = (ms, state)
            return state
