"""CRTP framing: header byte, ports, channels and the command bytes the server answers.

A CRTP packet is ``[header][payload <= 30 bytes]``; over UDP one datagram carries one packet.
The header is ``port << 4 | channel`` (bits 3..2 are reserved: cflib sets them, the
firmware does not, and neither side reads them).
"""

from __future__ import annotations

from typing import NamedTuple

MAX_PAYLOAD = 30
PROTOCOL_VERSION = 12


class Port:
    """CRTP port numbers."""

    CONSOLE = 0
    PARAM = 2
    SETPOINT = 3
    MEM = 4
    LOG = 5
    LOCALIZATION = 6
    SETPOINT_GENERIC = 7
    SETPOINT_HL = 8
    SUPERVISOR = 9
    PLATFORM = 13
    LINK = 15


class LinkChannel:
    """Port 15 channels."""

    ECHO = 0
    SOURCE = 1
    SINK = 2


class PlatformChannel:
    """Port 13 channels and the version channel's commands."""

    COMMAND = 0
    VERSION = 1
    APPCHANNEL = 2
    GET_PROTOCOL = 0
    GET_FIRMWARE = 1
    GET_DEVICE_TYPE = 2


class TocCmd:
    """Table-of-contents channel (0) commands of the log and param ports (V2 only)."""

    GET_ITEM_V2 = 2
    GET_INFO_V2 = 3


class LogChannel:
    """Port 5 channels."""

    TOC = 0
    SETTINGS = 1
    DATA = 2


class LogCmd:
    """Log settings-channel commands."""

    DELETE = 2
    START = 3
    STOP = 4
    RESET = 5
    CREATE_V2 = 6
    APPEND_V2 = 7
    START_V2 = 8


class ParamChannel:
    """Port 2 channels."""

    TOC = 0
    READ = 1
    WRITE = 2
    MISC = 3


class ParamMisc:
    """Param misc-channel commands."""

    SET_BY_NAME = 0
    VALUE_UPDATED = 1
    PERSISTENT_STORE = 3
    PERSISTENT_GET_STATE = 4
    PERSISTENT_CLEAR = 5
    GET_EXTENDED_TYPE_V2 = 7
    GET_DEFAULT_VALUE_V2 = 8


class MemCmd:
    """Memory port, info channel (0) commands."""

    INFO_VER = 0
    INFO_NBR = 1
    INFO_DETAILS = 2


SOURCE_NAME = b"Bitcraze Crazyflie"
NULL_REPLY = b"\xf3"


def header(port: int, channel: int) -> int:
    """The header byte of ``port`` / ``channel`` as the firmware writes it."""
    return ((port & 0x0F) << 4) | (channel & 0x03)


def is_null(head: int) -> bool:
    """A null packet (port 15, channel 3): what cflib's scan sends as ``b'\\xff'``."""
    return (head & 0xF3) == 0xF3


class Packet(NamedTuple):
    """One decoded CRTP packet."""

    port: int
    channel: int
    data: bytes

    @classmethod
    def parse(cls, raw: bytes) -> Packet:
        """Split a datagram ``[header][payload]``."""
        return cls(raw[0] >> 4, raw[0] & 0x03, bytes(raw[1:]))

    def encode(self) -> bytes:
        """The datagram of this packet; the payload must fit in 30 bytes."""
        if len(self.data) > MAX_PAYLOAD:
            raise ValueError(f"CRTP payload of {len(self.data)} bytes > {MAX_PAYLOAD}")
        return bytes((header(self.port, self.channel),)) + self.data
