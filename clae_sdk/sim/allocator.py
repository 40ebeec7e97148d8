"""Optional glibc allocator tuning for CPU runs: keep freed memory for reuse.

A step allocates a few large temporaries (the SDF grid, pair tensors, the observations).
By default glibc returns such blocks to the OS and maps fresh pages for the next step, and
the page faults cost as much as the arithmetic, more so inside virtual machines. Raising the
mmap and trim thresholds keeps the pages in the process. This changes process-wide
``malloc`` behaviour (like using jemalloc or tcmalloc would), so it is opt-in.
"""

from __future__ import annotations

import ctypes
import ctypes.util

M_TRIM_THRESHOLD = -1
M_TOP_PAD = -2
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_MAX = 32 * 1024 * 1024  # glibc's upper limit on 64-bit systems


def keep_freed_memory(trim_threshold: int = 1 << 30) -> bool:
    """Tune glibc ``malloc`` to reuse freed memory; returns False where that is impossible."""
    name = ctypes.util.find_library("c")
    if name is None:
        return False
    try:
        libc = ctypes.CDLL(name)
        ok = libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_MAX)
        ok &= libc.mallopt(M_TRIM_THRESHOLD, trim_threshold)
        ok &= libc.mallopt(M_TOP_PAD, 64 * 1024 * 1024)
    except (OSError, AttributeError):  # not glibc
        return False
    return bool(ok)
