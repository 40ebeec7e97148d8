"""Running a run file's stages into its run directory (``clae run``).

The resolved config is written to ``config.toml`` first. A directory that already holds
a run is only continued with ``resume=True``, and only with the same config (the device
and output directory may differ): stages whose output is there are skipped, the others
run (a stage writes its output atomically, so a stage that was cut off runs again; PPO
continues from its checkpoint). Every invocation appends what it did with each stage to
``stages.json``; the summary ``metrics.json`` and the plots are rewritten at the end.
"""

from __future__ import annotations

import json
import time
import tomllib
from collections.abc import Callable, Collection
from datetime import UTC, datetime
from typing import Any

from clae_sdk.errors import ClaeError
from clae_sdk.runfile.checks import check_sae_size, known_d_sae
from clae_sdk.runfile.config import RunConfig
from clae_sdk.runfile.context import RunContext
from clae_sdk.runfile.render import config_toml
from clae_sdk.runfile.stages import Stage, stage_plan

MAY_CHANGE_ON_RESUME = {("run", "out"), ("run", "device"), ("run", "threads")}
Echo = Callable[[str], None]


def _is_default(section: str, key: str, value: Any) -> bool:
    from clae_sdk.runfile.schema import SECTIONS

    spec = SECTIONS.get(section)
    field = spec.field(key) if spec is not None else None
    return field is not None and field.default == value


def _changes(saved: dict[str, dict[str, Any]], now: dict[str, dict[str, Any]]) -> list[str]:
    changes = []
    for section in sorted(set(saved) | set(now)):
        old, new = saved.get(section, {}), now.get(section, {})
        for key in [*new, *(k for k in old if k not in new)]:
            if key not in old and _is_default(section, key, new[key]):
                continue  # a field newer than the saved config, at its default
            if (section, key) not in MAY_CHANGE_ON_RESUME and old.get(key) != new.get(key):
                changes.append(f"{section}.{key}: {old.get(key)!r} -> {new.get(key)!r}")
    return changes


def start_run_dir(ctx: RunContext) -> None:
    """Write ``config.toml``; an existing run needs ``resume`` and the same config."""
    from clae_sdk.atomic import atomic_write_text

    path = ctx.paths.config
    if path.exists():
        if not ctx.resume:
            raise ClaeError(f"{ctx.paths.root} already holds a run ({path}); pass --resume "
                            "to continue it, or choose another --out")
        try:
            saved = tomllib.loads(path.read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ClaeError(f"{path}: cannot read the saved config ({exc})") from None
        now = tomllib.loads(config_toml(ctx.cfg))
        changes = _changes(saved, now)
        if changes:
            raise ClaeError(f"{path}: cannot resume with a different config "
                            f"({'; '.join(changes)})")
    atomic_write_text(path, config_toml(ctx.cfg))


class StageLog:
    """``stages.json``: one entry per invocation, the status of each of its stages."""

    def __init__(self, ctx: RunContext):
        self.path = ctx.paths.stages
        try:
            self.invocations = json.loads(self.path.read_text())["invocations"]
        except (OSError, ValueError, KeyError, TypeError):
            self.invocations = []
        self.invocations.append({"started": datetime.now(UTC).isoformat(),
                                 "resume": ctx.resume, "stages": {}})

    def record(self, stage: str, status: str, seconds: float, output: str) -> None:
        from clae_sdk.atomic import atomic_write_text

        self.invocations[-1]["stages"][stage] = {"status": status,
                                                 "seconds": round(seconds, 3), "output": output}
        atomic_write_text(self.path, json.dumps({"invocations": self.invocations}, indent=2)
                          + "\n")


def _check_reused(ctx: RunContext, stage: Stage) -> str:
    path = stage.reused(ctx)
    if not (path / stage.marker).exists():
        raise ClaeError(f"{ctx.cfg.source}: {stage.section}.path: {path / stage.marker} not "
                        f"found (is {path} the output of an earlier run?)")
    return str(path)


def after_stage(ctx: RunContext, stage: Stage) -> None:
    """The check a finished stage allows: after ``sae`` the SAE size is known, so latents
    and k are checked before any steering."""
    if stage.name != "sae":
        return
    known = known_d_sae(ctx.cfg)
    if known is None:
        raise ClaeError(f"{ctx.cfg.source}: sae.path: {ctx.sae_dir} is not an SAE directory")
    check_sae_size(ctx.cfg, *known)


def perform_stage(ctx: RunContext, stage: Stage, echo: Echo, label: str
                  ) -> tuple[str, float, str]:
    """Reuse, skip or run one stage: its status (``reused``, ``skipped``, ``done``),
    seconds and output."""
    start = time.perf_counter()
    if stage.reused(ctx) is not None:
        status, output = "reused", _check_reused(ctx, stage)
    elif ctx.resume and stage.done(ctx):
        status, output = "skipped", str(stage.output(ctx))
    else:
        echo(f"{label} {stage.name}: running")
        stage.run(ctx)
        status, output = "done", str(stage.output(ctx))
    return status, time.perf_counter() - start, output


def stage_note(name: str, status: str, seconds: float, output: str) -> str:
    """The line that says what happened with a stage."""
    note = {"reused": "reusing", "skipped": "skipped, already in", "done": "done ->"}[status]
    return f"{name}: {note} {output}" + (f" ({seconds:.1f} s)" if status == "done" else "")


def run_stage(ctx: RunContext, stage: Stage, log: StageLog, echo: Echo, label: str) -> None:
    """Reuse, skip or run one stage, and log what happened."""
    status, seconds, output = perform_stage(ctx, stage, echo, label)
    log.record(stage.name, status, seconds, output)
    echo(f"{label} {stage_note(stage.name, status, seconds, output)}")


def stage_list(cfg: RunConfig, only: Collection[str] | None = None) -> list[Stage]:
    """The stages of ``cfg`` that an invocation runs (all, or those named in ``only``)."""
    return [s for s in stage_plan(cfg) if only is None or s.name in only]


def run_pipeline(cfg: RunConfig, resume: bool = False, progress: bool = True,
                 echo: Echo = print, only: Collection[str] | None = None) -> dict[str, Any]:
    """Run every stage of ``cfg`` (or those named in ``only``) into ``cfg.run.out``;
    returns the ``metrics.json`` summary."""
    from clae_sdk.device import torch_threads
    from clae_sdk.runfile.report import write_report

    ctx = RunContext(cfg, resume, progress)
    start_run_dir(ctx)
    log = StageLog(ctx)
    plan = stage_list(cfg, only)
    echo(f"run {cfg.run.name!r} ({cfg.source}) -> {ctx.paths.root}")
    with torch_threads(cfg.run.threads):
        for i, stage in enumerate(plan, 1):
            run_stage(ctx, stage, log, echo, f"[{i}/{len(plan)}]")
            after_stage(ctx, stage)
    summary = write_report(ctx, log.invocations[-1]["stages"])
    echo(f"run {cfg.run.name!r}: summary in {ctx.paths.metrics}")
    return summary
