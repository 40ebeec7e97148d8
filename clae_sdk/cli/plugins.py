"""``clae plugins``: what is loaded, with versions, hooks and registrations."""

from __future__ import annotations

import json
from dataclasses import asdict
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table


def plugins(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
) -> None:
    """List loaded plugins: name, version, hooks and what each registered."""
    from clae_sdk.plugins import get_registry, list_plugins

    infos = list_plugins()
    if as_json:
        print(json.dumps({"plugins": [asdict(i) for i in infos],
                          "errors": get_registry().errors}, indent=2))
        return
    table = Table(title="clae plugins")
    for column in ("plugin", "version", "hooks", "registered"):
        table.add_column(column)
    for info in infos:
        table.add_row(info.name, info.version, "\n".join(info.hooks), "\n".join(info.registered))
    console = Console()
    console.print(table)
    for line in get_registry().errors:
        console.print(f"[red]error:[/red] {line}")
