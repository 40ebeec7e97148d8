"""Choosing a torch device: CPU by default, CUDA when asked for and present."""

from __future__ import annotations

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
