"""Connections to every drone of a swarm: cflib's ``Swarm`` with a ``CachedCfFactory``
(TOCs cached on disk), each connection under a timeout and retried.

Over UDP a lost reply during the connection makes cflib's ``open_link`` wait forever; the
bridge stops waiting after ``connect_timeout`` (cflib's ``connection_failed`` signal ends
the wait inside cflib) and tries again, ``attempts`` times. cflib's ``close_link`` sends a
zero-thrust setpoint first: never close the link of a flying drone (``Flight`` lands first).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, TypeVar

from cflib.crazyflie.swarm import CachedCfFactory, Swarm

from clae_hw.bridge.errors import BridgeError, LinkTimeout
from clae_hw.bridge.params import ParamIO
from clae_hw.bridge.state import DroneState
from clae_hw.bridge.watchdog import Outcome, parallel

T = TypeVar("T")


def default_cache() -> Path:
    """Where cflib's TOC cache goes: ``$CLAE_HW_CACHE`` or ``~/.cache/clae/cflib-toc``."""
    env = os.environ.get("CLAE_HW_CACHE")
    if env:
        return Path(env)
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return base / "clae" / "cflib-toc"


def init_drivers() -> None:
    """cflib's link drivers, once per process."""
    import cflib.crtp

    if not cflib.crtp.CLASSES:
        cflib.crtp.init_drivers()


@dataclass(eq=False)
class Drone:
    """One connected Crazyflie: its index (telemetry ``cf<i>``), cflib objects, state."""

    index: int
    uri: str
    scf: Any
    state: DroneState = field(default_factory=DroneState)
    params: ParamIO | None = None
    logs: Any = None
    lost_reason: str | None = None   # cflib reported the connection lost

    @property
    def cf(self) -> Any:
        """The cflib ``Crazyflie``."""
        return self.scf.cf

    @property
    def label(self) -> str:
        """``cf3 (udp://127.0.0.1:19853)``."""
        return f"cf{self.index} ({self.uri})"


class SwarmLink:
    """Open links to ``uris`` (drone ``i`` is ``uris[i]``) with cached TOCs.

    ``with SwarmLink(uris) as link: ...`` opens every link (``BridgeError`` naming each
    drone that did not connect, after closing the others) and closes them all at the end.
    """

    def __init__(self, uris: list[str], cache: Path | str | None = None, *,
                 connect_timeout: float = 10.0, attempts: int = 2,
                 param_timeout: float = 0.25, log: Callable[[str], None] = print) -> None:
        if len(set(uris)) != len(uris):
            raise BridgeError(f"the same URI is given twice: {uris}")
        if not uris:
            raise BridgeError("no drones: give URIs or a swarm file")
        init_drivers()
        self.cache = Path(cache) if cache is not None else default_cache()
        self.cache.mkdir(parents=True, exist_ok=True)
        self.connect_timeout = connect_timeout
        self.attempts = attempts
        self.param_timeout = param_timeout
        self.log = log
        self.swarm = Swarm(uris, factory=CachedCfFactory(rw_cache=str(self.cache)))
        scfs: dict[str, Any] = {}
        self.swarm.sequential(lambda scf, uri: scfs.__setitem__(uri, scf),
                              args_dict={uri: [uri] for uri in uris})
        self.drones = [Drone(i, uri, scfs[uri]) for i, uri in enumerate(uris)]
        self._open: set[int] = set()

    # ------------------------------------------------------------------ connect
    def open(self) -> None:
        """Connect every drone in parallel (through ``Swarm.parallel_safe``)."""
        failures: dict[str, str] = {}
        lock = threading.Lock()

        def connect(scf: Any, drone: Drone) -> None:
            try:
                self._connect(drone)
            except Exception as exc:  # collected, reported together
                with lock:
                    failures[drone.label] = str(exc)

        self.swarm.parallel_safe(connect, args_dict={d.uri: [d] for d in self.drones})
        if failures:
            self.close()
            listed = "; ".join(f"{label}: {why}" for label, why in failures.items())
            raise BridgeError(f"{len(failures)} of {len(self.drones)} drone(s) did not connect: "
                              f"{listed}")

    def _connect(self, drone: Drone) -> None:
        last = ""
        for attempt in range(1, self.attempts + 1):
            done = threading.Event()
            box: dict[str, Any] = {}

            def target(box: dict[str, Any] = box, done: threading.Event = done) -> None:
                try:
                    drone.scf.open_link()
                except Exception as exc:  # reported below
                    box["error"] = exc
                finally:
                    done.set()

            threading.Thread(target=target, daemon=True, name=f"clae-hw:open:{drone.uri}").start()
            if done.wait(self.connect_timeout) and "error" not in box:
                self._opened(drone)
                return
            if not done.is_set():  # cflib waits forever: end its wait the way cflib would
                drone.cf.connection_failed.call(drone.uri, "no answer within "
                                                           f"{self.connect_timeout:g} s")
                done.wait(3.0)
                last = f"no answer within {self.connect_timeout:g} s"
            else:
                last = str(box["error"]) or type(box["error"]).__name__
            if attempt < self.attempts:
                self.log(f"{drone.label}: connect attempt {attempt} failed ({last}); retrying")
        raise LinkTimeout(last)

    def _opened(self, drone: Drone) -> None:
        drone.params = ParamIO(drone.cf, drone.label, timeout=self.param_timeout)
        drone.lost_reason = None

        def lost(uri: str, message: str) -> None:
            drone.lost_reason = message or "connection lost"

        drone.cf.connection_lost.add_callback(lost)
        self._open.add(drone.index)

    # ------------------------------------------------------------------ helpers
    def each(self, fn: Callable[[Drone], T], timeout: float, what: str,
             drones: list[Drone] | None = None) -> dict[Drone, Outcome[T]]:
        """``fn(drone)`` for every (given) drone in parallel, bounded by ``timeout``."""
        return parallel(self.drones if drones is None else drones, fn, timeout, what)

    def require(self, outcomes: dict[Drone, Outcome[T]], what: str) -> dict[Drone, T]:
        """The values, or one ``BridgeError`` naming every drone that failed."""
        failed = {d: o.error for d, o in outcomes.items() if not o.ok}
        if failed:
            listed = "; ".join(f"{d.label}: {e}" for d, e in failed.items())
            raise BridgeError(f"{what} failed on {len(failed)} drone(s): {listed}")
        return {d: o.value for d, o in outcomes.items()}  # type: ignore[misc]

    # ------------------------------------------------------------------ close
    def close(self, timeout: float = 5.0) -> None:
        """Close every open link (in parallel; best effort)."""
        opened = [d for d in self.drones if d.index in self._open]
        for drone in opened:
            if drone.logs is not None:
                drone.logs.stop()
            if drone.params is not None:
                drone.params.close()

        def close(drone: Drone) -> None:
            drone.scf.close_link()

        self.each(close, timeout, "close_link", opened)
        self._open.clear()

    def __enter__(self) -> SwarmLink:
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
