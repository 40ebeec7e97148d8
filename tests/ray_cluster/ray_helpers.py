"""What the tests in tests/ray_cluster read from run directories."""

from __future__ import annotations

import json
from pathlib import Path


def numbers(path: Path) -> dict[str, float]:
    """The numbers of a result JSON file."""
    return {k: v for k, v in json.loads(path.read_text()).items()
            if isinstance(v, int | float)}


def log_headers(run_dir: Path) -> list[str]:
    """The attempt header lines of every stage log of a run directory."""
    return [line for log in sorted((run_dir / "logs").glob("*.log"))
            for line in log.read_text().splitlines() if line.startswith("--- ")]
