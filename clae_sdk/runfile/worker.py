"""One stage of a run in a worker (a Ray task or a pool process): what it was, where it
ran, how it went.

The worker only writes the stage's own outputs (atomically, as in ``clae run``) and its
log, ``RUN/logs/<stage>.log`` (one header line per attempt: host, node, pid); the run's
``config.toml``, ``stages.json`` and ``metrics.json`` are the driver's
(:mod:`clae_sdk.runfile.engine`). A worker that dies mid-stage leaves no marker file, so a
retry or a later ``--resume`` runs the stage again.
"""

from __future__ import annotations

import contextlib
import os
import socket
import sys
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TextIO

from clae_sdk.runfile.config import RunConfig

LOGS_DIR = "logs"


@dataclass(frozen=True)
class StageJob:
    """What a worker runs: stage ``stage`` of ``cfg`` (label ``[i/n]``), in the driver's
    working directory ``cwd`` where that exists on the worker's machine."""

    cfg: RunConfig
    stage: str
    label: str
    resume: bool = False
    cwd: str = ""

    @property
    def run(self) -> str:
        return self.cfg.run.name


@dataclass(frozen=True)
class StageOutcome:
    """How a stage went (``status``: ``done``, ``skipped``, ``reused`` or ``failed``) and
    where: host name, node id (a Ray node's, else empty), process id, log file."""

    run: str
    stage: str
    status: str
    seconds: float = 0.0
    output: str = ""
    host: str = ""
    node: str = ""
    pid: int = 0
    log: str = ""
    error: str = ""

    @property
    def worker(self) -> str:
        """``host`` (and ``node <id>``, ``pid <pid>``) in words."""
        node = f", node {self.node}" if self.node else ""
        return f"{self.host or '?'}{node}, pid {self.pid or '?'}"


def stage_log(run_dir: str | Path, stage: str) -> Path:
    """The log file of ``stage`` in run directory ``run_dir``."""
    return Path(run_dir) / LOGS_DIR / f"{stage.replace(':', '_')}.log"


def node_id() -> str:
    """This worker's Ray node id, or '' outside Ray."""
    ray = sys.modules.get("ray")
    if ray is None or not ray.is_initialized():
        return ""
    return ray.get_runtime_context().get_node_id()


class _Tee:
    """A text stream writing to several streams."""

    def __init__(self, *streams: TextIO):
        self.streams = streams

    def write(self, text: str) -> int:
        for stream in self.streams:
            stream.write(text)
            stream.flush()
        return len(text)

    def flush(self) -> None:
        for stream in self.streams:
            stream.flush()


def where() -> dict[str, Any]:
    """This worker's host name, Ray node id ('' outside Ray) and process id."""
    return {"host": socket.gethostname(), "node": node_id(), "pid": os.getpid()}


def located(fn: Callable[..., Any], *args: Any) -> tuple[dict[str, Any], Any]:
    """``fn(*args)`` and :func:`where` it ran."""
    return where(), fn(*args)


def logged(mapper: Callable[..., list[Any]]) -> Callable[..., list[Any]]:
    """``mapper`` (``mapper(fn, calls)``, e.g. the blocks of an evaluation) printing where
    each call ran (into the stage's log)."""

    def run(fn: Callable[..., Any], calls: Sequence[tuple[Any, ...]]) -> list[Any]:
        results = mapper(located, [(fn, *args) for args in calls])
        for i, (at, _) in enumerate(results):
            print(f"block {i + 1}/{len(results)}: host {at['host']}, node {at['node'] or '-'}"
                  f", pid {at['pid']}")
        return [result for _, result in results]

    return run


def execute_stage(job: StageJob, blocks: int = 1,
                  mapper: Callable[..., list[Any]] | None = None) -> StageOutcome:
    """Run ``job``'s stage (reuse or skip it as ``clae run`` would), its lines into its log
    and prefixed with the run's name onto stdout; an error becomes a ``failed`` outcome.
    With a ``mapper`` (``mapper(fn, calls)``), an evaluation is split into at most
    ``blocks`` blocks run through it (:func:`~clae_sdk.runfile.stages.sharded`)."""
    from clae_sdk.device import torch_threads
    from clae_sdk.runfile.context import RunContext
    from clae_sdk.runfile.pipeline import after_stage, perform_stage, stage_list
    from clae_sdk.runfile.stages import sharded

    if job.cwd and os.path.isdir(job.cwd):
        os.chdir(job.cwd)  # relative policy directories as the driver names them
    ctx = RunContext(job.cfg, job.resume, progress=False)
    here = where()
    log_path = stage_log(ctx.paths.root, job.stage)
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "a") as log:
        log.write(f"--- {datetime.now(UTC).isoformat()} {job.run} {job.stage}: host "
                  f"{here['host']}, node {here['node'] or '-'}, pid {here['pid']}\n")
        log.flush()
        out = _Tee(log, _Prefixed(sys.stdout, f"{job.run}: "))
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out), \
                    torch_threads(job.cfg.run.threads):
                stage = next(s for s in stage_list(job.cfg) if s.name == job.stage)
                if mapper is not None:
                    stage = sharded(stage, blocks, logged(mapper))
                status, seconds, output = perform_stage(ctx, stage, print, job.label)
                after_stage(ctx, stage)
        except Exception as exc:  # noqa: BLE001 - reported with the run, stage and worker
            log.write(traceback.format_exc())
            return StageOutcome(job.run, job.stage, "failed", log=str(log_path),
                                error=_message(exc), **here)
    return StageOutcome(job.run, job.stage, status, seconds, output, log=str(log_path),
                        **here)


class _Prefixed:
    """A text stream that prefixes every line written to ``stream`` with ``prefix``."""

    def __init__(self, stream: TextIO, prefix: str):
        self.stream, self.prefix, self._fresh = stream, prefix, True

    def write(self, text: str) -> int:
        for piece in text.splitlines(keepends=True):
            self.stream.write((self.prefix if self._fresh else "") + piece)
            self._fresh = piece.endswith("\n")
        return len(text)

    def flush(self) -> None:
        self.stream.flush()


def _message(exc: BaseException) -> str:
    from clae_sdk.errors import ClaeError

    return str(exc) if isinstance(exc, ClaeError) else f"{type(exc).__name__}: {exc}"
