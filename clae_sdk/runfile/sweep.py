"""``clae sweep RUN.toml --grid SECTION.FIELD=V1,V2 ...``: a run file over a grid.

Every point of the grid (the product of the ``--grid`` options, the first one outermost)
is the run file with those ``--set`` overrides, run into ``OUT/p<i>`` (named
``<stem>-p<i>``; relative ``path`` fields start from there, as in any run); ``OUT/base`` is
the file with ``eval.methods = ["base"]``, the base policy on the same evaluation worlds. All
of them run on the engine's workers at once (:mod:`clae_sdk.runfile.engine`). The sweep
then ranks the points' results of one method (default: the run's trained method, else its
first) by the behavior's first metric and picks the best whose collision-free and
success rates are within the base's limits, as ``[steer] candidates`` picks a seed
(:func:`clae_sdk.steering.sweep.choose`, ``SR_TOLERANCE``). ``OUT/sweep.json`` and
``OUT/sweep.md`` hold the table: each point's values, run directory and metrics.

The ranking uses each point's own evaluation (``eval.seed``'s worlds): to keep a choice
apart from the worlds a table reports, set ``eval.seed`` to other worlds for the sweep.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from clae_sdk.errors import ClaeError
from clae_sdk.runfile.config import RunConfig
from clae_sdk.runfile.context import RunPaths
from clae_sdk.runfile.load import load_run_config
from clae_sdk.runfile.pipeline import Echo

BASE_RUN = "base"


@dataclass(frozen=True)
class SweepPoint:
    """One point of the grid: its name (its run directory's), overrides and config."""

    name: str
    values: dict[str, str]
    cfg: RunConfig


def parse_grid(grid: list[str]) -> list[tuple[str, list[str]]]:
    """``["steer.lr=1e-3,3e-4", ...]`` as ``[("steer.lr", ["1e-3", "3e-4"]), ...]``."""
    axes = []
    for item in grid:
        key, sep, values = item.partition("=")
        parts = [v.strip() for v in values.split(",")]
        if not sep or "." not in key or not all(parts):
            raise ClaeError(f"--grid {item!r}: expected SECTION.FIELD=V1,V2,... "
                            "(e.g. steer.lr=1e-3,3e-4)")
        axes.append((key.strip(), parts))
    if not axes:
        raise ClaeError("clae sweep needs at least one --grid SECTION.FIELD=V1,V2,...")
    return axes


def sweep_points(file: Path, grid: list[str], out: Path, quick: bool = False,
                 overrides: list[str] | None = None) -> list[SweepPoint]:
    """Every point of the grid, each config checked, into ``out/p<i>``."""
    axes = parse_grid(grid)
    points = []
    for i, combo in enumerate(itertools.product(*(values for _, values in axes))):
        values = {key: value for (key, _), value in zip(axes, combo, strict=True)}
        sets = [*(overrides or []), f'run.name="{file.stem}-p{i}"',
                *(f"{k}={v}" for k, v in values.items())]
        points.append(SweepPoint(f"p{i}", values,
                                 load_run_config(file, out=out / f"p{i}", quick=quick,
                                                 overrides=sets)))
    return points


def ranked_method(cfg: RunConfig) -> str:
    """The method a sweep ranks by default: the trained one, else the first evaluated."""
    from clae_sdk.runfile.checks import trained_methods

    trained = trained_methods(cfg)
    return trained[0] if trained else cfg.eval.methods[0]


def behavior_metrics(result: dict[str, Any]) -> list[str]:
    """A result's behavior metrics, in order (the numbers beyond the general ones)."""
    from clae_sdk.metrics import GENERAL_METRICS

    return [k for k, v in result.items() if k not in (*GENERAL_METRICS, "seed")
            and isinstance(v, int | float) and not isinstance(v, bool)]


def sweep_table(points: list[SweepPoint], base: RunConfig, method: str) -> dict[str, Any]:
    """Each point's values, run directory and ``method``'s metrics, and the choice."""
    from clae_sdk.steering.sweep import CF_TOLERANCE, SR_TOLERANCE, choose

    def result(cfg: RunConfig, name: str) -> dict[str, Any]:
        path = RunPaths(Path(cfg.run.out)).eval(name)
        return json.loads(path.read_text())

    base_result = result(base, "base")
    results = [result(p.cfg, method) for p in points]
    metric = behavior_metrics(results[0])[0]
    rows = [{"point": i, **{k: r[k] for k in ("collision_free_rate", "success_rate", metric)}}
            for i, r in enumerate(results)]
    chosen, feasible = choose(rows, "point", metric, base_result["collision_free_rate"],
                              CF_TOLERANCE, base_sr=base_result["success_rate"],
                              sr_tolerance=SR_TOLERANCE)
    table = [{"point": p.name, **p.values, "run_dir": str(p.cfg.run.out),
              **{k: v for k, v in r.items() if k not in ("config", "behavior")}}
             for p, r in zip(points, results, strict=True)]
    return {"method": method, "metric": metric, "chosen": points[int(chosen)].name,
            "feasible": feasible, "cf_tolerance": CF_TOLERANCE, "sr_tolerance": SR_TOLERANCE,
            "base": {k: base_result[k] for k in ("collision_free_rate", "success_rate",
                                                 metric)},
            "base_dir": str(base.run.out), "rows": table}


def table_markdown(table: dict[str, Any]) -> str:
    """The sweep table as markdown, the chosen point marked."""
    keys = [k for k in table["rows"][0] if k not in ("method", "scenario", "run_dir")]
    keys.append("run_dir")
    lines = ["| " + " | ".join(keys) + " |", "|" + " --- |" * len(keys)]
    for row in table["rows"]:
        cells = [f"{row[k]:.4g}" if isinstance(row[k], float) else str(row[k]) for k in keys]
        if row["point"] == table["chosen"]:
            cells[0] = f"**{cells[0]}** (chosen)"
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def run_sweep(file: Path, grid: list[str], out: Path, quick: bool = False,
              overrides: list[str] | None = None, method: str | None = None,
              ray: str | None = None, use_ray: bool = False, jobs: int | None = None,
              resume: bool = False, echo: Echo = print) -> dict[str, Any]:
    """Run every point and the base (module doc); the table, also in ``out/sweep.*``."""
    from clae_sdk.atomic import atomic_write_text
    from clae_sdk.runfile.engine import Invocation, make_executor, run_invocations

    points = sweep_points(file, grid, out, quick, overrides)
    base = load_run_config(file, out=out / BASE_RUN, quick=quick,
                           overrides=[*(overrides or []), f'run.name="{file.stem}-base"',
                                      'eval.methods=["base"]'])
    method = method or ranked_method(points[0].cfg)
    if method not in points[0].cfg.eval.methods:
        raise ClaeError(f"--method {method}: not evaluated by {file} "
                        f"(eval.methods: {', '.join(points[0].cfg.eval.methods)})")
    echo(f"sweep of {file}: {len(points)} points and the base into {out}")
    with make_executor(ray, jobs, use_ray) as executor:
        run_invocations([Invocation(base, resume), *(Invocation(p.cfg, resume)
                                                     for p in points)], executor, jobs, echo)
    table = sweep_table(points, base, method)
    atomic_write_text(out / "sweep.json", json.dumps(table, indent=2) + "\n")
    atomic_write_text(out / "sweep.md", table_markdown(table))
    return table
