"""The safety policy: when a drone is excluded from the run and landed.

Checked every 10 ms for every drone that flies:

* **link lost**: its newest state-estimate packet is older than ``max_age`` (0.5 s) of the
  drone's time, or cflib reported the connection lost. cflib itself reports nothing for a
  link that merely goes quiet, so the age of the data is the bridge's only sign. The drone
  is landed and excluded; the others hold (keep flying the run) or, with ``on_link_loss =
  "land"``, land;
* **bad estimate**: a non-finite value in its state estimate, or a stale one: packets keep
  coming but the drone's timestamp has not advanced for ``stale_after`` s of its time.
  That drone is landed and excluded; the others hold.

Both limits are in the drone's time: wall seconds times the rate its clock ran at over the
last seconds of data (``StateView.rate``, at most 1: a real Crazyflie's clock runs at wall
speed, so there nothing changes; a software swarm on a loaded machine is given longer).
The wall-clock backstop: a limit passes in any case after ``limit / BACKSTOP_RATE`` wall
seconds (a drone whose clock seemed to crawl before it went quiet).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from clae_hw.bridge.errors import BridgeError
from clae_hw.bridge.names import STATE
from clae_hw.bridge.state import StateView

ON_LINK_LOSS = ("hold", "land")
LINK_TIMEOUT = 0.5
"""seconds without fresh data, or with a stopped drone clock, before a link counts as lost"""
LINK, ESTIMATE = "link", "estimate"
BACKSTOP_RATE = 0.2
"""a limit in drone time passes after limit / BACKSTOP_RATE wall seconds in any case"""


@dataclass(frozen=True)
class SafetyPolicy:
    """Limits of the checks and what the others do when one drone's link is lost."""

    max_age: float = LINK_TIMEOUT
    stale_after: float = LINK_TIMEOUT
    on_link_loss: str = "hold"
    land_repeat: float = 0.25   # a landing drone's commands are repeated this often

    def __post_init__(self) -> None:
        if self.on_link_loss not in ON_LINK_LOSS:
            raise BridgeError(f"--on-link-loss {self.on_link_loss!r}: use one of "
                              f"{', '.join(ON_LINK_LOSS)}")
        if self.max_age <= 0 or self.stale_after <= 0 or self.land_repeat <= 0:
            raise BridgeError("safety limits must be > 0")


def assess(view: StateView, policy: SafetyPolicy,
           lost_reason: str | None = None) -> tuple[str, str] | None:
    """``None`` while the drone may fly, else ``(kind, why)`` with kind ``link`` or
    ``estimate``."""
    if lost_reason is not None:
        return LINK, f"cflib reports the connection lost ({lost_reason})"
    if not fresh(view, policy):
        return LINK, f"no log data for {view.age:.2f} s{_in_drone_time(view.drone_age, view)}" \
                     f" (limit {policy.max_age:g} s)"
    bad = [name for name in STATE if name in view.values and not _finite(view.values[name])]
    if bad:
        return ESTIMATE, f"non-finite state estimate ({', '.join(bad)})"
    if _beyond(view.drone_frozen_for, view.frozen_for, policy.stale_after):
        return ESTIMATE, (f"stale state estimate: its timestamp has not advanced for "
                          f"{view.frozen_for:.2f} s"
                          f"{_in_drone_time(view.drone_frozen_for, view)}")
    return None


def fresh(view: StateView, policy: SafetyPolicy) -> bool:
    """Whether the drone's newest state estimate is within ``max_age`` (its time)."""
    return not _beyond(view.drone_age, view.age, policy.max_age)


def _beyond(drone_seconds: float, wall_seconds: float, limit: float) -> bool:
    """Past ``limit`` s of the drone's time, or past the wall-clock backstop of it."""
    return drone_seconds > limit or wall_seconds > limit / BACKSTOP_RATE


def _in_drone_time(seconds: float, view: StateView) -> str:
    if view.rate >= 0.95 or not math.isfinite(seconds):
        return ""
    return f" ({seconds:.2f} s of its clock, which ran at {view.rate:.2f} of wall time)"


def _finite(value: float) -> bool:
    return value == value and value not in (float("inf"), float("-inf"))
