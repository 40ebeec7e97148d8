"""Choosing a torch device: CPU by default, CUDA when asked for and present; and how many
CPU threads torch uses."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch

from clae_sdk.errors import ClaeError

DEVICES = ("cpu", "cuda", "auto")


def resolve_device(name: str = "cpu") -> torch.device:
    """``cpu``, ``cuda`` (must be available) or ``auto`` (CUDA if present, else CPU)."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda"):
        if not torch.cuda.is_available():
            raise ClaeError(f"device {name!r} asked for, but CUDA is not available; use cpu")
        return torch.device(name)
    if name == "cpu":
        return torch.device("cpu")
    raise ClaeError(f"unknown device {name!r}; accepted: {', '.join(DEVICES)}")


@contextmanager
def torch_threads(threads: int) -> Iterator[None]:
    """Run the block with ``threads`` torch CPU threads (0: leave torch's own setting), and
    set back the count of before afterwards. Float sums are split by thread, so the same
    seed trains the same weights only with the same count."""
    if threads < 0:
        raise ClaeError(f"threads must be >= 0 (0: torch's default), got {threads}")
    before = torch.get_num_threads()
    if threads:
        torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(before)
