"""Commands a Crazyflie receives from the ground, decoded from their CRTP packets.

Ports: 3 (RPYT setpoint), 7 (generic setpoints, channel 1 meta commands), 8 (high-level
commander), 9 (supervisor), 13/0 (legacy platform arming). Decoders return None for a
packet they do not know or that is too short; the server counts those.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from clae_hw.crtp import Port


@dataclass(frozen=True)
class Takeoff:
    """HL takeoff (cmd 7): climb to ``height`` (m, absolute) in ``duration`` s."""

    height: float
    duration: float
    yaw: float
    use_current_yaw: bool
    group_mask: int = 0


@dataclass(frozen=True)
class Land:
    """HL land (cmd 8): descend to ``height`` (m, absolute) in ``duration`` s."""

    height: float
    duration: float
    yaw: float
    use_current_yaw: bool
    group_mask: int = 0


@dataclass(frozen=True)
class Stop:
    """HL stop (cmd 3): stop the trajectory, motors off."""

    group_mask: int = 0


@dataclass(frozen=True)
class GoTo:
    """HL go_to (cmd 12, '<BBBBfffff'; cmd 4 without ``linear``)."""

    x: float
    y: float
    z: float
    yaw: float
    duration: float
    relative: bool
    linear: bool
    group_mask: int = 0


@dataclass(frozen=True)
class SetGroupMask:
    """HL set group mask (cmd 0)."""

    group_mask: int


@dataclass(frozen=True)
class HighLevelOther:
    """Another HL command (trajectories, spiral), undecoded."""

    cmd: int
    payload: bytes


@dataclass(frozen=True)
class Setpoint:
    """Port 3 RPYT setpoint: roll, pitch (deg), yaw rate (deg/s), thrust 0..65535."""

    roll: float
    pitch: float
    yawrate: float
    thrust: int


@dataclass(frozen=True)
class GenericSetpoint:
    """Port 7 setpoint: ``kind`` (``stop``, ``velocity_world``, ``zdistance``, ``hover``,
    ``position``, ``manual``, ``full_state``, ...) and its values in packet order."""

    kind: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class NotifySetpointStop:
    """Port 7/1 meta command: the current setpoint stays valid this long (ms)."""

    remain_valid_ms: int


@dataclass(frozen=True)
class Arm:
    """Supervisor (9/1 cmd 1) or legacy platform (13/0 cmd 1) arming request."""

    arm: bool


@dataclass(frozen=True)
class CrashRecovery:
    """Supervisor crash-recovery request."""


@dataclass(frozen=True)
class EmergencyStop:
    """Supervisor emergency stop (``watchdog``: the watchdog variant)."""

    watchdog: bool = False


Command = (Takeoff | Land | Stop | GoTo | SetGroupMask | HighLevelOther | Setpoint
           | GenericSetpoint | NotifySetpointStop | Arm | CrashRecovery | EmergencyStop)

#: port 7 channel 0 setpoint types: (kind, struct layout after the type byte)
GENERIC_TYPES: dict[int, tuple[str, str]] = {
    0: ("stop", ""),
    1: ("velocity_world_legacy", "ffff"),
    2: ("zdistance_legacy", "ffff"),
    5: ("hover_legacy", "ffff"),
    6: ("full_state", "hhhhhhhhhIhhh"),
    7: ("position", "ffff"),
    8: ("velocity_world", "ffff"),
    9: ("zdistance", "ffff"),
    10: ("hover", "ffff"),
    11: ("manual", "fffHB"),
}


def _unpack(layout: str, data: bytes) -> tuple | None:
    size = struct.calcsize("<" + layout)
    return struct.unpack("<" + layout, data[:size]) if len(data) >= size else None


def decode_high_level(data: bytes) -> Command | None:
    """A port 8 packet."""
    if not data:
        return None
    cmd, body = data[0], data[1:]
    if cmd in (7, 8):
        v = _unpack("Bff?f", body)
        if v is None:
            return None
        kind = Takeoff if cmd == 7 else Land
        return kind(height=v[1], duration=v[4], yaw=v[2], use_current_yaw=v[3], group_mask=v[0])
    if cmd == 12:
        v = _unpack("BBBfffff", body)
        if v is None:
            return None
        return GoTo(x=v[3], y=v[4], z=v[5], yaw=v[6], duration=v[7], relative=bool(v[1]),
                    linear=bool(v[2]), group_mask=v[0])
    if cmd == 4:
        v = _unpack("BBfffff", body)
        if v is None:
            return None
        return GoTo(x=v[2], y=v[3], z=v[4], yaw=v[5], duration=v[6], relative=bool(v[1]),
                    linear=False, group_mask=v[0])
    if cmd == 3:
        v = _unpack("B", body)
        return Stop(group_mask=v[0]) if v is not None else None
    if cmd == 0:
        v = _unpack("B", body)
        return SetGroupMask(group_mask=v[0]) if v is not None else None
    return HighLevelOther(cmd=cmd, payload=bytes(body))


def decode(port: int, channel: int, data: bytes) -> Command | None:
    """The command of a packet on a commander, supervisor or platform port, or None."""
    if port == Port.SETPOINT_HL:
        return decode_high_level(data)
    if port == Port.SETPOINT and channel == 0:
        v = _unpack("fffH", data)
        # cflib sends -pitch; the firmware flips it back
        return Setpoint(roll=v[0], pitch=-v[1], yawrate=v[2], thrust=v[3]) if v else None
    if port == Port.SETPOINT_GENERIC and data:
        if channel == 1:
            v = _unpack("I", data[1:]) if data[0] == 0 else None
            return NotifySetpointStop(remain_valid_ms=v[0]) if v else None
        if channel == 0 and data[0] in GENERIC_TYPES:
            kind, layout = GENERIC_TYPES[data[0]]
            v = _unpack(layout, data[1:]) if layout else ()
            return GenericSetpoint(kind=kind, values=tuple(v)) if v is not None else None
        return None
    if port == Port.SUPERVISOR and channel == 1 and data:
        if data[0] == 1 and len(data) >= 2:
            return Arm(arm=bool(data[1]))
        if data[0] == 2:
            return CrashRecovery()
        if data[0] in (3, 4):
            return EmergencyStop(watchdog=data[0] == 4)
        return None
    if port == Port.PLATFORM and channel == 0 and len(data) >= 2 and data[0] == 1:
        return Arm(arm=bool(data[1]))
    return None
