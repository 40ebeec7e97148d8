"""The latest known state of a swarm, with the derived quantities viewers show."""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from clae_sdk.telemetry.subscriber import TelemetryMessage

#: s: a robot is ``alive`` while its last state record arrived at most this long ago (and
#: its liveliness token was not withdrawn after it)
ALIVE_WINDOW = 2.0
#: s: a robot's ``rate`` is measured over the records received in this last window
RATE_WINDOW = 2.0


def edit_magnitude(gains: Sequence[float], offsets: Sequence[float]) -> float:
    """How far an affine edit is from "no edit": ``sqrt(sum (m_j - 1)^2 + c_j^2)``."""
    return math.sqrt(sum((m - 1.0) ** 2 for m in gains) + sum(c * c for c in offsets))


def norm(vector: Sequence[float]) -> float:
    """Euclidean norm of a short vector."""
    return math.sqrt(sum(x * x for x in vector))


class RateMeter:
    """Events per second over a sliding window (or since the first event, if more recent)."""

    def __init__(self, window: float = 2.0):
        self.window = window
        self._times: deque[float] = deque()
        self._first: float | None = None

    def tick(self, now: float) -> None:
        self._first = now if self._first is None else self._first
        self._times.append(now)
        self._trim(now)

    def rate(self, now: float) -> float:
        self._trim(now)
        if self._first is None:
            return 0.0
        return len(self._times) / max(min(self.window, now - self._first), 0.1)

    def _trim(self, now: float) -> None:
        while self._times and self._times[0] < now - self.window:
            self._times.popleft()


class StepRate:
    """Records per second of one robot, from its step counter: over the records received
    in the last ``window`` seconds, ``(seq_last - seq_first) / (received_last -
    received_first)``. Lost records still count (their ``seq`` was used), and a burst that
    arrives late changes nothing but the span's ends. 0 with fewer than two records in the
    window; a ``seq`` that goes back (a new publisher) starts again."""

    def __init__(self, window: float = RATE_WINDOW):
        self.window = window
        self._records: deque[tuple[float, int]] = deque()

    def tick(self, received: float, seq: int) -> None:
        if self._records and seq <= self._records[-1][1]:
            self._records.clear()
        self._records.append((received, seq))
        self._trim(received)

    def rate(self, now: float) -> float:
        self._trim(now)
        if len(self._records) < 2:
            return 0.0
        (first, seq0), (last, seq1) = self._records[0], self._records[-1]
        return (seq1 - seq0) / (last - first) if last > first else 0.0

    def _trim(self, now: float) -> None:
        while self._records and self._records[0][0] < now - self.window:
            self._records.popleft()


@dataclass
class RobotView:
    """What a viewer shows for one robot of one env of one run."""

    run: str
    env: int
    robot: int
    t: float = 0.0
    pos: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    vel: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    goal: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    speed: float = 0.0
    goal_distance: float = 0.0
    edit: float = 0.0
    collision: bool = False
    collisions: int = 0
    withdrawn: bool = False   # the liveliness token went away after the last record
    received: float = -math.inf
    seq: int = -1
    lost: int = 0
    rate: StepRate = field(default_factory=StepRate, repr=False)

    def alive(self, now: float, window: float = ALIVE_WINDOW) -> bool:
        """A record arrived in the last ``window`` s and the token was not withdrawn since."""
        return not self.withdrawn and now - self.received <= window

    def to_json(self, now: float, alive_window: float = ALIVE_WINDOW) -> dict[str, Any]:
        keys = ("run", "env", "robot", "t", "pos", "vel", "goal", "speed", "goal_distance", "edit",
                "collision", "collisions", "seq", "lost")
        return {**{k: getattr(self, k) for k in keys}, "alive": self.alive(now, alive_window),
                "age": now - self.received, "rate": self.rate.rate(now)}


class SwarmSnapshot:
    """Fold telemetry messages into the latest state per robot (thread-safe).

    Feed it with ``sub.on_message(snapshot.update)``. ``lost`` counts gaps in a robot's
    sequence numbers; ``collisions`` counts rising edges of its collision flag. A robot is
    ``alive`` while a record of it arrived in the last ``alive_window`` s (and no liveliness
    withdrawal came after it); its ``rate`` is :class:`StepRate` over ``window`` s; ``age``
    is the time since its last record. Times are the messages' ``received`` (unix time).
    """

    def __init__(self, window: float = RATE_WINDOW, alive_window: float = ALIVE_WINDOW):
        self.window = window
        self.alive_window = alive_window
        self.robots: dict[tuple[str, int, int], RobotView] = {}
        self.worlds: dict[tuple[str, int], dict[str, Any]] = {}
        self.episodes: dict[tuple[str, int], dict[str, Any]] = {}
        self.configs: dict[str, dict[str, Any]] = {}
        self.alive: dict[tuple[str, int], bool] = {}
        self.rates: dict[str, RateMeter] = {}
        self._lock = threading.Lock()

    def update(self, msg: TelemetryMessage) -> None:
        """Take one message into account."""
        with self._lock:
            self.rates.setdefault(msg.kind, RateMeter(self.window)).tick(msg.received)
            p = msg.payload
            if msg.kind == "state":
                self._update_robot(msg.run, p, msg.received)
            elif msg.kind == "world":
                self.worlds[(msg.run, p.get("env", 0))] = p
            elif msg.kind == "episode":
                self.episodes[(msg.run, p.get("env", 0))] = p
            elif msg.kind == "config":
                self.configs[msg.run] = p.get("config", {})
            elif msg.kind == "alive" and msg.robot is not None:
                self.alive[(msg.run, msg.robot)] = p["alive"]
                if not p["alive"]:  # the publisher went away: gone until a new record
                    for view in self.robots.values():
                        if (view.run, view.robot) == (msg.run, msg.robot):
                            view.withdrawn = True

    def _update_robot(self, run: str, p: dict[str, Any], received: float) -> None:
        key = (run, p["env"], p["robot"])
        view = self.robots.get(key)
        if view is None:
            view = self.robots[key] = RobotView(run, p["env"], p["robot"],
                                                rate=StepRate(self.window))
        if view.seq >= 0 and p["seq"] > view.seq + 1:
            view.lost += p["seq"] - view.seq - 1
        if p["collision"] and not view.collision:
            view.collisions += 1
        view.t, view.pos, view.vel, view.goal = p["t"], p["pos"], p["vel"], p["goal"]
        view.seq, view.collision = p["seq"], p["collision"]
        view.speed = norm(p["vel"])
        view.goal_distance = norm([a - b for a, b in zip(p["pos"], p["goal"], strict=True)])
        view.edit = edit_magnitude(p["gains"], p["offsets"])
        view.withdrawn, view.received = False, received
        view.rate.tick(received, p["seq"])

    def view(self, env: int | None = None, now: float | None = None) -> dict[str, Any]:
        """A JSON-ready picture: robots (of ``env`` if given), worlds, rates, episodes."""
        now = time.time() if now is None else now
        with self._lock:
            robots = [v.to_json(now, self.alive_window) for _, v in sorted(self.robots.items())
                      if env is None or v.env == env]
            worlds = [w | {"run": run} for (run, e), w in sorted(self.worlds.items())
                      if env is None or e == env]
            episodes = [m | {"run": run} for (run, e), m in sorted(self.episodes.items())
                        if env is None or e == env]
            rates = {kind: meter.rate(now) for kind, meter in sorted(self.rates.items())}
        return {"time": now, "robots": robots, "worlds": worlds, "episodes": episodes,
                "rates": rates}
