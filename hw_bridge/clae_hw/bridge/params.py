"""Confirmed param reads and writes that survive lost packets.

cflib's own ``param.set_value`` goes through one queue per connection that waits for each
reply; over a link without resending (UDP) a single lost reply stops that queue for good,
and ``set_value`` first waits for every param value to be fetched. ``ParamIO`` instead
sends each request itself (``cf.send_packet``, CRTP port 2) and listens for its reply
(``cf.add_port_callback``), resending until the reply comes: a write is confirmed by the
value the firmware echoes, and deploy reads every written param back. The replies also
reach cflib's queue, which a resent request of the id it waits for un-sticks.

Packets (param protocol V2): read ``[id16]`` -> ``[id16, 0, value]`` (or ``[id16, errno]``);
write ``[id16, value]`` -> ``[id16, value]`` as stored (no answer for read-only params).
"""

from __future__ import annotations

import math
import struct
import threading
from collections.abc import Callable
from typing import Any

from cflib.crtp.crtpstack import CRTPPacket, CRTPPort

from clae_hw.bridge.errors import BridgeError, LinkTimeout

READ_CHANNEL = 1
WRITE_CHANNEL = 2


class ParamIO:
    """Param requests to one connected Crazyflie, one at a time, each resent every
    ``timeout`` s until answered (``attempts`` sends at most)."""

    def __init__(self, cf: Any, label: str, timeout: float = 0.25, attempts: int = 12) -> None:
        self.cf = cf
        self.label = label
        self.timeout = timeout
        self.attempts = attempts
        self.resends = 0
        self._lock = threading.Lock()
        self._waiting: tuple[int, bytes] | None = None   # (channel, id bytes)
        self._reply: bytes | None = None
        self._accept: Callable[[bytes], bool] | None = None
        self._answered = threading.Event()
        cf.add_port_callback(CRTPPort.PARAM, self._on_packet)

    def close(self) -> None:
        """Stop listening."""
        try:
            self.cf.remove_port_callback(CRTPPort.PARAM, self._on_packet)
        except ValueError:
            pass

    # ------------------------------------------------------------------ TOC
    def has(self, name: str) -> bool:
        """Whether the connected drone's param TOC has ``group.name``."""
        return self._element(name, required=False) is not None

    def readonly(self, name: str) -> bool:
        """Whether ``group.name`` is read-only on the drone."""
        element = self._element(name)
        return bool(element.access)

    def _element(self, name: str, required: bool = True) -> Any:
        element = self.cf.param.toc.get_element_by_complete_name(name)
        if element is None and required:
            raise BridgeError(f"{self.label}: the firmware has no param {name}")
        return element

    # ------------------------------------------------------------------ requests
    def read(self, name: str) -> float | int:
        """The current value of ``name`` on the drone."""
        element = self._element(name)
        ident = struct.pack("<H", element.ident)
        reply = self._request(READ_CHANNEL, ident, ident, f"read {name}")
        if len(reply) < 3 or reply[2] != 0:
            code = reply[2] if len(reply) > 2 else "?"
            raise BridgeError(f"{self.label}: reading {name} failed (error {code})")
        return struct.unpack(element.pytype, reply[3:3 + struct.calcsize(element.pytype)])[0]

    def write(self, name: str, value: float) -> float | int:
        """Set ``name``; the value the drone stored (``BridgeError`` if it differs from
        ``value`` in the param's type, ``LinkTimeout`` if it never answered)."""
        element = self._element(name)
        if element.access:
            raise BridgeError(f"{self.label}: param {name} is read-only")
        wanted = coerce(element.pytype, value)
        ident = struct.pack("<H", element.ident)
        size = struct.calcsize(element.pytype)
        seen: list[float | int] = []

        def accept(reply: bytes) -> bool:  # a late echo of an earlier write is not ours
            if len(reply) < 2 + size:
                return False
            stored = struct.unpack(element.pytype, reply[2:2 + size])[0]
            seen.append(stored)
            return same(element.pytype, stored, wanted)

        try:
            reply = self._request(WRITE_CHANNEL, ident, ident + struct.pack(element.pytype, wanted),
                                  f"write {name} = {value!r}", accept)
        except LinkTimeout:
            if seen:
                raise BridgeError(f"{self.label}: {name} = {value!r} was stored as "
                                  f"{seen[-1]!r}") from None
            raise
        return struct.unpack(element.pytype, reply[2:2 + size])[0]

    def send_write(self, name: str, value: float) -> None:
        """Send one write of ``name`` without waiting (best effort, for links that may be
        down: landing a drone that stopped answering)."""
        element = self._element(name)
        pk = CRTPPacket()
        pk.set_header(CRTPPort.PARAM, WRITE_CHANNEL)
        pk.data = struct.pack("<H", element.ident) + struct.pack(
            element.pytype, coerce(element.pytype, value))
        self.cf.send_packet(pk)

    def _request(self, channel: int, ident: bytes, data: bytes, what: str,
                 accept: Callable[[bytes], bool] | None = None) -> bytes:
        with self._lock:
            self._answered.clear()
            self._reply = None
            self._accept = accept
            self._waiting = (channel, ident)
            try:
                for attempt in range(self.attempts):
                    if self.cf.link is None:
                        raise BridgeError(f"{self.label}: link closed during {what}")
                    pk = CRTPPacket()
                    pk.set_header(CRTPPort.PARAM, channel)
                    pk.data = data
                    self.cf.send_packet(pk)
                    if attempt:
                        self.resends += 1
                    if self._answered.wait(self.timeout):
                        assert self._reply is not None
                        return self._reply
            finally:
                self._waiting = None
        raise LinkTimeout(f"{self.label}: no answer to {what} after {self.attempts} tries")

    def _on_packet(self, pk: Any) -> None:
        waiting = self._waiting
        if waiting is None or pk.channel != waiting[0]:
            return
        data = bytes(pk.data)
        if data[:2] == waiting[1] and (self._accept is None or self._accept(data)):
            self._reply = data
            self._answered.set()


def coerce(pytype: str, value: float) -> float | int:
    """``value`` as the param's Python type (float for float types, else int)."""
    if pytype in ("<f", "<d", "<e"):
        return float(value)
    if isinstance(value, float) and not value.is_integer():
        raise BridgeError(f"{value!r} is not an integer")
    return int(value)


def same(pytype: str, stored: float | int, wanted: float | int) -> bool:
    """Equal after the param's own rounding (float32 for ``<f``, ...)."""
    if isinstance(wanted, float):
        rounded = struct.unpack(pytype, struct.pack(pytype, wanted))[0]
        return stored == rounded or (math.isnan(stored) and math.isnan(rounded))
    return stored == wanted
