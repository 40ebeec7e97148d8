"""A fake radio link layer for cflib's bootloader: a ``CRTPDriver`` for ``radio://`` URIs
whose far end is a ``FakeCrazyflie`` that answers the bootloader protocol as
``cflib/bootloader/cloader.py`` expects it (cflib's ``Cloader`` only speaks radio URIs).

The fake device starts in firmware mode. Every packet is the bootloader's header 0xFF
(port 15, channel 3) followed by ``[target, command, ...]``:

* ``[0xFE, 0xFF]`` (nRF51, "reset init"): answered ``[0xFE, 0xFF, addr0..addr3]``; cflib
  then opens ``radio://0/0/2M/B1<addr reversed>`` after ``[0xFE, 0xF0, 0x00]`` (reset to the
  bootloader) or sleeps after ``[0xFE, 0xF0, 0x01]`` (reset to the firmware);
* ``[target, 0x10]`` (get info): ``BBHHHH`` (target, 0x10, page size, buffer pages, flash
  pages, start page), 12 CPU id bytes, protocol version 0x10;
* ``[target, 0x12]`` (get mapping): answered with a packet that is not a mapping (cflib's
  parser of a real one has a typo, ``pk.datat``);
* ``[target, 0x14, buffer page u16, address u16, data...]``: load the RAM buffer;
* ``[target, 0x18, buffer page u16, flash page u16, count u16]``: copy ``count`` buffer
  pages to flash, answered ``[target, 0x18, 1 (done), 0 (error)]``.
"""

from __future__ import annotations

import queue
import re
import struct
import threading
from dataclasses import dataclass, field

from cflib.crtp.crtpdriver import CRTPDriver
from cflib.crtp.crtpstack import CRTPPacket
from cflib.crtp.exceptions import WrongUriType

STM32, NRF51 = 0xFF, 0xFE
CMD_INFO, CMD_MAPPING, CMD_LOAD, CMD_WRITE = 0x10, 0x12, 0x14, 0x18
RESET_INIT, RESET = 0xFF, 0xF0


@dataclass
class TargetMemory:
    """One chip's bootloader geometry, RAM buffer and flash."""

    page_size: int
    buffer_pages: int
    flash_pages: int
    start_page: int
    buffer: bytearray = field(default_factory=bytearray)
    flash: dict[int, bytes] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.buffer = bytearray(b"\xff" * self.page_size * self.buffer_pages)


class FakeCrazyflie:
    """The far end: a Crazyflie 2.x with an STM32 and an nRF51 bootloader."""

    def __init__(self, address: bytes = bytes.fromhex("0a0b0c0d")) -> None:
        self.address = address
        self.mode = "firmware"
        self.targets = {STM32: TargetMemory(1024, 10, 1024, 16),
                        NRF51: TargetMemory(1024, 1, 232, 88)}   # start page 88: sd-s110
        self.writes: list[tuple[int, int, int, int]] = []    # (target, buffer, page, count)
        self.loads = 0
        self.resets: list[str] = []
        self.lock = threading.Lock()

    @property
    def boot_address(self) -> str:
        """The address cflib derives for the bootloader link: ``B1`` + reversed bytes."""
        return "B1" + self.address[::-1].hex().upper()

    def image(self, target: int, start: int, length: int) -> bytes:
        """``length`` flash bytes from page ``start``."""
        mem = self.targets[target]
        out = b"".join(mem.flash.get(p, b"\xff" * mem.page_size)
                       for p in range(start, start + (length + mem.page_size - 1)
                                      // mem.page_size))
        return out[:length]

    def handle(self, data: bytes) -> list[bytes]:
        """The replies (payloads, header 0xFF) to one bootloader packet."""
        with self.lock:
            if len(data) < 2:
                return []
            target, cmd = data[0], data[1]
            if target == NRF51 and cmd == RESET_INIT:
                return [bytes((NRF51, RESET_INIT)) + self.address]
            if target == NRF51 and cmd == RESET and len(data) >= 3:
                self.mode = "bootloader" if data[2] == 0 else "firmware"
                self.resets.append(self.mode)
                return []
            if self.mode != "bootloader" or target not in self.targets:
                return []
            mem = self.targets[target]
            if cmd == CMD_INFO:
                return [struct.pack("<BBHHHH", target, CMD_INFO, mem.page_size,
                                    mem.buffer_pages, mem.flash_pages, mem.start_page)
                        + bytes(range(12)) + bytes((0x10,))]
            if cmd == CMD_MAPPING:
                return [b""]  # see the module doc
            if cmd == CMD_LOAD and len(data) >= 6:
                page, address = struct.unpack("<HH", data[2:6])
                offset = page * mem.page_size + address
                payload = data[6:]
                mem.buffer[offset:offset + len(payload)] = payload
                self.loads += 1
                return []
            if cmd == CMD_WRITE and len(data) >= 8:
                buffer_page, flash_page, count = struct.unpack("<HHH", data[2:8])
                self.writes.append((target, buffer_page, flash_page, count))
                for i in range(count):
                    start = (buffer_page + i) * mem.page_size
                    mem.flash[flash_page + i] = bytes(mem.buffer[start:start + mem.page_size])
                return [bytes((target, CMD_WRITE, 1, 0))]
            return []


class FakeRadioDriver(CRTPDriver):
    """``radio://`` URIs to ``FakeCrazyflie`` devices (``devices``: radio address, upper
    case hex, -> device; the device is also reachable at its bootloader address)."""

    devices: dict[str, FakeCrazyflie] = {}
    uris: list[str] = []

    def __init__(self) -> None:
        super().__init__()
        self.needs_resending = True
        self.device: FakeCrazyflie | None = None
        self.in_queue: queue.Queue[CRTPPacket] = queue.Queue()
        self.uri = ""

    def connect(self, uri: str, radio_link_statistics_callback: object,
                link_error_callback: object) -> None:
        match = re.match(r"^radio://\d+/\d+/\w+(?:/([0-9A-Fa-f]+))?", uri)
        if match is None:
            raise WrongUriType("Not a radio URI")
        address = (match.group(1) or "E7E7E7E7E7").upper()
        for device in self.devices.values():
            if address == device.boot_address:
                self.device = device
        self.device = self.device or self.devices.get(address)
        if self.device is None:
            raise RuntimeError(f"no fake Crazyflie at {uri}")
        self.uri = uri
        FakeRadioDriver.uris.append(uri)

    def send_packet(self, pk: CRTPPacket) -> None:
        if self.device is None or pk.header != 0xFF:
            return
        for reply in self.device.handle(bytes(pk.data)):
            self.in_queue.put(CRTPPacket(0xFF, reply))

    def receive_packet(self, wait: float = 0) -> CRTPPacket | None:
        try:
            if wait == 0:
                return self.in_queue.get(False)
            return self.in_queue.get(True, None if wait < 0 else wait)
        except queue.Empty:
            return None

    def get_status(self) -> str:
        return "fake radio"

    def get_name(self) -> str:
        return "radio"

    def scan_interface(self, address: object = None) -> list:
        return []

    def close(self) -> None:
        self.device = None
