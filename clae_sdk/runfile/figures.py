"""The figures of a ``clae reproduce`` output, into ``OUT/figures``: the base policy
against the output's own CLAE policy (top-down pictures of the behavior's demo scenarios,
the velocity traces: :func:`clae_sdk.demo.comparison_figures`), and the learning curves
of the runs that trained (episodic return against simulator steps per robot: PPO's
agent-steps times the run's ``action_repeat``, so runs that act at different rates, such
as a steering policy at 10 Hz and a fine-tuned policy at 100 Hz, share the axis): one
``learning_curves.png`` of every such run, or, where the manifest groups them
(``[curves]``), one ``learning_curves_<group>.png`` per group. ``copy_figures`` puts them
into a docs folder as ``<behavior>_<name>.png``."""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Sequence
from pathlib import Path

from clae_sdk.runfile.config import RunConfig
from clae_sdk.steering.build import STEER_CONFIG

FIGURES = "figures"
LEARNING_CURVES = "learning_curves"


def learning_curves(runs: dict[str, Path], path: Path, title: str = "learning curves"
                    ) -> Path:
    """One line per run (label -> its steer directory, with ``scalars.csv``)."""
    from clae_sdk.steering.scalars import panel_grid, read_scalars, save_figure

    fig, (ax,) = panel_grid(1)
    fig.set_size_inches(7, 4)
    for label, steer in runs.items():
        record = json.loads((steer / STEER_CONFIG).read_text())
        repeat = int(record.get("action_repeat", 1))
        rows = [r for r in read_scalars(steer / "scalars.csv")
                if math.isfinite(r["episodic_return"])]
        ax.plot([r["global_step"] * repeat for r in rows], [r["episodic_return"] for r in rows],
                label=label)
    ax.set(xlabel="simulator steps (per robot, summed over robots)",
           ylabel="episodic return", title=title)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def _label(cfg: RunConfig) -> str:
    return cfg.eval.label or cfg.run.name


def reproduce_figures(behavior: str, configs: Sequence[RunConfig], out: Path,
                      episodes: int = 32, progress: bool = True,
                      curves: dict[str, list[str]] | None = None) -> list[Path]:
    """The figures of the runs ``configs`` of ``behavior`` (their outputs under ``out``);
    ``curves`` groups runs (by name) into learning-curve figures of their own. The pictures
    need a run named ``clae`` that steers ``behavior`` (not the ablations, which reuse
    formation's): at most ``episodes`` of its evaluation's length."""
    from clae_sdk.demo import comparison_figures
    from clae_sdk.runfile.context import RunContext
    from clae_sdk.steering.method_specs import MethodSpec, spec_from_run

    figures = Path(out) / FIGURES
    figures.mkdir(parents=True, exist_ok=True)
    steer = {cfg.run.name: (_label(cfg), RunContext(cfg).steer_dir) for cfg in configs}
    trained = {name: run for name, run in steer.items() if (run[1] / "scalars.csv").is_file()}
    groups = {f"{LEARNING_CURVES}_{g}": names for g, names in curves.items()} if curves else {
        LEARNING_CURVES: list(trained)}
    made = []
    for name, names in groups.items():
        runs = dict(trained[n] for n in names if n in trained)
        if runs:
            made.append(learning_curves(runs, figures / f"{name}.png",
                                        f"learning curves: {', '.join(runs)}"))
    clae = [cfg for cfg in configs if cfg.run.name == "clae" and cfg.steer.behavior == behavior]
    if clae and (steer["clae"][1] / "actor").is_dir():
        cfg = clae[0]
        spec = spec_from_run(MethodSpec("clae"), steer["clae"][1], behavior)
        comparison_figures(behavior, spec, figures, min(episodes, cfg.eval.episodes),
                           progress=progress, seconds=cfg.eval.episode_seconds)
        made += sorted(p for p in figures.glob("*.png")
                       if not p.name.startswith(LEARNING_CURVES))
    return made


def copy_figures(figures: Sequence[Path], behavior: str, docs: Path) -> list[Path]:
    """Copy ``figures`` into ``docs`` as ``<behavior>_<name>``."""
    docs.mkdir(parents=True, exist_ok=True)
    return [Path(shutil.copy2(f, docs / f"{behavior}_{f.name}")) for f in figures]
