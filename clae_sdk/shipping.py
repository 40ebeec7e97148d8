"""Shipped steering artifacts: a behavior's reproduced runs, copied into the package.

``clae ship BEHAVIOR RUN_DIR`` copies what evaluation and the demo need from a
``clae reproduce BEHAVIOR`` output (one sub-directory per shipped run file) into
``clae_sdk/artifacts/<behavior>/``, with the same layout::

    <run>/sae/              cfg.json, sae_weights.safetensors, metrics.json
    <run>/probe.json        the selected latents
    <run>/steer/            steer_config.json (its SAE path made relative), actor/,
                            selection.json (when the run chose among seeds)
    <run>/linear_probe/     the fitted linear probe
    <run>/eval/<m>.json     the 1000-episode results (and the swept alpha / eta)
    table_<letter>.json, .md (steering.table.table_stem: a velocity, b formation, c stealth)

Training logs, checkpoints and activation datasets stay behind. ``clae eval --behavior
B --method M`` uses these files when no artifact is given on the command line.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

from clae_sdk.errors import ClaeError
from clae_sdk.runfile.context import RunPaths
from clae_sdk.steering.build import STEER_CONFIG, record_sae
from clae_sdk.steering.candidates import SELECTION_FILE
from clae_sdk.steering.table import table_stem

ARTIFACTS_DIR = Path(__file__).resolve().parent / "artifacts"
SAE_FILES = ("cfg.json", "sae_weights.safetensors", "metrics.json")


def shipped_dir(behavior: str) -> Path:
    """Where the shipped artifacts of ``behavior`` live (may not exist)."""
    return ARTIFACTS_DIR / behavior


def shipped_run(behavior: str, run: str) -> RunPaths | None:
    """The shipped run ``run`` of ``behavior``, or ``None`` when none ships."""
    root = shipped_dir(behavior) / run
    return RunPaths(root) if root.is_dir() else None


def require_shipped(behavior: str, run: str, what: str) -> RunPaths:
    """:func:`shipped_run`, or an error saying which option to give instead."""
    paths = shipped_run(behavior, run)
    if paths is None:
        raise ClaeError(f"no shipped {run!r} artifacts for behavior {behavior!r} "
                        f"(looked in {shipped_dir(behavior) / run}); give {what}")
    return paths


def shipped_setting(behavior: str, run: str, method: str, key: str) -> Any:
    """A setting (``alpha``, ``eta``) recorded in a shipped evaluation result, or None."""
    paths = shipped_run(behavior, run)
    if paths is None or not paths.eval(method).is_file():
        return None
    return json.loads(paths.eval(method).read_text()).get("config", {}).get(key)


def _copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(src, dst)


def _ship_steer(src: RunPaths, dst: RunPaths, source_root: Path, final_steer: Path,
                target_root: Path) -> None:
    """Copy ``steer_config.json`` (SAE path rewritten relative to ``final_steer``, where
    the steer dir ends up), the actor and, when the run chose among seeds, its
    ``selection.json``."""
    record = json.loads((src.steer / STEER_CONFIG).read_text())
    sae = record_sae(src.steer, record)
    try:
        inside = sae.resolve().relative_to(source_root.resolve())
    except ValueError:
        raise ClaeError(f"{src.steer / STEER_CONFIG}: its SAE {sae} is outside the run "
                        f"directory {source_root}; ship a self-contained reproduce output"
                        ) from None
    record["sae"] = os.path.relpath(target_root / inside, final_steer)
    dst.steer.mkdir(parents=True, exist_ok=True)
    (dst.steer / STEER_CONFIG).write_text(json.dumps(record, indent=2) + "\n")
    for path in sorted((src.steer / "actor").iterdir()):
        _copy(path, dst.steer / "actor" / path.name)
    if (src.steer / SELECTION_FILE).is_file():
        _copy(src.steer / SELECTION_FILE, dst.steer / SELECTION_FILE)


def ship(behavior: str, source: Path, runs: list[str], target: Path | None = None) -> Path:
    """Copy the artifacts of ``runs`` (sub-directories of ``source``) into ``target``
    (default: the package's ``artifacts/<behavior>``); returns ``target``."""
    source = Path(source)
    target = Path(target) if target is not None else shipped_dir(behavior)
    missing = [run for run in runs if not (source / run).is_dir()]
    if missing:
        raise ClaeError(f"{source}: no run directory {', '.join(missing)}; run "
                        f"'clae reproduce {behavior} --out {source}' first")
    staging = target.with_name(target.name + ".shipping")
    shutil.rmtree(staging, ignore_errors=True)
    for run in runs:
        src, dst = RunPaths(source / run), RunPaths(staging / run)
        if src.sae.is_dir():
            for name in SAE_FILES:
                if (src.sae / name).is_file():
                    _copy(src.sae / name, dst.sae / name)
        if src.probe.is_file():
            _copy(src.probe, dst.probe)
        if (src.steer / STEER_CONFIG).is_file():
            _ship_steer(src, dst, source, RunPaths(target / run).steer, target)
        if src.linear_probe.is_dir():
            for path in sorted(src.linear_probe.iterdir()):
                _copy(path, dst.linear_probe / path.name)
        for path in sorted((src.root / "eval").glob("*.json")):
            _copy(path, dst.root / "eval" / path.name)
    for suffix in (".json", ".md"):
        table = source / f"{table_stem(behavior)}{suffix}"
        if table.is_file():
            _copy(table, staging / table.name)
    shutil.rmtree(target, ignore_errors=True)
    staging.rename(target)
    return target


def with_shipped(spec: Any, behavior: str) -> Any:
    """``spec`` (a :class:`~clae_sdk.steering.method_specs.MethodSpec`) with what it lacks
    taken from the shipped artifacts of ``behavior``: the SAE and latents of the shipped
    ``clae`` run, the shipped linear probe, and, with them (not with artifacts of one's own,
    for which a missing constant is swept), the ``alpha`` / ``eta`` their sweeps chose; a
    closed-loop method without an actor takes the shipped steer dir of its name."""
    from dataclasses import replace

    from clae_sdk.steering.build import probe_latents
    from clae_sdk.steering.method_specs import CLOSED_LOOP_EDITS, spec_from_run

    if spec.method in CLOSED_LOOP_EDITS and spec.actor is None:
        return spec_from_run(spec, shipped_steer_run(behavior, spec.method), behavior)
    run = spec.method.replace("-", "_")
    if spec.method in ("sae", "fixed-scalar") and spec.sae is None:
        clae = require_shipped(behavior, "clae", "--sae DIR")
        spec = replace(spec, sae=clae.sae)
        if spec.method == "fixed-scalar":  # the shipped constant belongs to the shipped SAE
            if not spec.latents:
                spec = replace(spec, latents=probe_latents(clae.probe),
                               latents_option=f"--probe {clae.probe}")
            if spec.alpha is None:
                spec = replace(spec, alpha=shipped_setting(behavior, run, spec.method, "alpha"))
    if spec.method == "linear-probe" and spec.linear_probe is None and spec.activations is None:
        spec = replace(spec, linear_probe=require_shipped(
            behavior, run, "--linear-probe DIR").linear_probe)
        if spec.eta is None:
            spec = replace(spec, eta=shipped_setting(behavior, run, spec.method, "eta"))
    return spec


def shipped_steer_run(behavior: str, method: str) -> Path:
    """The shipped steer dir of closed-loop ``method`` (``clae``, ``multiplicative``)."""
    return require_shipped(behavior, method, "--steer-run DIR or --actor DIR").steer
