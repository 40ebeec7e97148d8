"""``clae eval``: deterministic evaluation (noise off, fixed seeds) of a policy, or of a
steering method on a behavior (``--behavior B --method M``), and ``--table`` for the
paper's results table of a behavior from saved method results."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from clae_sdk.eval import DEFAULT_BATCH, DEFAULT_SEED
from clae_sdk.linear_probe import DEFAULT_RIDGE
from clae_sdk.steering.sweep import SWEEP_EPISODES
from clae_sdk.steering.table import RESULT_FIELDS
from clae_sdk.telemetry.options import TelemetryOptions, with_telemetry_options
from clae_sdk.telemetry.sim_stream import SimTelemetry

LABELS = {
    "collision_free_rate": "collision-free rate (episodes)",
    "success_rate": "success rate (robots)",
    "goal_distance": "mean final goal distance (m)",
    "time_to_goal": "mean time to goal (s)",
    "reached": "robots that reached the goal",
    "episodes": "episodes",
    "velocity_error": "velocity error |v - v*| (m/s)",
    "velocity_error_x": "velocity error x (m/s)",
    "velocity_error_y": "velocity error y (m/s)",
    "velocity_error_z": "velocity error z (m/s)",
    "formation_error": "formation error E_G (m)",
    "watchability": "Watchability (robot-camera events / episode)",
}
PANEL = "Steering methods"


def _option(text: str, *names: str, **kw: Any) -> Any:
    """An option of the steering-methods help panel."""
    return typer.Option(*names, help=text, rich_help_panel=PANEL, **kw)


@with_telemetry_options
def evaluate(
    policy: Annotated[str, typer.Option(help="Registered policy name or checkpoint dir.")] = "base",
    scenario: Annotated[str | None, typer.Option(
        help="Registered scenario (default: o_random, or the behavior's).")] = None,
    episodes: Annotated[int, typer.Option(min=1)] = 1000,
    seed: int = DEFAULT_SEED,
    batch: Annotated[int, typer.Option(min=1, help="Episodes simulated at once.")] = DEFAULT_BATCH,
    seconds: Annotated[float, typer.Option(min=0.01, help="Episode length (s).")] = 15.0,
    device: Annotated[str, typer.Option(help="cpu, cuda or auto.")] = "cpu",
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object on stdout.")] = False,
    behavior: Annotated[str | None, _option(
        "Evaluate a steering method on this registered behavior.")] = None,
    method: Annotated[str | None, _option(
        "base, sae, clae, fixed-scalar, linear-probe, multiplicative, fine-tune or scratch "
        "(needs --behavior); artifacts not given are the behavior's shipped ones.")] = None,
    sae: Annotated[Path | None, _option("SAE directory (clae, multiplicative, fixed-scalar).")
                   ] = None,
    latents: Annotated[str | None, _option(
        "Selected latents, e.g. 3,17,42 (fixed-scalar steers along the first).")] = None,
    probe: Annotated[Path | None, _option(
        "Probe result JSON whose selected latents to use (instead of --latents).")] = None,
    actor: Annotated[Path | None, _option("Steering policy directory (clae, multiplicative).")
                     ] = None,
    steer_run: Annotated[Path | None, _option(
        "A training run's steer dir: actor, SAE, latents, edit, policy, splice (or the "
        "policy a fine-tune / scratch run trained).",
        "--steer-run")] = None,
    splice: Annotated[str, _option(
        "reconstruction or error_preserving (clae, multiplicative with --actor).")
    ] = "reconstruction",
    alpha: Annotated[float | None, _option(
        "fixed-scalar step along the unit decoder direction (default: swept).")] = None,
    eta: Annotated[float | None, _option(
        "linear-probe perturbation norm limit (default: swept).")] = None,
    linear_probe: Annotated[Path | None, _option(
        "Linear probe directory (read, or written when fitting with --activations).",
        "--linear-probe")] = None,
    activations: Annotated[Path | None, _option(
        "Activation dataset to fit the linear probe on.")] = None,
    probe_target: Annotated[str, _option(
        "What the linear probe reads and its target column, COLUMN:TARGET.")
    ] = "velocity:reference_velocity",
    ridge: Annotated[float, _option("Ridge lambda of the linear-probe fit.", min=0.0)
                     ] = DEFAULT_RIDGE,
    sweep_episodes: Annotated[int, _option(
        "Episodes per value when sweeping alpha or eta (worlds of seed + 1).", min=1)
    ] = SWEEP_EPISODES,
    out: Annotated[Path | None, _option("Also write the JSON result here (for --table).",
                                        metavar="FILE")] = None,
    table: Annotated[list[Path] | None, _option(
        "Print and save the results table ((a) velocity, (b) formation, (c) stealth) from "
        "result JSON files or directories (repeatable).")
    ] = None,
    table_out: Annotated[Path | None, _option(
        "Where --table writes STEM.md and STEM.json (default: DIR/table_<letter>).",
        metavar="STEM")] = None,
    *,
    telemetry: TelemetryOptions,
) -> None:
    """Evaluate a policy (CF, SR, goal distance, time to goal), a steering method on a
    behavior (also the behavior's metrics), or print a results table from saved results."""
    from clae_sdk.cli.options import check_choice
    from clae_sdk.plugins import get_registry

    if table:
        print_table(table, table_out)
        return
    registry = get_registry()
    if scenario is not None:
        check_choice(scenario, registry.names("scenarios"), "--scenario")
    common = {"episodes": episodes, "seed": seed, "batch": batch, "seconds": seconds,
              "device": device, "as_json": as_json, "telemetry": telemetry}
    if behavior is None:
        if method is not None:
            raise typer.BadParameter("--method needs --behavior NAME", param_hint="--method")
        _evaluate_policy(policy, scenario or "o_random", **common)
        return
    from clae_sdk.shipping import with_shipped
    from clae_sdk.steering.method_specs import METHODS, MethodSpec

    check_choice(behavior, registry.names("behaviors"), "--behavior")
    check_choice(method or "base", list(METHODS), "--method")
    spec = _method_spec(MethodSpec(method=method or "base", policy=policy, sae=sae,
                                   actor=actor, splice=splice, alpha=alpha, eta=eta,
                                   linear_probe=linear_probe, activations=activations,
                                   ridge=ridge), latents, probe, steer_run, probe_target,
                        behavior)
    _evaluate_method(with_shipped(spec, behavior), behavior, scenario, sweep_episodes, out,
                     **common)


def _method_spec(spec, latents: str | None, probe: Path | None, steer_run: Path | None,
                 probe_target: str, behavior: str):
    """``spec`` completed with the latents, the linear-probe target and a steer run."""
    from dataclasses import replace

    from clae_sdk.cli.options import check_choice, selected_latents
    from clae_sdk.edits import SPLICES
    from clae_sdk.linear_probe import ProbeTarget
    from clae_sdk.steering.method_specs import spec_from_run

    check_choice(spec.splice, list(SPLICES), "--splice")
    selected, source = selected_latents(latents, probe, required=False)
    spec = replace(spec, latents=selected, latents_option=source,
                   probe_target=ProbeTarget.parse(probe_target))
    return spec_from_run(spec, steer_run, behavior) if steer_run is not None else spec


def _evaluate_policy(policy: str, scenario: str, episodes: int, seed: int, batch: int,
                     seconds: float, device: str, as_json: bool,
                     telemetry: TelemetryOptions) -> None:
    """The plain policy evaluation."""
    from clae_sdk.device import resolve_device
    from clae_sdk.eval import evaluate_policy
    from clae_sdk.policies.loading import load_policy_spec

    torch_device = resolve_device(device)
    module = load_policy_spec(policy, torch_device)
    config = {"command": "eval", "policy": policy, "scenario": scenario, "seed": seed}
    with _sim_telemetry(telemetry, config) as stream:
        metrics = evaluate_policy(
            module, scenario, episodes, seed=seed, batch=batch, episode_seconds=seconds,
            device=torch_device, progress=not as_json, telemetry=stream).as_dict()
    if as_json:
        print(json.dumps({"policy": policy, "scenario": scenario, "seed": seed, **metrics}))
        return
    _print_metrics(f"{policy} on {scenario} ({episodes} deterministic episodes)", metrics)


def _evaluate_method(spec, behavior: str, scenario: str | None, sweep_episodes: int,
                     out: Path | None, episodes: int, seed: int, batch: int, seconds: float,
                     device: str, as_json: bool, telemetry: TelemetryOptions) -> None:
    """Build the method (sweeping alpha / eta if not given), evaluate, report."""
    from clae_sdk.atomic import atomic_write_text
    from clae_sdk.device import resolve_device
    from clae_sdk.plugins import get_registry
    from clae_sdk.steering.method_specs import evaluate_spec

    item = get_registry().get("behaviors", behavior)
    scenario = scenario or item.scenario
    torch_device = str(resolve_device(device))
    config = {"command": "eval", "behavior": behavior, "method": spec.method,
              "scenario": scenario, "seed": seed}
    with _sim_telemetry(telemetry, config) as stream:
        result = evaluate_spec(spec, item, episodes, seed, batch, scenario, torch_device,
                               seconds, sweep_episodes=sweep_episodes, progress=not as_json,
                               telemetry=stream)
    if out is not None:
        atomic_write_text(out, json.dumps(result, indent=2) + "\n")
    if as_json:
        print(json.dumps(result))
        return
    title = f"{spec.method} on {behavior}/{scenario} ({episodes} deterministic episodes)"
    _print_metrics(title, {k: v for k, v in result.items() if k not in RESULT_FIELDS})
    sweep_record = result["config"].get("sweep")
    if sweep_record is not None:
        Console().print(f"{sweep_record['parameter']} = {sweep_record['chosen']:g} chosen by "
                        f"a sweep over {len(sweep_record['rows'])} values "
                        f"({sweep_record['episodes']} episodes each, seed {sweep_record['seed']})")


@contextmanager
def _sim_telemetry(options: TelemetryOptions, config: dict[str, Any]
                   ) -> Iterator[SimTelemetry | None]:
    """A ``SimTelemetry`` when the telemetry flags ask for one; closes its publisher."""
    from clae_sdk.telemetry.options import build_publisher

    publisher = build_publisher(options, config=config)
    try:
        yield SimTelemetry(publisher) if publisher is not None else None
    finally:
        if publisher is not None:
            publisher.close()


def _print_metrics(title: str, metrics: dict[str, float]) -> None:
    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in metrics.items():
        shown = f"{value:.4f}" if isinstance(value, float) else str(value)
        table.add_row(LABELS.get(key, key), shown)
    Console().print(table)


def print_table(paths: list[Path], stem: Path | None, title: str | None = None) -> None:
    """The results table of ``paths`` (titled ``title``, default: the behavior's table):
    printed, and written as markdown and JSON."""
    from clae_sdk.steering.table import (
        HEADERS,
        format_value,
        load_results,
        table_rows,
        table_stem,
        table_title,
        write_table,
    )

    results = load_results(paths)
    if stem is None:
        first = Path(paths[0])
        stem = (first if first.is_dir() else first.parent) / table_stem(
            str(results[0].get("behavior")))
    md, js = write_table(results, stem)
    columns, rows = table_rows(results)
    table = Table(title=title or table_title(str(results[0].get("behavior"))))
    table.add_column("method")
    for column in columns:
        table.add_column(HEADERS.get(column, column), justify="right")
    for row in rows:
        table.add_row(row["method"], *(format_value(c, row[c]) for c in columns))
    Console().print(table)
    print(f"wrote {md} and {js}")
