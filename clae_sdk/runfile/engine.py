"""Running the stages of several run invocations as a graph, on workers.

An :class:`Invocation` is one ``clae run`` of a config (optionally only some of its
stages, optionally after other invocations). Within an invocation every stage waits for
the one before it, except the evaluations, which all wait for the last stage before them
and not for each other; an invocation's first stage waits for every stage of the
invocations it comes ``after``. Stages whose waits are over go to the workers as they
come free, in order, at most ``jobs`` at once (``None``: as many as the workers take).

The driver (this process) owns each run's ``config.toml`` (written when the invocation's
first stage is submitted), ``stages.json`` (stages recorded in plan order) and
``metrics.json`` (when its last stage is done); a worker runs one stage
(:func:`clae_sdk.runfile.worker.execute_stage`). The first failing stage stops the
submissions; the stages running finish, then a :class:`ClaeError` names the run, stage,
log and worker. Ctrl-C cancels the stages in flight. The workers are an
:class:`Executor`: Ray tasks (:mod:`~clae_sdk.runfile.ray_engine`) or, without Ray, a
local process pool (:mod:`~clae_sdk.runfile.pool_engine`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from clae_sdk.errors import ClaeError
from clae_sdk.runfile.config import RunConfig
from clae_sdk.runfile.context import RunContext
from clae_sdk.runfile.pipeline import Echo, StageLog, stage_list, stage_note, start_run_dir
from clae_sdk.runfile.worker import StageJob, StageOutcome


@dataclass(frozen=True)
class Invocation:
    """One run of ``cfg`` (its stages named in ``only``, or all) after the invocations
    whose indices ``after`` lists."""

    cfg: RunConfig
    resume: bool = False
    only: tuple[str, ...] | None = None
    after: tuple[int, ...] = ()


class Executor(Protocol):
    """Where stages run (a context manager: its workers live inside the ``with``):
    ``submit`` a job for a handle, ``wait`` for at least one of ``handles`` to finish
    (those finished), its ``outcome``, ``cancel`` the rest."""

    def __enter__(self) -> Executor: ...

    def __exit__(self, *exc: object) -> None: ...

    def submit(self, job: StageJob) -> Any: ...

    def wait(self, handles: Sequence[Any]) -> list[Any]: ...

    def outcome(self, handle: Any) -> StageOutcome: ...

    def cancel(self, handles: Sequence[Any]) -> None: ...


@dataclass
class _Run:
    """The driver's side of one invocation."""

    inv: Invocation
    names: list[str]
    outcomes: dict[str, StageOutcome] = field(default_factory=dict)
    recorded: int = 0
    ctx: RunContext | None = None
    log: StageLog | None = None
    summary: dict[str, Any] | None = None


def stage_waits(names: Sequence[str]) -> list[list[int]]:
    """For each stage of one invocation (in plan order), the stages it waits for."""
    waits: list[list[int]] = []
    last = -1  # the last stage that is not an evaluation
    for i, name in enumerate(names):
        if name.startswith("eval:"):
            waits.append([last] if last >= 0 else [])
        else:
            waits.append(list(range(last + 1, i)) + ([last] if last >= 0 else []))
            last = i
    return waits


def run_invocations(invocations: Sequence[Invocation], executor: Executor,
                    jobs: int | None = None, echo: Echo = print, progress: bool = True
                    ) -> list[dict[str, Any] | None]:
    """Run every invocation's stages on ``executor`` (module doc); each invocation's
    ``metrics.json`` summary (None for one with no stages)."""
    from clae_sdk.progress import progress_bar

    runs = [_Run(inv, [s.name for s in stage_list(inv.cfg, inv.only)]) for inv in invocations]
    todo = [(r, i) for r in range(len(runs)) for i in range(len(runs[r].names))]
    waits = {(r, i): ([(r, j) for j in w] + ([(a, j) for a in runs[r].inv.after
                                               for j in range(len(runs[a].names))]
                                              if not w else []))
             for r, run in enumerate(runs) for i, w in enumerate(stage_waits(run.names))}
    finished: set[tuple[int, int]] = set()
    running: dict[Any, tuple[int, int]] = {}
    failure: StageOutcome | None = None
    for run in runs:
        if not run.names:
            _start(run)
            run.summary = _finish(run, echo)
    with progress_bar(progress) as bar:
        tasks = [bar.add_task(run.inv.cfg.run.name, total=len(run.names), info="")
                 for run in runs]
        try:
            while todo or running:
                while failure is None and todo and (jobs is None or len(running) < jobs):
                    ready = next((k for k in todo if all(w in finished for w in waits[k])),
                                 None)
                    if ready is None:
                        break
                    todo.remove(ready)
                    handle = executor.submit(_job(runs[ready[0]], ready[1]))
                    running[handle] = ready
                    _show(bar, tasks, runs, running)
                if not running:
                    if failure is None and todo:
                        raise ClaeError(f"stages that cannot start: {todo}")
                    break
                for handle in executor.wait(list(running)):
                    r, i = running.pop(handle)
                    outcome = _outcome(executor, handle, runs[r], i)
                    runs[r].outcomes[runs[r].names[i]] = outcome
                    bar.advance(tasks[r])
                    if outcome.status == "failed":
                        failure = failure or outcome
                        echo(f"{outcome.run}: {outcome.stage}: failed on {outcome.worker}: "
                             f"{outcome.error} (log: {outcome.log})")
                        continue
                    finished.add((r, i))
                    _record(runs[r], echo)
                _show(bar, tasks, runs, running)
        except KeyboardInterrupt:
            executor.cancel(list(running))
            echo(f"interrupted: cancelled {len(running)} running stage(s)")
            raise
    if failure is not None:
        raise ClaeError(f"run {failure.run!r}: stage {failure.stage} failed on "
                        f"{failure.worker}: {failure.error} (log: {failure.log})")
    return [run.summary for run in runs]


def _job(run: _Run, i: int) -> StageJob:
    if run.ctx is None:
        _start(run)
    return StageJob(run.inv.cfg, run.names[i], f"[{i + 1}/{len(run.names)}]", run.inv.resume,
                    os.getcwd())


def _start(run: _Run) -> None:
    """The invocation's ``config.toml`` and stage log (as :func:`run_pipeline` starts)."""
    run.ctx = RunContext(run.inv.cfg, run.inv.resume, progress=False)
    start_run_dir(run.ctx)
    run.log = StageLog(run.ctx)


def _outcome(executor: Executor, handle: Any, run: _Run, i: int) -> StageOutcome:
    try:
        return executor.outcome(handle)
    except Exception as exc:  # noqa: BLE001 - a worker lost for good (retries used up)
        return StageOutcome(run.inv.cfg.run.name, run.names[i], "failed",
                            error=f"{type(exc).__name__}: {exc}",
                            log=str(run.ctx.paths.root / "logs") if run.ctx else "")


def _record(run: _Run, echo: Echo) -> None:
    """Log the stages done so far in plan order; write the summary after the last."""
    assert run.log is not None
    while run.recorded < len(run.names) and run.names[run.recorded] in run.outcomes:
        name = run.names[run.recorded]
        o = run.outcomes[name]
        run.log.record(name, o.status, o.seconds, o.output)
        run.recorded += 1
        echo(f"{o.run}: [{run.recorded}/{len(run.names)}] "
             f"{stage_note(name, o.status, o.seconds, o.output)} on {o.host or 'here'}")
    if run.recorded == len(run.names):
        run.summary = _finish(run, echo)


def _finish(run: _Run, echo: Echo) -> dict[str, Any]:
    from clae_sdk.runfile.report import write_report

    assert run.ctx is not None and run.log is not None
    summary = write_report(run.ctx, run.log.invocations[-1]["stages"])
    echo(f"run {run.inv.cfg.run.name!r}: summary in {run.ctx.paths.metrics}")
    return summary


def _show(bar: Any, tasks: list[Any], runs: list[_Run], running: dict[Any, tuple[int, int]]
          ) -> None:
    """Each run's bar names its stages in flight."""
    for r, task in enumerate(tasks):
        now = [runs[r].names[i] for rr, i in running.values() if rr == r]
        bar.update(task, info=", ".join(now))


def make_executor(ray: str | None, jobs: int | None, use_ray: bool) -> Executor:
    """Ray tasks when ``use_ray`` (``ray``: the address ``ray.init`` takes, None: a local
    Ray) or, when Ray is not asked for and not installed, a pool of ``jobs`` local
    processes."""
    from clae_sdk.runfile.ray_engine import RayExecutor, ray_installed

    if use_ray or ray_installed():
        return RayExecutor(ray)
    from clae_sdk.runfile.pool_engine import PoolExecutor

    return PoolExecutor(jobs or os.cpu_count() or 1)
