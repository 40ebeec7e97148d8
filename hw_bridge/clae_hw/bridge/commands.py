"""What the bridge sends a drone: arming, take-off, landing, the emergency stop.

High-level commander and setpoint packets are never answered, so they are sent as they
are (a caller that must get one through repeats it); arming is confirmed by the
supervisor's reply.
"""

from __future__ import annotations

import threading
from typing import Any

from cflib.crtp.crtpstack import CRTPPacket, CRTPPort

from clae_hw.bridge.errors import LinkTimeout

SUPERVISOR_ARM = 0x01
SUPERVISOR_REPLY = 0x80
SUPERVISOR_PROTOCOL = 12  # CRTP protocol version with the supervisor port


def arm(cf: Any, label: str, on: bool = True, timeout: float = 0.25,
        attempts: int = 8) -> bool:
    """Send the supervisor's arming request until its reply says ``armed == on``; ``True``
    when confirmed, ``False`` for firmware without the supervisor port (sent, unconfirmed).
    ``LinkTimeout`` if no confirming reply came."""
    if cf.platform.get_protocol_version() < SUPERVISOR_PROTOCOL:
        cf.supervisor.send_arming_request(on)  # legacy platform request: no reply
        return False
    confirmed = threading.Event()
    last: list[tuple[int, int]] = []

    def reply(pk: Any) -> None:
        data = bytes(pk.data)
        if len(data) >= 3 and data[0] == SUPERVISOR_REPLY | SUPERVISOR_ARM:
            last.append((data[1], data[2]))
            if bool(data[2]) == on:
                confirmed.set()

    cf.add_port_callback(CRTPPort.SUPERVISOR, reply)
    try:
        for _ in range(attempts):
            cf.supervisor.send_arming_request(on)
            if confirmed.wait(timeout):
                return True
    finally:
        cf.remove_port_callback(CRTPPort.SUPERVISOR, reply)
    state = f" (last reply: success {last[-1][0]}, armed {last[-1][1]})" if last else ""
    raise LinkTimeout(f"{label}: {'arming' if on else 'disarming'} not confirmed after "
                      f"{attempts} requests{state}")


def takeoff(cf: Any, height: float, duration: float) -> None:
    """High-level take-off to ``height`` m in ``duration`` s, after a notify-setpoint-stop:
    any low-level setpoint since boot (cflib's ``close_link`` sends one) holds the
    commander at CRTP priority, and the firmware then ignores the high-level commander."""
    cf.commander.send_notify_setpoint_stop()
    cf.high_level_commander.takeoff(height, duration)


def land(cf: Any, duration: float, height: float = 0.0) -> None:
    """High-level landing to ``height`` m in ``duration`` s (planned by the firmware from
    where the drone is)."""
    cf.high_level_commander.land(height, duration)


def emergency_stop(cf: Any, enable: tuple[str, int] | None = None) -> None:
    """One round of the emergency stop through cflib's link: the packets of
    ``clae_hw.estop.stop_packets`` (the supervisor's emergency stop, which stops the motors
    and locks the drone until a reboot whatever the controller asks; CLAE off, ``enable`` =
    (param name, type byte) set to 0 by name, which needs no TOC; high-level ``stop()``, the
    stop setpoint, notify-setpoint-stop and a disarm request). Motors go off."""
    from clae_hw.estop import stop_packets

    for packet in stop_packets(enable):
        cf.send_packet(CRTPPacket(packet[0], packet[1:]))
