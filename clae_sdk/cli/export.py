"""``clae export firmware``: the C weights header for the onboard core (``firmware/``)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="Export models for other runtimes.", no_args_is_help=True)


@app.callback()
def _group() -> None:
    """Export models for other runtimes."""


@app.command()
def firmware(
    bundle: Annotated[Path, typer.Option(
        help="Run directory (policy/, sae/ or the SAE steer/steer_config.json names, "
             "probe.json, steer/) or a shipped artifact.")],
    out: Annotated[Path, typer.Option(metavar="DIR", help="Directory for clae_weights.h.")],
) -> None:
    """Write OUT/clae_weights.h: static const float weights, sizes and a source hash."""
    from clae_sdk.export import export_firmware

    result = export_firmware(bundle, out)
    print(f"wrote {result.path} ({result.path.stat().st_size} bytes) from "
          f"{len(result.files)} source files, sha256 {result.sha256}")
