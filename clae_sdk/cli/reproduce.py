"""``clae reproduce BEHAVIOR``: run the shipped run files of a paper table and print it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from clae_sdk.cli.runfile import QUICK_HELP


def reproduce(
    behavior: Annotated[str, typer.Argument(help="Behavior with shipped run files (velocity).")],
    out: Annotated[Path | None, typer.Option(
        help="Output directory (default: runs/reproduce/BEHAVIOR, -quick with --quick).")
    ] = None,
    quick: Annotated[bool, typer.Option(help=QUICK_HELP)] = False,
    resume: Annotated[bool, typer.Option(
        help="Continue: skip the stages whose outputs exist.")] = False,
) -> None:
    """Collect -> SAE -> probe -> train -> eval for every method of BEHAVIOR's table
    ((a) velocity, (b) formation, (c) stealth), sharing the data, SAE and probe; prints the
    table and writes OUT/table_<letter>.md/.json."""
    from clae_sdk.cli.eval import print_table
    from clae_sdk.runfile.reproduce import reproduce as run_all
    from clae_sdk.steering.table import table_stem

    out = out or Path("runs") / "reproduce" / (f"{behavior}-quick" if quick else behavior)
    results = run_all(behavior, out, quick=quick, resume=resume, echo=typer.echo)
    print_table(results, out / table_stem(behavior))


def ship(
    behavior: Annotated[str, typer.Argument(help="Behavior with shipped run files (velocity).")],
    run_dir: Annotated[Path, typer.Argument(help="A 'clae reproduce BEHAVIOR' output directory.")],
) -> None:
    """Copy the SAE, probe, steering policies, linear probe and results of a reproduce
    output into the package (clae_sdk/artifacts/BEHAVIOR), for 'clae eval' and the demo."""
    from clae_sdk.runfile.reproduce import shipped_runs
    from clae_sdk.shipping import ship as ship_runs

    runs = [path.stem for path in shipped_runs(behavior)]
    target = ship_runs(behavior, run_dir, runs)
    typer.echo(f"shipped {', '.join(runs)} from {run_dir} to {target}")
