"""The zenoh key layout of CLAE telemetry: everything of one run lives under ``clae/<run>``."""

from __future__ import annotations

import re

PREFIX = "clae"
_RUN_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")


def check_run(run: str, *, wildcard: bool = False) -> str:
    """Return ``run`` if it is a valid run name (or ``*`` when ``wildcard``), else raise."""
    if (wildcard and run == "*") or _RUN_NAME.match(run):
        return run
    raise ValueError(f"run name {run!r} must use only letters, digits, '_', '.' and '-'")


def state_key(run: str, robot: int) -> str:
    """``clae/<run>/cf<i>/state``: per-robot state stream."""
    return f"{PREFIX}/{run}/cf{robot}/state"


def alive_key(run: str, robot: int) -> str:
    """``clae/<run>/cf<i>/alive``: liveliness token of one robot."""
    return f"{PREFIX}/{run}/cf{robot}/alive"


def episode_key(run: str) -> str:
    """``clae/<run>/episode``: per-episode metrics."""
    return f"{PREFIX}/{run}/episode"


def world_key(run: str) -> str:
    """``clae/<run>/world``: obstacles and cameras (put on episode start, also a queryable)."""
    return f"{PREFIX}/{run}/world"


def config_key(run: str) -> str:
    """``clae/<run>/config``: the run configuration (put on open, also a queryable)."""
    return f"{PREFIX}/{run}/config"


def run_selector(run: str) -> str:
    """Every data key of ``run`` (``*`` for every run)."""
    return f"{PREFIX}/{run}/**"


def alive_selector(run: str) -> str:
    """Every robot liveliness token of ``run`` (``*`` for every run)."""
    return f"{PREFIX}/{run}/*/alive"


def run_of(key: str) -> str:
    """The run name in a telemetry key (``clae/<run>/...``)."""
    return key.split("/", 2)[1]


def robot_of(key: str) -> int | None:
    """The robot index of a ``.../cf<i>/...`` key, ``None`` for run-level keys."""
    parts = key.split("/")
    if len(parts) >= 4 and parts[2].startswith("cf") and parts[2][2:].isdigit():
        return int(parts[2][2:])
    return None
