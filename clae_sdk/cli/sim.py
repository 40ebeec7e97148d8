"""``clae sim``: run simulated episodes with a simple policy and save records and pictures."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from clae_sdk.telemetry.options import TelemetryOptions, with_telemetry_options

app = typer.Typer(help="Simulate episodes.", no_args_is_help=True)


@app.callback()
def _group() -> None:
    """Simulate episodes."""


@app.command()
@with_telemetry_options
def run(
    scenario: Annotated[str, typer.Option(help="Registered scenario name.")] = "o_random",
    policy: Annotated[str, typer.Option(
        help="A registered policy (base, expert, hover, random) or a checkpoint dir.")] = "hover",
    episodes: Annotated[int, typer.Option(min=1, help="Episodes, simulated as one batch.")] = 1,
    seed: Annotated[int, typer.Option(help="World and noise seed.")] = 0,
    out: Annotated[Path, typer.Option(metavar="DIR", help="Output directory.")] = Path("sim_out"),
    gif: Annotated[bool, typer.Option(help="Also write an animated GIF per episode.")] = False,
    seconds: Annotated[float, typer.Option(min=0.01, help="Episode length (s).")] = 15.0,
    drones: Annotated[int, typer.Option(min=1, help="Drones per world.")] = 8,
    noise: Annotated[bool, typer.Option(help="Training noise (off: deterministic).")] = False,
    realtime: Annotated[bool, typer.Option(help="Pace the run at wall-clock speed.")] = False,
    *,
    telemetry: TelemetryOptions,
) -> None:
    """Run episodes and write episode_XXX.npz and episode_XXX.png (and .gif) to OUT."""
    import torch

    from clae_sdk.cli.options import check_choice
    from clae_sdk.plugins import get_registry
    from clae_sdk.policies.loading import load_policy_spec
    from clae_sdk.sim.core import Simulator
    from clae_sdk.sim.render import render_gif, render_png
    from clae_sdk.sim.rollout import env_record, rollout, save_record
    from clae_sdk.telemetry.options import build_publisher
    from clae_sdk.telemetry.sim_stream import SimTelemetry

    check_choice(scenario, get_registry().names("scenarios"), "--scenario")
    policy_fn = torch.no_grad()(load_policy_spec(policy, seed=seed))
    sim = Simulator(episodes, drones, scenario, noise=noise, seed=seed, episode_seconds=seconds)
    publisher = build_publisher(telemetry, config={"command": "sim run", "scenario": scenario,
                                                   "policy": policy, "seed": seed})
    stream = SimTelemetry(publisher, realtime=realtime) if publisher else None
    try:
        record = rollout(sim, policy_fn, telemetry=stream)
    finally:
        if publisher is not None:
            publisher.close()
    for k in range(episodes):
        one = env_record(record, k)
        stem = out / f"episode_{k:03d}"
        save_record(one, stem.with_suffix(".npz"))
        render_png(one, stem.with_suffix(".png"))
        if gif:
            render_gif(one, stem.with_suffix(".gif"))
        success = one["success"][0]
        typer.echo(f"{stem}.npz: {int(success.sum())}/{success.size} drones succeeded, "
                   f"collision-free: {bool(one['collision_free'][0])}, mean goal distance "
                   f"{float(one['goal_distance'].mean()):.2f} m")
