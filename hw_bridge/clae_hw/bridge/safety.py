"""The safety policy: when a drone is excluded from the run and landed.

Checked every 10 ms for every drone that flies:

* **link lost**: its newest state-estimate packet is older than ``max_age`` (0.5 s), or
  cflib reported the connection lost. cflib itself reports nothing for a link that merely
  goes quiet, so the age of the data is the bridge's only sign. The drone is landed and
  excluded; the others hold (keep flying the run) or, with ``on_link_loss = "land"``, land;
* **bad estimate**: a non-finite value in its state estimate, or a stale one: packets keep
  coming but the drone's timestamp has not advanced for ``stale_after`` s. That drone is
  landed and excluded; the others hold.
"""

from __future__ import annotations

from dataclasses import dataclass

from clae_hw.bridge.errors import BridgeError
from clae_hw.bridge.names import STATE
from clae_hw.bridge.state import StateView

ON_LINK_LOSS = ("hold", "land")
LINK_TIMEOUT = 0.5
"""seconds without fresh data, or with a stopped drone clock, before a link counts as lost"""
LINK, ESTIMATE = "link", "estimate"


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
    if view.age > policy.max_age:
        return LINK, f"no log data for {view.age:.2f} s (limit {policy.max_age:g} s)"
    bad = [name for name in STATE if name in view.values and not _finite(view.values[name])]
    if bad:
        return ESTIMATE, f"non-finite state estimate ({', '.join(bad)})"
    if view.frozen_for > policy.stale_after:
        return ESTIMATE, (f"stale state estimate: its timestamp has not advanced for "
                          f"{view.frozen_for:.2f} s")
    return None


def _finite(value: float) -> bool:
    return value == value and value not in (float("inf"), float("-inf"))
