"""``clae base train``: the base-policy training recipe (DAgger on the expert pilot)."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path
from typing import Annotated

import typer

from clae_sdk.policies.checkpoint import SHIPPED_DIR
from clae_sdk.policies.dagger import BaseTrainConfig

app = typer.Typer(help="Train the frozen base policy.", no_args_is_help=True)
_DEFAULTS = BaseTrainConfig()


@app.command()
def train(
    out: Annotated[Path, typer.Option(metavar="DIR", help="Run directory.")] = Path("runs/base"),
    seed: int = _DEFAULTS.seed,
    iterations: Annotated[int, typer.Option(min=1)] = _DEFAULTS.iterations,
    envs: Annotated[int, typer.Option(min=1, help="Parallel worlds per rollout.")] = _DEFAULTS.envs,
    episode_seconds: Annotated[float, typer.Option(min=0.1)] = _DEFAULTS.episode_seconds,
    epochs: Annotated[int, typer.Option(min=1)] = _DEFAULTS.epochs,
    eval_episodes: Annotated[int, typer.Option(min=1)] = _DEFAULTS.eval_episodes,
    resume: Annotated[bool, typer.Option(help="Continue an interrupted run in OUT.")] = False,
    ship: Annotated[bool, typer.Option(
        help="Also install the result as the shipped 'base'.")] = False,
    device: Annotated[str, typer.Option(help="cpu, cuda or auto.")] = "cpu",
    threads: Annotated[int, typer.Option(
        min=1, help="Torch CPU threads; the shipped checkpoint was trained with 1, and the "
                    "same seed and thread count give the same weights.")] = 1,
) -> None:
    """Train the attention base policy by DAgger; writes OUT/policy and training curves."""

    from clae_sdk.device import resolve_device, torch_threads
    from clae_sdk.policies.dagger import train_base_policy
    from clae_sdk.policies.plots import plot_training

    cfg = dataclasses.replace(_DEFAULTS, seed=seed, iterations=iterations, envs=envs,
                              episode_seconds=episode_seconds, epochs=epochs,
                              eval_episodes=eval_episodes, device=str(resolve_device(device)))
    with torch_threads(threads):
        history = train_base_policy(out, cfg, resume=resume)
    plot_training(history, out / "training_curves.png")
    if ship:
        shutil.copytree(out / "policy", SHIPPED_DIR, dirs_exist_ok=True)
        print(f"shipped as {SHIPPED_DIR}")
    last = history[-1]
    print(f"saved {out / 'policy'}: CF {last['collision_free_rate']:.3f} "
          f"SR {last['success_rate']:.3f} on {cfg.eval_episodes} evaluation episodes")
