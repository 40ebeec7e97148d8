"""Behavior metrics over a whole evaluation without keeping the whole record.

A 1000-episode evaluation of 1500 steps and 8 robots records 12M rows; the velocity
behavior's 6 floats a row would be about 290 MB. :class:`StreamingBehaviorMetrics` keeps
only a block of ``block_steps`` steps (float32, on the CPU), calls ``behavior.metrics`` on
each full block and combines the blocks' values weighted by their row counts:
``m = sum_b rows_b m_b / sum_b rows_b``. That is exact for metrics that are means over the
record's rows (one row per step and robot), which is what ``Behavior.metrics_streamable``
(default True) promises. A behavior that sets it False gets the whole record in one call.

Rows are ordered by step, then env, then robot, as in an activation dataset.
"""

from __future__ import annotations

from collections.abc import Mapping

import torch

from clae_sdk.behavior import Behavior

DEFAULT_BLOCK_STEPS = 100  # 1000 envs x 8 robots x 100 steps x 6 floats: about 19 MB


class StreamingBehaviorMetrics:
    """Accumulates ``behavior.metrics`` over every step added with :meth:`add`."""

    def __init__(self, behavior: Behavior, block_steps: int = DEFAULT_BLOCK_STEPS):
        if block_steps < 1:
            raise ValueError(f"block_steps must be >= 1, got {block_steps}")
        self.behavior = behavior
        self.block_steps = block_steps
        self.streaming = bool(getattr(behavior, "metrics_streamable", True))
        self._block: dict[str, list[torch.Tensor]] = {}
        self._steps = 0
        self._sums: dict[str, float] = {}
        self._rows = 0

    def add(self, columns: Mapping[str, torch.Tensor]) -> None:
        """One step's record columns, each ``[E, N, ...]`` (only the envs that count)."""
        for name, value in columns.items():
            rows = value.detach().reshape(-1, *value.shape[2:])
            if rows.is_floating_point():
                rows = rows.float()
            self._block.setdefault(name, []).append(rows.to("cpu", copy=True))
        self._steps += 1
        if self.streaming and self._steps >= self.block_steps:
            self._flush()

    def result(self) -> dict[str, float]:
        """The behavior's metrics over every step added (empty when nothing was recorded)."""
        self._flush()
        if not self._rows:
            return {}
        return {name: total / self._rows for name, total in self._sums.items()}

    def _flush(self) -> None:
        if not self._block:
            return
        record = {name: torch.cat(parts) for name, parts in self._block.items()}
        self._block, self._steps = {}, 0
        rows = next(iter(record.values())).shape[0]
        if not rows:
            return
        for name, value in self.behavior.metrics(record).items():
            self._sums[name] = self._sums.get(name, 0.0) + rows * float(value)
        self._rows += rows
