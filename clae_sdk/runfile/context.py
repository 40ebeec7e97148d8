"""Where a run's files live, and what its stages share (config, behavior, artifact paths).

Run directory layout::

    config.toml               the resolved config (clae run --print-config)
    activations.safetensors   [collect]
    sae/                      [sae]: sae_weights.safetensors, cfg.json, history.json, metrics.json
    probe.json                [probe]
    steer/                    [steer]: steer_config.json, scalars.csv/.png, checkpoint.pt, actor/
                              (steer.candidates > 1: also candidates/seed_<s>/, selection.json)
    linear_probe/             the linear probe fitted for eval method linear-probe
    eval/<method>.json        one result per method (clae eval --out format)
    plots/                    sae_history.png, probe_scores.png, eval.png
    stages.json               what each invocation did with each stage
    metrics.json              the final summary

A section with a ``path`` uses that artifact instead of its own (relative paths start
from the run directory), so a run can reuse another run's data, SAE, probe or policy.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

from clae_sdk.behavior import Behavior
from clae_sdk.runfile.checks import run_path
from clae_sdk.runfile.config import RunConfig


def _file(name: str) -> property:
    """A property: ``root / name``."""
    return property(lambda self: self.root / name, doc=f"``root / {name!r}``")


@dataclass(frozen=True)
class RunPaths:
    """The files of run directory ``root``."""

    root: Path

    config = _file("config.toml")
    activations = _file("activations.safetensors")
    sae = _file("sae")
    probe = _file("probe.json")
    steer = _file("steer")
    linear_probe = _file("linear_probe")
    plots = _file("plots")
    stages = _file("stages.json")
    metrics = _file("metrics.json")

    def eval(self, method: str) -> Path:
        return self.root / "eval" / f"{method}.json"


def _reusable(section: str, own: str) -> property:
    """A property: the artifact ``[section] path`` names, else the run's own ``own``."""
    return property(lambda self: self.reused(section) or getattr(self.paths, own),
                    doc=f"``[{section}] path``, else ``paths.{own}``")


@dataclass
class RunContext:
    """One invocation of a run: its config, files and options."""

    cfg: RunConfig
    resume: bool = False
    progress: bool = True
    paths: RunPaths = field(init=False)

    def __post_init__(self) -> None:
        self.paths = RunPaths(Path(self.cfg.run.out))

    @cached_property
    def behavior(self) -> Behavior:
        """The registered behavior with the run's task weights."""
        from clae_sdk.plugins import get_registry
        from clae_sdk.runfile.task_weights import with_task_weights

        registered = get_registry().get("behaviors", self.cfg.steer.behavior)
        return with_task_weights(registered, self.cfg.steer.task_weights)

    @cached_property
    def device(self) -> str:
        from clae_sdk.device import resolve_device

        return str(resolve_device(self.cfg.run.device))

    def reused(self, section: str) -> Path | None:
        """The artifact a section's ``path`` names, if it names one."""
        given = self.cfg.section(section).path
        return run_path(self.cfg, given) if given is not None else None

    activations = _reusable("collect", "activations")
    sae_dir = _reusable("sae", "sae")
    probe_file = _reusable("probe", "probe")
    steer_dir = _reusable("steer", "steer")

    def latents(self) -> tuple[list[int], str]:
        """The latents to steer (``steer.latents`` or the probe's) and where they came from."""
        from clae_sdk.steering.build import probe_latents

        if self.cfg.steer.latents is not None:
            return list(self.cfg.steer.latents), f"{self.cfg.source}: steer.latents"
        return probe_latents(self.probe_file), f"probe {self.probe_file}"
