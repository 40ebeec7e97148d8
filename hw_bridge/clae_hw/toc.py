"""Param and log tables of contents (TOCs) as a Crazyflie serves them.

Each entry has an id (its index), a group, a name and a type byte:

- params: bits 0-1 size (1, 2, 4, 8 B), bit 2 float, bit 3 unsigned, bit 4 extended
  (persistent), bit 5 core, bit 6 read-only; e.g. uint8 0x08, uint16 0x09, float 0x06;
- logs: 1 uint8, 2 uint16, 3 uint32, 4 int8, 5 int16, 6 int32, 7 float, 8 fp16.

The CRC cflib uses as its cache key is a crc32 chained over every entry's type byte and
``group.name``, so it changes whenever the TOC does.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

PARAM_RONLY = 0x40
PARAM_CORE = 0x20
PARAM_EXTENDED = 0x10

#: struct codes by the param type byte's low nibble
PARAM_CODES = {0x08: "B", 0x09: "H", 0x0A: "I", 0x0B: "Q", 0x00: "b", 0x01: "h",
               0x02: "i", 0x03: "q", 0x05: "e", 0x06: "f", 0x07: "d"}
#: struct codes by log type id
LOG_CODES = {1: "B", 2: "H", 3: "I", 4: "b", 5: "h", 6: "i", 7: "f", 8: "e"}

PARAM_TYPE_NAMES = {"PARAM_UINT8": 0x08, "PARAM_UINT16": 0x09, "PARAM_UINT32": 0x0A,
                    "PARAM_UINT64": 0x0B, "PARAM_INT8": 0x00, "PARAM_INT16": 0x01,
                    "PARAM_INT32": 0x02, "PARAM_INT64": 0x03, "PARAM_FP16": 0x05,
                    "PARAM_FLOAT": 0x06, "PARAM_DOUBLE": 0x07}
PARAM_FLAG_NAMES = {"PARAM_RONLY": PARAM_RONLY, "PARAM_CORE": PARAM_CORE,
                    "PARAM_PERSISTENT": PARAM_EXTENDED}
LOG_TYPE_NAMES = {"LOG_UINT8": 1, "LOG_UINT16": 2, "LOG_UINT32": 3, "LOG_INT8": 4,
                  "LOG_INT16": 5, "LOG_INT32": 6, "LOG_FLOAT": 7, "LOG_FP16": 8}
#: flags of a log type expression that are not part of the TOC's type id
LOG_FLAG_NAMES = {"LOG_CORE": 0x20, "LOG_BY_FUNCTION": 0x40}

#: the firmware asserts strlen(group) + strlen(name) + 2 <= this
MAX_NAME_BYTES = 26


@dataclass(frozen=True)
class TocEntry:
    """One param or log variable: ``group.name``, its type byte and default value."""

    group: str
    name: str
    type: int
    default: float = 0

    @property
    def full_name(self) -> str:
        """``group.name``."""
        return f"{self.group}.{self.name}"

    @property
    def readonly(self) -> bool:
        """A read-only param (meaningless for log variables)."""
        return bool(self.type & PARAM_RONLY)

    @property
    def persistent(self) -> bool:
        """A persistent param: extended type 1."""
        return bool(self.type & PARAM_EXTENDED)


class Toc:
    """An ordered TOC; an entry's id is its index. Repeated names keep the first."""

    def __init__(self, entries: Iterable[TocEntry], kind: str) -> None:
        if kind not in ("param", "log"):
            raise ValueError(f"TOC kind must be 'param' or 'log', not {kind!r}")
        self.kind = kind
        self.entries: list[TocEntry] = []
        self._by_name: dict[str, int] = {}
        for entry in entries:
            codes = LOG_CODES if kind == "log" else PARAM_CODES
            key = entry.type if kind == "log" else entry.type & 0x0F
            if key not in codes:
                raise ValueError(f"{entry.full_name}: unknown {kind} type 0x{entry.type:02x}")
            if entry.full_name not in self._by_name:
                self._by_name[entry.full_name] = len(self.entries)
                self.entries.append(entry)
        crc = 0
        for entry in self.entries:
            crc = zlib.crc32(bytes((entry.type,)) + entry.full_name.encode(), crc)
        self.crc = crc & 0xFFFFFFFF

    def __len__(self) -> int:
        return len(self.entries)

    def __iter__(self) -> Iterator[TocEntry]:
        return iter(self.entries)

    def __contains__(self, full_name: object) -> bool:
        return full_name in self._by_name

    def id_of(self, full_name: str) -> int:
        """The id of ``group.name`` (KeyError if absent)."""
        return self._by_name[full_name]

    def get(self, ident: int) -> TocEntry | None:
        """The entry of id ``ident``, or None."""
        return self.entries[ident] if 0 <= ident < len(self.entries) else None

    def names(self) -> list[str]:
        """Every ``group.name`` in id order."""
        return [e.full_name for e in self.entries]

    def item_bytes(self, ident: int) -> bytes:
        """``type group\\0 name\\0`` of one entry, as GET_ITEM_V2 replies carry it."""
        entry = self.entries[ident]
        return bytes((entry.type,)) + entry.group.encode() + b"\0" + entry.name.encode() + b"\0"

    def code(self, ident: int) -> str:
        """The struct code of an entry's stored type."""
        entry = self.entries[ident]
        return LOG_CODES[entry.type] if self.kind == "log" else PARAM_CODES[entry.type & 0x0F]

    def defaults(self) -> dict[str, float]:
        """``{group.name: default}`` of every entry."""
        return {e.full_name: e.default for e in self.entries}


def pack_value(code: str, value: float) -> bytes:
    """``value`` packed little-endian as struct ``code``: integers are truncated toward
    zero and saturated at the type's range (as a C cast of an in-range float would be),
    non-finite values become 0."""
    if code in "fde":
        try:
            return struct.pack("<" + code, float(value))
        except OverflowError:  # fp16 out of range
            return struct.pack("<" + code, float("inf") if value > 0 else float("-inf"))
    try:
        number = int(value)
    except (OverflowError, ValueError):
        number = 0
    size = struct.calcsize(code)
    if code.isupper():
        number = min(max(number, 0), (1 << (8 * size)) - 1)
    else:
        number = min(max(number, -(1 << (8 * size - 1))), (1 << (8 * size - 1)) - 1)
    return struct.pack("<" + code, number)


def unpack_value(code: str, data: bytes) -> float:
    """The value of struct ``code`` at the start of ``data`` (ValueError if too short)."""
    size = struct.calcsize(code)
    if len(data) < size:
        raise ValueError(f"{len(data)} bytes for a value of {size}")
    return struct.unpack("<" + code, data[:size])[0]

