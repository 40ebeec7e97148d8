"""``clae steer train``: train a steering policy with PPO in the steering environment;
``clae steer diagnose``: check that a run file's reward gives PPO a signal to learn."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="Train steering policies, check their rewards.", no_args_is_help=True)

_OWN_OPTIONS = {"total_steps": "--steps", "num_steps": "--num-steps", "lr": "--lr",
                "head": "--head", "seed": "--seed", "device": "--device"}


@app.callback()
def _group() -> None:
    """Train steering policies, check their rewards."""


@app.command()
def train(
    sae: Annotated[Path, typer.Option(help="SAE directory.")],
    out: Annotated[Path, typer.Option(
        metavar="DIR", help="Run directory (scalars, checkpoint, actor).")],
    latents: Annotated[str | None, typer.Option(
        help="Selected latent indices, e.g. 3,17,42.")] = None,
    probe: Annotated[Path | None, typer.Option(
        help="Probe result JSON whose selected latents to use (instead of --latents).")] = None,
    behavior: Annotated[str, typer.Option(help="Registered behavior.")] = "velocity",
    edit: Annotated[str, typer.Option(help="Registered edit form.")] = "affine",
    policy: Annotated[str, typer.Option(help="Registered policy name or checkpoint dir.")] = "base",
    scenario: Annotated[str | None, typer.Option(
        help="Registered scenario (default: the behavior's).")] = None,
    splice: Annotated[str, typer.Option(
        help="reconstruction (x' = D(l')) or error_preserving (x' = x + D(l') - D(l)).")
    ] = "reconstruction",
    action_repeat: Annotated[int, typer.Option(
        min=1, help="Simulator steps each edit is held for (must divide the episode).")] = 1,
    fade_near: Annotated[float, typer.Option(
        min=0.0, help="Within this distance (m) of a cylinder the edit is off.")] = 0.0,
    fade_far: Annotated[float, typer.Option(
        min=0.0, help="From this distance (m) of a cylinder out the whole edit is flown "
                      "(0: no fade).")] = 0.0,
    steps: Annotated[int, typer.Option(
        min=1, help="Total agent-steps (env steps x envs x drones).")] = 2_000_000,
    envs: Annotated[int, typer.Option(min=1, help="Envs simulated at once.")] = 64,
    drones: Annotated[int, typer.Option(min=1, help="Drones per env.")] = 8,
    seconds: Annotated[float, typer.Option(min=0.01, help="Episode length (s).")] = 15.0,
    noise: Annotated[bool, typer.Option(help="Training noise in the simulator.")] = True,
    head: Annotated[str, typer.Option(help="beta, gaussian or gaussian_tanh.")] = "beta",
    num_steps: Annotated[int, typer.Option(min=1, help="Rollout length per update.")] = 64,
    lr: Annotated[float, typer.Option(min=0.0, help="Adam learning rate.")] = 3e-4,
    ppo: Annotated[list[str] | None, typer.Option(
        help="Other PPOConfig field KEY=VALUE, repeatable.")] = None,
    seed: Annotated[int, typer.Option(help="PPO, world and noise seed.")] = 0,
    resume: Annotated[bool, typer.Option(help="Continue from OUT/checkpoint.pt.")] = False,
    device: Annotated[str, typer.Option(help="cpu, cuda or auto.")] = "cpu",
) -> None:
    """Train a steering policy for BEHAVIOR with EDIT edits of the selected SAE latents."""
    from clae_sdk.cli.options import check_choice, parse_params, selected_latents
    from clae_sdk.device import resolve_device
    from clae_sdk.edits import SPLICES
    from clae_sdk.plugins import get_registry
    from clae_sdk.steering import HEADS, PPOConfig, train_ppo
    from clae_sdk.steering.build import (
        build_steering_env,
        steer_record,
        trainable_edit_forms,
        write_steer_record,
    )
    from clae_sdk.steering.env import SteeringEnvConfig

    registry = get_registry()
    check_choice(behavior, registry.names("behaviors"), "--behavior")
    check_choice(edit, trainable_edit_forms(), "--edit")
    if scenario is not None:
        check_choice(scenario, registry.names("scenarios"), "--scenario")
    check_choice(splice, list(SPLICES), "--splice")
    check_choice(head, sorted(HEADS), "--head")
    extra = parse_params(PPOConfig, ppo or [], "--ppo")
    clash = sorted(set(extra) & set(_OWN_OPTIONS))
    if clash:
        raise typer.BadParameter(f"{clash[0]!r} has its own option {_OWN_OPTIONS[clash[0]]}",
                                 param_hint="--ppo")
    selected, source = selected_latents(latents, probe)
    resolve_device(device)  # a bad or missing device fails before anything is built
    env_cfg = SteeringEnvConfig(num_envs=envs, num_drones=drones, scenario=scenario, noise=noise,
                                episode_seconds=seconds, seed=seed, splice=splice,
                                action_repeat=action_repeat, fade_near=fade_near,
                                fade_far=fade_far, device=device)
    env = build_steering_env(sae, selected, behavior, edit, policy, env_cfg,
                             latents_option=source)
    cfg = PPOConfig(total_steps=steps, num_steps=num_steps, lr=lr, head=head, seed=seed,
                    device=device, **extra)
    out.mkdir(parents=True, exist_ok=True)
    write_steer_record(out, steer_record(env, sae, edit, policy), resume)
    result = train_ppo(env, cfg, run_dir=out, resume=resume)
    last = result.history[-1] if result.history else {}
    typer.echo(f"{out}: {len(result.history)} updates, {last.get('global_step', 0)} agent-steps, "
               f"last episodic return {last.get('episodic_return', float('nan')):.4g}; "
               f"policy in {out / 'actor'}")


@app.command()
def curves(
    runs: Annotated[list[str], typer.Argument(
        help="Steering run directories (with scalars.csv and steer_config.json), each as "
             "DIR or LABEL=DIR (default label: the name of DIR's parent).")],
    out: Annotated[Path, typer.Option(metavar="FILE", help="PNG to write.")],
    title: Annotated[str, typer.Option(help="Figure title.")] = "learning curves",
) -> None:
    """Draw the learning curves of RUNS in one figure: episodic return against simulator
    steps per robot (PPO's agent-steps times each run's action_repeat)."""
    from clae_sdk.runfile.figures import learning_curves
    from clae_sdk.steering.build import STEER_CONFIG

    labelled: dict[str, Path] = {}
    for run in runs:
        label, _, path = run.rpartition("=")
        steer = Path(path)
        label = label or steer.resolve().parent.name
        for name in ("scalars.csv", STEER_CONFIG):
            if not (steer / name).is_file():
                raise typer.BadParameter(f"{steer / name} not found: {run!r} is not a "
                                         f"steering run directory", param_hint="RUNS")
        if label in labelled:
            raise typer.BadParameter(f"label {label!r} given twice (use LABEL=DIR)",
                                     param_hint="RUNS")
        labelled[label] = steer
    typer.echo(learning_curves(labelled, out, title))


@app.command()
def diagnose(
    file: Annotated[Path, typer.Argument(help="Run file (TOML).", metavar="RUN.toml")],
    out: Annotated[Path | None, typer.Option(
        metavar="DIR",
        help="Run directory (overrides \\[run] out): where its SAE and probe are, or go.")
    ] = None,
    rollouts: Annotated[int, typer.Option(
        min=2, help="Rollouts of the run's shape (num_steps x agents); half fit the critic, "
                    "half score it.")] = 4,
    shuffles: Annotated[int, typer.Option(min=2, help="Shuffles of the advantages.")] = 8,
    set_: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a field of the file, SECTION.FIELD=VALUE (e.g. "
                      "steer.num_envs=256 to check a larger batch); repeatable.")] = None,
) -> None:
    """Does RUN.toml's reward give PPO a learnable signal at the run's batch size?

    A fresh steering policy flies a few rollouts; for each weighted reward part (every task
    term, stability, crash) and the total it prints the scale per decision, how much of the
    return a critic predicts, and the policy gradient's norm with the real advantages over
    its norm with them shuffled (about 1: noise). Exit code 1 when the total is noise. The
    run's SAE and probe come from its run directory, made first when missing."""
    from clae_sdk.device import torch_threads
    from clae_sdk.runfile import load_run_config
    from clae_sdk.runfile.checks import trained_methods
    from clae_sdk.runfile.context import RunContext
    from clae_sdk.runfile.pipeline import run_pipeline
    from clae_sdk.runfile.stages import training_setup
    from clae_sdk.steering.diagnose import NOISE, TOTAL
    from clae_sdk.steering.diagnose import diagnose as check_signal
    from clae_sdk.steering.method_specs import TRAINED_POLICIES

    cfg = load_run_config(file, out=out, overrides=set_)
    trained = trained_methods(cfg)
    if not trained or trained[0] in TRAINED_POLICIES:
        raise typer.BadParameter(f"{file}: eval.methods trains no steering policy "
                                 f"({', '.join(cfg.eval.methods)}); the signal check is for "
                                 "runs that steer through an SAE edit", param_hint="RUN.toml")
    ctx = RunContext(cfg, resume=True)
    needs_probe = cfg.steer.latents is None and not ctx.probe_file.exists()
    if not (ctx.sae_dir / "cfg.json").exists() or needs_probe:
        typer.echo(f"{ctx.paths.root}: no SAE and probe yet: running collect, sae, probe")
        run_pipeline(cfg, resume=True, echo=typer.echo, only={"collect", "sae", "probe"})
    with torch_threads(cfg.run.threads):
        env, ppo, _, _ = training_setup(ctx, cfg.run.seed)
        result = check_signal(env, ppo, rollouts, shuffles)
    typer.echo(f"{file}: {cfg.steer.behavior}, {result.batch} decisions per update "
               f"({rollouts} rollouts, {shuffles} shuffles)")
    typer.echo(result.table())
    total = result.part(TOTAL)
    typer.echo(f"verdict: {total.verdict} (gradient ratio {total.ratio:.3f} against "
               f"{1 + 3 * total.spread:.3f} for noise)")
    for line in result.advice():
        typer.echo(f"- {line}")
    if total.verdict == NOISE:
        raise typer.Exit(1)
