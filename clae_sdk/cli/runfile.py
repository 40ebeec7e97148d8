"""``clae run RUN.toml``: a whole experiment from one run file (see docs/runs.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

QUICK_HELP = "Scale every budget down (tests, smoke runs; see docs/runs.md)."
RAY_HELP = ("Run every stage as a Ray task on the Ray cluster at ADDRESS (as ray.init takes "
            "it: host:port, 'auto' for the one 'ray start' made here, 'local' to start a "
            "local Ray; --ray alone: 'local'); the run directory must be on storage every "
            "node shares. Needs pip install 'clae-sdk[ray]'.")
JOBS_HELP = "At most N stages at once (default: as many as the workers take)."


def run(
    file: Annotated[Path, typer.Argument(help="Run file (TOML).", metavar="RUN.toml")],
    out: Annotated[Path | None, typer.Option(
        help="Run directory (overrides \\[run] out of the file).")] = None,
    print_config: Annotated[bool, typer.Option(
        "--print-config", help="Print the resolved config (TOML, defaults filled in) and exit."
    )] = False,
    resume: Annotated[bool, typer.Option(
        help="Continue a run in OUT: skip the stages whose outputs exist.")] = False,
    quick: Annotated[bool, typer.Option(help=QUICK_HELP)] = False,
    set_: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a field of the file, SECTION.FIELD=VALUE (a TOML value, e.g. "
                      "steer.total_steps=8192 or steer.head=gaussian); repeatable.")] = None,
    ray: Annotated[str | None, typer.Option(help=RAY_HELP, metavar="ADDRESS")] = None,
    jobs: Annotated[int | None, typer.Option(help=JOBS_HELP, min=1)] = None,
) -> None:
    """Collect -> SAE -> probe -> steer -> eval, as RUN.toml says, into the run directory."""
    from clae_sdk.runfile import config_toml, load_run_config
    from clae_sdk.runfile.pipeline import run_pipeline

    cfg = load_run_config(file, out=out, quick=quick, overrides=set_)
    if print_config:
        typer.echo(config_toml(cfg), nl=False)
        return
    if ray is None and jobs is None:
        summary = run_pipeline(cfg, resume=resume, echo=typer.echo)
    else:
        from clae_sdk.runfile.engine import Invocation, make_executor, run_invocations

        with make_executor(ray, jobs, use_ray=ray is not None) as executor:
            summary = run_invocations([Invocation(cfg, resume)], executor, jobs,
                                      typer.echo)[0] or {"eval": {}}
    for method, metrics in summary["eval"].items():
        shown = ", ".join(f"{k} {v:.4g}" for k, v in metrics.items()
                          if isinstance(v, float))
        typer.echo(f"{method}: {shown}")
