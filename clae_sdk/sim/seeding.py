"""Deterministic seed derivation (SplitMix64), identical in every process and on every OS.

* step-noise generator: ``derive_seed(seed)``
* world of env ``i`` in episode ``e`` (counted since the last ``reset(seed=...)``):
  ``derive_seed(seed, e, i)``; its generator draws the scenario sample, then spawn noise.
"""

from __future__ import annotations

MASK64 = (1 << 64) - 1


def splitmix64(x: int) -> int:
    """One SplitMix64 output for state ``x`` (64-bit)."""
    x = (x + 0x9E3779B97F4A7C15) & MASK64
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & MASK64
    return x ^ (x >> 31)


def derive_seed(*parts: int) -> int:
    """A 63-bit seed mixing the integers ``parts`` in order."""
    h = 0
    for part in parts:
        h = splitmix64(h ^ (part & MASK64))
    return h >> 1
