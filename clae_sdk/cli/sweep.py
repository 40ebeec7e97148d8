"""``clae sweep RUN.toml --grid SECTION.FIELD=V1,V2``: a run file over a grid, the best
point chosen under the base's CF / SR limits (see docs/runs.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from clae_sdk.cli.runfile import JOBS_HELP, QUICK_HELP, RAY_HELP


def sweep(
    file: Annotated[Path, typer.Argument(help="Run file (TOML).", metavar="RUN.toml")],
    grid: Annotated[list[str], typer.Option(
        help="One axis of the grid, SECTION.FIELD=V1,V2,... (TOML values, as --set takes "
             "them); repeatable: every combination runs.")],
    out: Annotated[Path | None, typer.Option(
        help="Sweep directory (default: runs/sweep/STEM): OUT/p<i> per point, OUT/base, "
             "OUT/sweep.json and OUT/sweep.md.")] = None,
    method: Annotated[str | None, typer.Option(
        help="The evaluated method to rank (default: the run's trained method, else its "
             "first).")] = None,
    quick: Annotated[bool, typer.Option(help=QUICK_HELP)] = False,
    resume: Annotated[bool, typer.Option(
        help="Continue: skip the stages whose outputs exist.")] = False,
    set_: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a field of the file for every point, SECTION.FIELD=VALUE; "
                      "repeatable.")] = None,
    ray: Annotated[str | None, typer.Option(help=RAY_HELP, metavar="ADDRESS")] = None,
    jobs: Annotated[int | None, typer.Option(help=JOBS_HELP, min=1)] = None,
) -> None:
    """Run RUN.toml at every point of the grid (and the base policy), write one table of
    the results with each point's run directory, and pick the best point whose
    collision-free and success rates stay within the base's limits (as \\[steer]
    candidates picks a seed)."""
    from clae_sdk.runfile.sweep import run_sweep, table_markdown

    where = out or Path("runs") / "sweep" / file.stem
    table = run_sweep(file, grid, where, quick=quick, overrides=set_, method=method, ray=ray,
                      use_ray=ray is not None, jobs=jobs, resume=resume, echo=typer.echo)
    typer.echo(table_markdown(table), nl=False)
    typer.echo(f"chosen: {table['chosen']} ({table['metric']} of {table['method']}; "
               f"{'within' if table['feasible'] else 'outside'} the base's CF / SR limits); "
               f"table in {where / 'sweep.md'} and {where / 'sweep.json'}")
