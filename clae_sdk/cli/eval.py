"""``clae eval``: deterministic evaluation of a policy (noise off, fixed seeds)."""

from __future__ import annotations

import json
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from clae_sdk.eval import DEFAULT_BATCH, DEFAULT_SEED
from clae_sdk.telemetry.options import TelemetryOptions, with_telemetry_options

LABELS = {
    "collision_free_rate": "collision-free rate (episodes)",
    "success_rate": "success rate (robots)",
    "goal_distance": "mean final goal distance (m)",
    "time_to_goal": "mean time to goal (s)",
    "reached": "robots that reached the goal",
    "episodes": "episodes",
}


@with_telemetry_options
def evaluate(
    policy: Annotated[str, typer.Option(help="Registered policy name or checkpoint dir.")] = "base",
    scenario: Annotated[str, typer.Option(help="Registered scenario.")] = "o_random",
    episodes: Annotated[int, typer.Option(min=1)] = 1000,
    seed: int = DEFAULT_SEED,
    batch: Annotated[int, typer.Option(min=1, help="Episodes simulated at once.")] = DEFAULT_BATCH,
    device: Annotated[str, typer.Option(help="cpu, cuda or auto.")] = "cpu",
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object on stdout.")] = False,
    *,
    telemetry: TelemetryOptions,
) -> None:
    """Collision-free rate, success rate, goal distance and time to goal of a policy."""
    from clae_sdk.cli.options import check_choice
    from clae_sdk.device import resolve_device
    from clae_sdk.eval import evaluate_policy
    from clae_sdk.plugins import get_registry
    from clae_sdk.policies.loading import load_policy_spec
    from clae_sdk.telemetry.options import build_publisher
    from clae_sdk.telemetry.sim_stream import SimTelemetry

    check_choice(scenario, get_registry().names("scenarios"), "--scenario")
    torch_device = resolve_device(device)
    module = load_policy_spec(policy, torch_device)
    publisher = build_publisher(telemetry, config={"command": "eval", "policy": policy,
                                                   "scenario": scenario, "seed": seed})
    try:
        metrics = evaluate_policy(
            module, scenario, episodes, seed=seed, batch=batch, device=torch_device,
            progress=not as_json, telemetry=SimTelemetry(publisher) if publisher else None,
        ).as_dict()
    finally:
        if publisher is not None:
            publisher.close()
    if as_json:
        print(json.dumps({"policy": policy, "scenario": scenario, "seed": seed, **metrics}))
        return
    table = Table(title=f"{policy} on {scenario} ({episodes} deterministic episodes)")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in metrics.items():
        shown = f"{value:.4f}" if isinstance(value, float) else str(value)
        table.add_row(LABELS.get(key, key), shown)
    Console().print(table)
