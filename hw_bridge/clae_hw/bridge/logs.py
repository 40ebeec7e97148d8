"""The log blocks the bridge starts on every drone, packed into 26-byte blocks.

The state estimate comes at ``state_hz`` (100 Hz by default) in two blocks (position and
velocity; attitude and battery), the app's variables at ``slow_hz`` (10 Hz): the controller
block (motor forces, flags, mode, obstacle and camera counts, and the software swarm's
``sitl.lagMs`` where the TOC has it: how far its clock is behind wall time), the edit
params and the
selected latents, split over as many 26-byte blocks as they need. Names come from
``AppNames`` (the app source); types and sizes from the drone's own log TOC. cflib never
resends over UDP, so a block whose start was not confirmed is started again.
"""

from __future__ import annotations

import struct
import time
from dataclasses import dataclass
from typing import Any

from cflib.crazyflie.log import LogConfig

from clae_hw.bridge.errors import BridgeError, LinkTimeout
from clae_hw.bridge.names import STATE, VBAT, AppNames
from clae_hw.bridge.state import STATE_BLOCK, DroneState

MAX_BLOCK_BYTES = LogConfig.MAX_LEN  # 26: a log packet's payload after id and timestamp
SITL_LAG = "sitl.lagMs"  # the software swarm's clock behind wall time (ms; no real drone's)


@dataclass(frozen=True)
class BlockPlan:
    """One log block: a name, a period and its variables (at most 26 bytes)."""

    name: str
    period_ms: int
    variables: tuple[str, ...]


def pack_blocks(name: str, variables: list[str], sizes: dict[str, int], period_ms: int,
                limit: int = MAX_BLOCK_BYTES) -> list[BlockPlan]:
    """Split ``variables`` in order into blocks of at most ``limit`` bytes (``name``,
    ``name.1``, ...)."""
    blocks: list[BlockPlan] = []
    current: list[str] = []
    used = 0
    for var in variables:
        size = sizes[var]
        if size > limit:
            raise BridgeError(f"log variable {var} ({size} bytes) exceeds a log block")
        if used + size > limit:
            blocks.append(BlockPlan(name if not blocks else f"{name}.{len(blocks)}",
                                    period_ms, tuple(current)))
            current, used = [], 0
        current.append(var)
        used += size
    if current:
        blocks.append(BlockPlan(name if not blocks else f"{name}.{len(blocks)}", period_ms,
                                tuple(current)))
    return blocks


def plan_blocks(names: AppNames, sizes: dict[str, int], *, edit_params: int, latents: int,
                state_hz: float = 100.0, slow_hz: float = 10.0) -> list[BlockPlan]:
    """The blocks of one drone; variables missing from ``sizes`` (the drone's TOC) are
    left out of the app blocks (the state estimate is required)."""
    missing = [v for v in (*STATE, VBAT) if v not in sizes]
    if missing:
        raise BridgeError(f"the firmware logs no {', '.join(missing)}")
    fast = max(int(round(1000.0 / state_hz)), 10)
    slow = max(int(round(1000.0 / slow_hz)), 10)
    blocks = [BlockPlan(STATE_BLOCK, fast, STATE[:6]), BlockPlan("attitude", fast,
                                                                (*STATE[6:], VBAT))]
    control = [v for v in (*names.forces, names.flags, names.mode, names.obstacles,
                           names.cameras, SITL_LAG) if v in sizes]
    blocks += pack_blocks("control", control, sizes, slow)
    edits = [v for v in names.edit_params[:edit_params] if v in sizes]
    blocks += pack_blocks("edit", edits, sizes, slow)
    lats = [v for v in names.latents[:latents] if v in sizes]
    blocks += pack_blocks("latents", lats, sizes, slow)
    return blocks


def toc_sizes(cf: Any) -> dict[str, int]:
    """``{group.name: bytes}`` of every variable in a connected drone's log TOC."""
    out: dict[str, int] = {}
    for group, entries in cf.log.toc.toc.items():
        for name, element in entries.items():
            out[f"{group}.{name}"] = struct.calcsize(element.pytype)
    return out


class DroneLogs:
    """The started log blocks of one drone, feeding a ``DroneState``."""

    def __init__(self, cf: Any, blocks: list[BlockPlan], state: DroneState, label: str) -> None:
        self.cf = cf
        self.blocks = blocks
        self.state = state
        self.label = label
        self.configs: list[LogConfig] = []
        self.restarts = 0

    def start(self, timeout: float = 3.0, retry: float = 0.2) -> None:
        """Add and start every block, starting again those cflib has not seen started;
        ``LinkTimeout`` naming the blocks still not started after ``timeout`` s."""
        for plan in self.blocks:
            config = LogConfig(name=plan.name, period_in_ms=plan.period_ms)
            for var in plan.variables:
                config.add_variable(var)
            try:
                self.cf.log.add_config(config)
            except (KeyError, AttributeError) as exc:
                raise BridgeError(f"{self.label}: cannot add log block {plan.name}: {exc}") \
                    from None
            config.data_received_cb.add_callback(
                lambda ts, data, conf, name=plan.name: self.state.update(name, ts, data))
            self.configs.append(config)
            config.start()
        deadline = time.monotonic() + timeout
        while True:
            waiting = [c for c in self.configs if not c.started]
            if not waiting:
                return
            if time.monotonic() > deadline:
                raise LinkTimeout(f"{self.label}: log block(s) "
                                  f"{', '.join(c.name for c in waiting)} not started within "
                                  f"{timeout:g} s")
            time.sleep(retry)
            for config in waiting:
                if not config.started and self.cf.link is not None:
                    self.restarts += 1
                    config.start()

    def stop(self) -> None:
        """Delete the blocks on the drone (best effort: no confirmation is awaited)."""
        for config in self.configs:
            try:
                config.delete()
            except Exception:  # the link may be gone
                pass
