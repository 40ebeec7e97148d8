"""The emergency stop through cflib: ``stop_drones`` over connected links (``clae hw fly``'s
second Ctrl-C), ``stop_uris`` from a fresh process for the links that ``clae hw stop``
(``clae_hw.estop``, standard library only, for ``udp://`` and ``radio://``) hands to cflib.

Each drone gets, in its own thread, a few rounds of ``commands.emergency_stop`` (the
packets of ``clae_hw.estop.stop_packets``: the supervisor's emergency stop, CLAE off by
name, high-level ``stop()``, the stop setpoint, notify-setpoint-stop and a disarm request);
none of these is answered, so they are repeated.
``stop_uris`` opens a link without waiting for the connection (cflib's ``open_link``
returns once the link driver is up, before any TOC), so drones whose link is down cost
nothing and hold nobody up; it says only whether the rounds were sent, not whether they
arrived.
"""

from __future__ import annotations

import time
from typing import Any

from clae_hw.bridge.commands import emergency_stop
from clae_hw.bridge.watchdog import parallel

ROUNDS = 3
INTERVAL = 0.05


def _rounds(cf: Any, enable: tuple[str, int] | None, rounds: int, interval: float) -> int:
    sent = 0
    for i in range(rounds):
        if cf.link is None:
            break
        emergency_stop(cf, enable)
        sent += 1
        if i + 1 < rounds:
            time.sleep(interval)
    return sent


def stop_drones(cfs: list[Any], enable: tuple[str, int] | str | None, *, rounds: int = ROUNDS,
                interval: float = INTERVAL, timeout: float = 2.0) -> dict[int, str | None]:
    """Stop connected ``Crazyflie`` objects in parallel; ``{i: None or why not}``. ``enable``
    is the CLAE enable param (name and type key; a bare name is taken as uint8)."""
    if isinstance(enable, str):
        enable = (enable, 0x08)
    outcomes = parallel(list(range(len(cfs))),
                        lambda i: _rounds(cfs[i], enable, rounds, interval), timeout, "stop")
    return {i: None if o.ok and o.value else (str(o.error) if o.error else "link closed")
            for i, o in outcomes.items()}


def stop_uris(uris: list[str], enable: tuple[str, int] | None, *, rounds: int = ROUNDS,
              interval: float = INTERVAL, timeout: float = 5.0,
              cache: str | None = None) -> dict[str, str | None]:
    """Open a link to each URI (not waiting for it to connect), send the stop rounds, close;
    all in parallel. ``{uri: None if sent, else why not}``. ``cache``: cflib's TOC cache
    (the connection it starts in the background may fetch TOCs meanwhile)."""
    from cflib.crazyflie import Crazyflie

    from clae_hw.bridge.link import default_cache, init_drivers

    init_drivers()
    if cache is None:
        try:
            default_cache().mkdir(parents=True, exist_ok=True)
            cache = str(default_cache())
        except OSError:  # never let a cache stand in the way of a stop
            cache = None

    def one(uri: str) -> int:
        cf = Crazyflie(rw_cache=cache)
        try:
            cf.open_link(uri)
            if cf.link is None:
                raise RuntimeError("no link driver for this URI (no Crazyradio?)")
            return _rounds(cf, enable, rounds, interval)
        finally:
            cf.close_link()

    outcomes = parallel(uris, one, timeout, "stop")
    return {uri: None if o.ok and o.value else (str(o.error) if o.error else "nothing sent")
            for uri, o in outcomes.items()}
