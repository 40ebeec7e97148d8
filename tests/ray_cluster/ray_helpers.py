"""What the tests in tests/ray_cluster start and read from run directories."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path


def numbers(path: Path) -> dict[str, float]:
    """The numbers of a result JSON file."""
    return {k: v for k, v in json.loads(path.read_text()).items()
            if isinstance(v, int | float)}


def log_headers(run_dir: Path) -> list[str]:
    """The attempt header lines of every stage log of a run directory."""
    return [line for log in sorted((run_dir / "logs").glob("*.log"))
            for line in log.read_text().splitlines() if line.startswith("--- ")]


def start_quick_clae_run(out: Path, address: str) -> subprocess.Popen:
    """``clae run`` of the shipped velocity clae run file, ``--quick``, into ``out`` on the
    cluster at ``address``, as a driver process of its own (output on its stdout)."""
    from clae_sdk.runfile.reproduce import RUNS_DIR

    return subprocess.Popen(
        [sys.executable, "-m", "clae_sdk", "run", str(RUNS_DIR / "velocity" / "clae.toml"),
         "--quick", "--out", str(out), "--ray", address],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def steer_worker_pid(run_dir: Path) -> int:
    """The pid of the worker that runs (or last ran) the steer stage, from its log."""
    header = [h for h in log_headers(run_dir) if " steer: " in h][-1]
    return int(header.rsplit("pid ", 1)[1])
