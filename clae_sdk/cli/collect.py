"""``clae collect``: record a policy's activations and probe columns from rollouts."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def collect(
    out: Annotated[Path, typer.Option(
        metavar="FILE", help="Output activation dataset (.safetensors).")],
    policy: Annotated[str, typer.Option(help="Registered policy name or checkpoint dir.")] = "base",
    scenario: Annotated[str, typer.Option(help="Registered scenario.")] = "o_random",
    steps: Annotated[int, typer.Option(min=1, help="Control steps per env.")] = 1500,
    envs: Annotated[int, typer.Option(min=1, help="Envs simulated at once.")] = 64,
    drones: Annotated[int, typer.Option(min=1, help="Drones per env.")] = 8,
    seed: Annotated[int, typer.Option(help="World and noise seed.")] = 0,
    every: Annotated[int, typer.Option(min=1, help="Keep every K-th step.")] = 1,
    behavior: Annotated[str | None, typer.Option(
        help="Registered behavior whose record columns are added.")] = None,
    noise: Annotated[bool, typer.Option(help="Training noise (off: deterministic).")] = True,
    seconds: Annotated[float, typer.Option(min=0.01, help="Episode length (s).")] = 15.0,
    device: Annotated[str, typer.Option(help="cpu, cuda or auto.")] = "cpu",
) -> None:
    """Roll out POLICY and write its activations, traj ids and probe columns to OUT."""
    from clae_sdk.cli.options import check_choice
    from clae_sdk.collect import CollectConfig, collect_activations
    from clae_sdk.plugins import get_registry

    registry = get_registry()
    check_choice(scenario, registry.names("scenarios"), "--scenario")
    if behavior is not None:
        check_choice(behavior, registry.names("behaviors"), "--behavior")
    cfg = CollectConfig(policy=policy, scenario=scenario, steps=steps, envs=envs, drones=drones,
                        seed=seed, every=every, noise=noise, behavior=behavior,
                        episode_seconds=seconds, device=device)
    data = collect_activations(cfg)
    data.save(out)
    typer.echo(f"{out}: {data.activations.shape[0]} rows of {data.activations.shape[1]}-d "
               f"'{data.metadata['point']}' activations, "
               f"{int(data.traj_id.unique().numel())} trajectories, "
               f"columns: {', '.join(sorted(data.columns))}")
