"""``clae sim``: run simulated episodes with a simple policy and save records and pictures."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="Simulate episodes.", no_args_is_help=True)


@app.callback()
def _group() -> None:
    """Simulate episodes."""


@app.command()
def run(
    scenario: Annotated[str, typer.Option(help="Registered scenario name.")] = "o_random",
    policy: Annotated[str, typer.Option(
        help="A registered policy (base, expert, hover, random) or a checkpoint dir.")] = "hover",
    episodes: Annotated[int, typer.Option(min=1, help="Episodes, simulated as one batch.")] = 1,
    seed: Annotated[int, typer.Option(help="World and noise seed.")] = 0,
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("sim_out"),
    gif: Annotated[bool, typer.Option(help="Also write an animated GIF per episode.")] = False,
    seconds: Annotated[float, typer.Option(min=0.01, help="Episode length (s).")] = 15.0,
    drones: Annotated[int, typer.Option(min=1, help="Drones per world.")] = 8,
    noise: Annotated[bool, typer.Option(help="Training noise (off: deterministic).")] = False,
) -> None:
    """Run episodes and write episode_XXX.npz and episode_XXX.png (and .gif) to OUT."""
    import torch

    from clae_sdk.cli.options import check_choice
    from clae_sdk.plugins import get_registry
    from clae_sdk.policies.loading import load_policy_spec
    from clae_sdk.sim.core import Simulator
    from clae_sdk.sim.render import render_gif, render_png
    from clae_sdk.sim.rollout import env_record, rollout, save_record

    check_choice(scenario, get_registry().names("scenarios"), "--scenario")
    policy_fn = torch.no_grad()(load_policy_spec(policy, seed=seed))
    sim = Simulator(episodes, drones, scenario, noise=noise, seed=seed, episode_seconds=seconds)
    record = rollout(sim, policy_fn)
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
