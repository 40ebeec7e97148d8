"""Gymnasium spaces of one drone, shared by the PettingZoo and Gymnasium wrappers."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces


def observation_space(dim: int) -> spaces.Box:
    """Unbounded float32 box (QuadSwarm's observations are not normalized or clipped)."""
    return spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)


def action_space() -> spaces.Box:
    """Four normalized motor commands in [-1, 1]."""
    return spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
