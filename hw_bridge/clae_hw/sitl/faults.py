"""Fault injection for a software Crazyflie's link: loss, latency, silence.

Every attribute may be changed while the server runs (plain attribute writes; the
reactor thread reads them per packet).
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field


def _probability(name: str, p: float) -> float:
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"{name} must be in [0, 1], got {p}")
    return float(p)


@dataclass
class Faults:
    """Drop each packet with probability ``loss`` (``loss_in`` / ``loss_out`` override it
    per direction), delay outgoing packets by ``latency_ms``, or go ``silent`` (neither
    answer nor send: a lost link). Drops come from a ``random.Random(seed)``."""

    loss: float = 0.0
    latency_ms: float = 0.0
    seed: int = 0
    loss_in: float | None = None
    loss_out: float | None = None
    silent: bool = False
    dropped_in: int = 0
    dropped_out: int = 0
    _rng: random.Random = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.set_loss(self.loss, self.loss_in, self.loss_out)
        self.set_latency(self.latency_ms)
        self._rng = random.Random(self.seed)

    def set_loss(self, loss: float, loss_in: float | None = None,
                 loss_out: float | None = None) -> None:
        """Change the drop probabilities (``None``: follow ``loss``)."""
        self.loss = _probability("loss", loss)
        self.loss_in = None if loss_in is None else _probability("loss_in", loss_in)
        self.loss_out = None if loss_out is None else _probability("loss_out", loss_out)

    def set_latency(self, latency_ms: float) -> None:
        """Change the delay added to every outgoing packet."""
        if latency_ms < 0:
            raise ValueError(f"latency_ms must be >= 0, got {latency_ms}")
        self.latency_ms = float(latency_ms)

    def silence(self) -> None:
        """Stop answering and sending (incoming packets are dropped unseen)."""
        self.silent = True

    def resume(self) -> None:
        """Answer and send again."""
        self.silent = False

    def drop_in(self) -> bool:
        """Whether to drop the packet just received."""
        p = self.loss if self.loss_in is None else self.loss_in
        if self.silent or (p > 0 and self._rng.random() < p):
            self.dropped_in += 1
            return True
        return False

    def drop_out(self) -> bool:
        """Whether to drop the packet about to be sent."""
        p = self.loss if self.loss_out is None else self.loss_out
        if self.silent or (p > 0 and self._rng.random() < p):
            self.dropped_out += 1
            return True
        return False
