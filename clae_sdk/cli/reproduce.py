"""``clae reproduce BEHAVIOR``: run the shipped run files of a paper table and print it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from clae_sdk.cli.runfile import QUICK_HELP, RAY_HELP


def reproduce(
    behavior: Annotated[str, typer.Argument(
        help="Behavior with shipped run files (velocity, formation, stealth), 'ablations' "
             "(on formation, after it), or 'all'.")],
    out: Annotated[Path | None, typer.Option(
        help="Output directory (default: runs/reproduce/BEHAVIOR, -quick with --quick; "
             "'all': runs/reproduce (runs/reproduce-quick), one subdirectory each).")
    ] = None,
    quick: Annotated[bool, typer.Option(help=QUICK_HELP)] = False,
    resume: Annotated[bool, typer.Option(
        help="Continue: skip the stages whose outputs exist.")] = False,
    docs: Annotated[Path | None, typer.Option(
        help="Also copy the figures (OUT/figures) here as BEHAVIOR_NAME.png, e.g. "
             "docs/images for the results page.")] = None,
    jobs: Annotated[int | None, typer.Option(
        help="At most N stages at once, each in a worker at its run file's threads "
             "(default: the behavior's reproduce.toml 'jobs', 1 if it gives none; with "
             "--ray, as many as the cluster takes). 1 without --ray: one run after "
             "another in this process. The results do not depend on it.", min=1)] = None,
    ray: Annotated[str | None, typer.Option(help=RAY_HELP, metavar="ADDRESS")] = None,
) -> None:
    """Collect -> SAE -> probe -> train -> eval for every method of BEHAVIOR's table
    ((a) velocity, (b) formation, (c) stealth), sharing the data, SAE and probe; prints the
    table and writes OUT/table_<letter>.md/.json and the figures (OUT/figures: base vs
    CLAE from above, the velocity traces, the learning curves). 'all' runs every behavior in
    turn, each into OUT/BEHAVIOR (with --resume, the finished stages of each are not
    redone)."""
    from clae_sdk.cli.eval import print_table
    from clae_sdk.runfile.reproduce import manifest_title, shipped_behaviors
    from clae_sdk.runfile.reproduce import reproduce as run_all
    from clae_sdk.steering.table import table_stem

    suffix = "-quick" if quick else ""
    if behavior == "all":
        root = out or Path("runs") / f"reproduce{suffix}"
        todo = [(name, root / name) for name in shipped_behaviors()]
    else:
        todo = [(behavior, out or Path("runs") / "reproduce" / f"{behavior}{suffix}")]
    for name, where in todo:
        results = run_all(name, where, quick=quick, resume=resume, echo=typer.echo, docs=docs,
                          jobs=jobs, ray=ray, use_ray=ray is not None)
        print_table(results, where / table_stem(name), manifest_title(name))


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
