"""``Commander``: the firmware commander's setpoint slot, its priorities and its age.

As ``commander.c`` (crazyflie-firmware 2a18fc29): one setpoint and one priority. A new
setpoint is taken when its priority is at least the current one (high-level commander 1,
CRTP low-level setpoints 2), and is stamped with the drone's clock; a CRTP setpoint also
stops the high-level planner. ``notify_setpoint_stop`` relaxes the priority to the lowest,
so the high-level commander takes over again (a stopped planner then commands the motors
off). The supervisor reads the setpoint's age for its 500 ms / 2 s watchdog.
"""

from __future__ import annotations

from dataclasses import dataclass

PRIORITY_DISABLE = 0
PRIORITY_HIGHLEVEL = 1
PRIORITY_CRTP = 2


@dataclass(frozen=True)
class Target:
    """What a setpoint asks of the drone: ``kind`` and its values.

    Kinds: ``null`` (motors off), ``trajectory`` (the high-level planner's segment),
    ``position`` (x, y, z m, yaw deg), ``velocity`` (world vx, vy, vz m/s, yaw rate deg/s),
    ``hover`` (body vx, vy m/s, yaw rate deg/s, height m), ``zdistance`` (roll, pitch deg,
    yaw rate deg/s, height m), ``attitude`` (roll, pitch deg, yaw rate deg/s, thrust as a
    fraction of full)."""

    kind: str
    values: tuple[float, ...] = ()


NULL = Target("null")


class Commander:
    """One drone's setpoint slot."""

    def __init__(self) -> None:
        self.priority = PRIORITY_DISABLE
        self.target = NULL
        self.stamp_ms = 0

    def set(self, target: Target, priority: int, now_ms: int) -> bool:
        """Take ``target`` if ``priority`` is at least the current one; whether it did."""
        if priority < self.priority:
            return False
        self.target, self.priority, self.stamp_ms = target, priority, now_ms
        return True

    def relax(self) -> None:
        """``commanderRelaxPriority``: the high-level commander may take over."""
        self.priority = PRIORITY_HIGHLEVEL

    def age_ms(self, now_ms: int) -> int:
        """How long ago the current setpoint arrived."""
        return now_ms - self.stamp_ms
