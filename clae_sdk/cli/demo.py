"""``clae demo BEHAVIOR``: base vs the shipped CLAE policy, with metrics and pictures."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from clae_sdk.eval import DEFAULT_SEED


def demo(
    behavior: Annotated[str, typer.Argument(
        help="Behavior with shipped artifacts (velocity, formation, stealth).")] = "velocity",
    out: Annotated[Path | None, typer.Option(
        metavar="DIR",
        help="Where the pictures and metrics go (default: demo_out/BEHAVIOR).")] = None,
    episodes: Annotated[int, typer.Option(min=1, help="Deterministic episodes per method.")
                        ] = 32,
    seed: int = DEFAULT_SEED,
    seconds: Annotated[float, typer.Option(min=0.1, help="Episode length (s).")] = 15.0,
) -> None:
    """Steer the base policy with the shipped artifacts: print base vs CLAE metrics, write
    a top-down picture of the first episode (velocity: also per-axis velocity traces)."""
    from rich.console import Console
    from rich.table import Table

    from clae_sdk.cli.eval import LABELS
    from clae_sdk.demo import behavior_demo
    from clae_sdk.shipping import shipped_run

    if shipped_run(behavior, "clae") is None:
        from clae_sdk.runfile.reproduce import shipped_behaviors

        ready = [b for b in shipped_behaviors() if shipped_run(b, "clae") is not None]
        raise typer.BadParameter(f"no shipped CLAE artifacts for {behavior!r}; available: "
                                 f"{', '.join(ready) or '(none)'}", param_hint="BEHAVIOR")
    out = out or Path("demo_out") / behavior
    results = behavior_demo(behavior, out, episodes=episodes, seed=seed, seconds=seconds)
    by_scenario = results if "base" not in results else {None: results}
    console = Console()
    for scenario, methods in by_scenario.items():
        where = f" in {scenario}" if scenario else ""
        table = Table(title=f"{behavior}{where}: base vs CLAE ({episodes} deterministic "
                            "episodes)")
        table.add_column("metric")
        for name in methods:
            table.add_column(name, justify="right")
        keys = [k for k in LABELS if k in methods["base"] and k != "episodes"]
        keys += [k for k, v in methods["base"].items()
                 if k not in LABELS and isinstance(v, float)]
        for key in keys:
            table.add_row(LABELS.get(key, key), *(f"{r[key]:.4f}" for r in methods.values()))
        console.print(table)
    pictures = ", ".join(str(p) for p in sorted(out.glob("*.png")))
    print(f"wrote {pictures} and {out / 'metrics.json'}")
