"""The firmware's log-block table: create, append, start, stop, delete, reset.

Limits and errors as the firmware's ``log.c``: at most 16 blocks and 128 variables in all
(``ENOMEM``), 26 payload bytes per block (``E2BIG``), an unknown block (``ENOENT``), a
repeated id (``EEXIST``), an unknown variable id (``ENOENT``). Variables are appended one
by one and the first error stops the packet, keeping those added before it, as there.
"""

from __future__ import annotations

import errno
import struct
from dataclasses import dataclass, field

from clae_hw.sitl.reactor import TimerHandle
from clae_hw.toc import LOG_CODES, Toc, TocEntry, pack_value

MAX_BLOCKS = 16
MAX_OPS = 128
MAX_LEN = 26
MEMORY_VAR_ID = 0xFFFF


@dataclass
class LogBlock:
    """One block: its variables with their fetch-as struct codes, and whether it runs."""

    id: int
    variables: list[tuple[TocEntry, str]] = field(default_factory=list)
    period_ms: int = 0
    running: bool = False
    due: float = 0.0
    timer: TimerHandle | None = None

    @property
    def length(self) -> int:
        """Payload bytes of one data packet's values."""
        return sum(struct.calcsize(code) for _, code in self.variables)

    def pack(self, values: list[float]) -> bytes:
        """The values, in block order, each packed as its fetch-as type."""
        return b"".join(pack_value(code, v) for (_, code), v in zip(self.variables, values,
                                                                   strict=True))


class LogBlocks:
    """The blocks of one drone, keyed by the id cflib chose."""

    def __init__(self, toc: Toc) -> None:
        self.toc = toc
        self.blocks: dict[int, LogBlock] = {}

    def _ops_in_use(self) -> int:
        return sum(len(b.variables) for b in self.blocks.values())

    def create(self, block_id: int, ops: bytes) -> int:
        """CREATE_BLOCK_V2: a new block with ``ops``; 0 or an errno."""
        if block_id in self.blocks:
            return errno.EEXIST
        if len(self.blocks) >= MAX_BLOCKS:
            return errno.ENOMEM
        self.blocks[block_id] = LogBlock(block_id)
        return self.append(block_id, ops)

    def append(self, block_id: int, ops: bytes) -> int:
        """APPEND_BLOCK_V2: ``[fetch|stored<<4, id u16]*`` more variables; 0 or an errno."""
        block = self.blocks.get(block_id)
        if block is None:
            return errno.ENOENT
        for i in range(0, len(ops) - len(ops) % 3, 3):
            fetch = ops[i] & 0x0F
            var_id = ops[i + 1] | ops[i + 2] << 8
            code = LOG_CODES.get(fetch)
            if code is None:
                return errno.ENOENT
            if block.length + struct.calcsize(code) > MAX_LEN:
                return errno.E2BIG
            if self._ops_in_use() >= MAX_OPS:
                return errno.ENOMEM
            entry = self.toc.get(var_id) if var_id != MEMORY_VAR_ID else None
            if entry is None:  # unknown id, or raw memory, which is not served
                return errno.ENOENT
            block.variables.append((entry, code))
        return 0

    def delete(self, block_id: int) -> int:
        """DELETE_BLOCK; 0 or ENOENT. The caller cancels its timer."""
        return 0 if self.blocks.pop(block_id, None) is not None else errno.ENOENT

    def start(self, block_id: int, period_ms: int) -> int:
        """START_BLOCK (period in ms); 0 or ENOENT."""
        block = self.blocks.get(block_id)
        if block is None:
            return errno.ENOENT
        block.period_ms = period_ms
        block.running = period_ms > 0
        return 0

    def stop(self, block_id: int) -> int:
        """STOP_BLOCK; 0 or ENOENT."""
        block = self.blocks.get(block_id)
        if block is None:
            return errno.ENOENT
        block.running = False
        return 0

    def reset(self) -> list[LogBlock]:
        """RESET: delete every block; returns them so the caller cancels their timers."""
        old = list(self.blocks.values())
        self.blocks.clear()
        return old
