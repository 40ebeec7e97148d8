"""The stages of a run, each a thin call of the stage function the SDK already has.

``collect`` (:func:`~clae_sdk.collect.collect_activations`), ``sae``
(:func:`~clae_sdk.sae.fit.fit_sae`), ``probe`` (:func:`~clae_sdk.probe.probe_dataset`),
``steer`` (:func:`~clae_sdk.steering.build.build_steering_env` +
:func:`~clae_sdk.steering.ppo.train_ppo`, only when a closed-loop method is evaluated; for
``fine-tune`` / ``scratch``
:func:`~clae_sdk.steering.policy_training.build_policy_training` instead; with
``steer.candidates`` > 1 once per seed and the best kept,
:mod:`~clae_sdk.steering.candidates`) and
one ``eval:<method>`` per method (:func:`~clae_sdk.steering.method_specs.evaluate_spec`;
on Ray split into blocks of batches, :func:`sharded`).
A stage is done when its ``marker`` exists (written last, atomically); a section with a
``path`` reuses that artifact instead, which must hold the same marker.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from clae_sdk.runfile.checks import trained_methods
from clae_sdk.runfile.config import RunConfig, pick
from clae_sdk.runfile.context import RunContext

if TYPE_CHECKING:
    from clae_sdk.runfile.shard import Mapper
    from clae_sdk.steering.method_specs import MethodSpec


@dataclass(frozen=True)
class Stage:
    """One stage: its name, the section that may reuse an artifact (``""``: none), the
    run's own output and the marker file inside it (``""``: the output itself) that says
    it is done."""

    name: str
    section: str
    output: Callable[[RunContext], Path]
    marker: str
    run: Callable[[RunContext], None]

    def done(self, ctx: RunContext) -> bool:
        return (self.output(ctx) / self.marker).exists()

    def reused(self, ctx: RunContext) -> Path | None:
        return ctx.reused(self.section) if self.section else None


def collect(ctx: RunContext) -> None:
    from clae_sdk.collect import CollectConfig, collect_activations

    cfg = ctx.cfg
    settings = pick(CollectConfig, cfg.collect, policy=cfg.policy.name, seed=cfg.run.seed,
                    device=cfg.run.device, behavior=cfg.steer.behavior)
    collect_activations(settings, progress=ctx.progress).save(ctx.paths.activations)


def train_sae(ctx: RunContext) -> None:
    from clae_sdk.atomic import atomic_dir
    from clae_sdk.dataset import ActivationDataset
    from clae_sdk.sae.fit import fit_sae, new_sae, write_sae_dir
    from clae_sdk.sae.training import SAETrainConfig

    cfg = ctx.cfg
    data = ActivationDataset.load(ctx.activations)
    sae = new_sae(cfg.sae.architecture, data.activations.shape[-1], cfg.sae.d_sae,
                  cfg.sae.basis, cfg.run.seed, ctx.device)
    history, report = fit_sae(sae, data.activations,
                              pick(SAETrainConfig, cfg.sae, seed=cfg.run.seed),
                              str(ctx.activations), progress=ctx.progress,
                              metadata=data.metadata)
    atomic_dir(ctx.paths.sae, lambda tmp: write_sae_dir(sae, tmp, history, report))


def select_latents(ctx: RunContext) -> None:
    from clae_sdk.dataset import ActivationDataset
    from clae_sdk.probe import probe_dataset
    from clae_sdk.sae.io import load_sae

    cfg = ctx.cfg
    result = probe_dataset(ActivationDataset.load(ctx.activations),
                           load_sae(ctx.sae_dir, ctx.device), cfg.probe.metrics, cfg.probe.k,
                           cfg.probe.splits, option=f"{cfg.source}: probe.metrics",
                           combine=cfg.probe.combine)
    result.save(ctx.paths.probe)


def train_steering(ctx: RunContext) -> None:
    """Train the run's steering policy into ``steer/``; with ``steer.candidates`` > 1 one
    per seed into ``steer/candidates/`` (a finished one is not retrained) and keep the best
    (:mod:`clae_sdk.steering.candidates`)."""
    from clae_sdk.steering.candidates import (
        CandidateConfig,
        candidate_dir,
        keep_candidate,
        select_candidate,
    )
    from clae_sdk.steering.method_specs import SweepSettings
    from clae_sdk.steering.sweep import SWEEP_SEED_OFFSET

    cfg, artifact = ctx.cfg, _steer_artifact(ctx.cfg)
    choice = pick(CandidateConfig, cfg.steer)
    if choice.candidates <= 1:
        _train_one(ctx, ctx.paths.steer, cfg.run.seed)
        return
    seeds = list(range(cfg.run.seed, cfg.run.seed + choice.candidates))
    for seed in seeds:
        out = candidate_dir(ctx.paths.steer, seed)
        if not (out / _steer_marker(cfg)).exists():
            _train_one(ctx, out, seed)
    # the sweep worlds of the run's evaluation: its batch, scenario, drones and length
    sweep = pick(SweepSettings, cfg.eval, episodes=choice.select_episodes,
                 seed=cfg.eval.seed + SWEEP_SEED_OFFSET, progress=ctx.progress)
    result = select_candidate(ctx.paths.steer, trained_methods(cfg)[0], seeds, ctx.behavior,
                              cfg.policy.name, sweep, ctx.device)
    keep_candidate(ctx.paths.steer, result, artifact)
    row = next(r for r in result.rows if r["seed"] == result.chosen)
    print(f"steer: kept seed {int(result.chosen)} of {', '.join(map(str, seeds))} "
          f"({result.metric} {row[result.metric]:.4g} on {result.episodes} sweep-world "
          f"episodes; {'within' if result.feasible else 'outside'} the base's CF / SR limits)")


def training_setup(ctx: RunContext, seed: int) -> tuple[Any, Any, Any, dict[str, Any]]:
    """What the steer stage trains with ``seed``: the env, the PPO config, the model (None:
    PPO builds its :class:`~clae_sdk.steering.actor_critic.ActorCritic`; ``fine-tune`` /
    ``scratch``: the navigation policy) and the steer record."""
    from clae_sdk.rewards import RewardWeights
    from clae_sdk.steering.build import build_steering_env, steer_record
    from clae_sdk.steering.env import SteeringEnvConfig
    from clae_sdk.steering.method_specs import TRAINED_POLICIES
    from clae_sdk.steering.policy_training import build_policy_training, training_record
    from clae_sdk.steering.ppo import PPOConfig

    cfg = ctx.cfg
    run_wide = {"seed": seed, "device": cfg.run.device}
    env_cfg = pick(SteeringEnvConfig, cfg.steer, **run_wide)
    weights = pick(RewardWeights, cfg.steer)
    ppo = pick(PPOConfig, cfg.steer, **run_wide)
    method, model = trained_methods(cfg)[0], None
    if method in TRAINED_POLICIES:
        env, model = build_policy_training(method, ctx.behavior, cfg.policy.name, env_cfg,
                                           weights, seed, ppo.hidden, ppo.thrust_std)
        record = training_record(env, method, cfg.policy.name)
    else:
        latents, option = ctx.latents()
        env = build_steering_env(ctx.sae_dir, latents, ctx.behavior, cfg.steer.edit,
                                 cfg.policy.name, env_cfg, weights, latents_option=option)
        record = steer_record(env, ctx.sae_dir, cfg.steer.edit, cfg.policy.name)
    record["task_weights"] = dict(cfg.steer.task_weights)
    return env, ppo, model, record


def _train_one(ctx: RunContext, out: Path, seed: int) -> None:
    """Train one steering policy (or, for ``fine-tune`` / ``scratch``, the navigation
    policy) with ``seed`` into ``out``."""
    from clae_sdk.steering.build import write_steer_record
    from clae_sdk.steering.ppo import train_ppo

    env, ppo, model, record = training_setup(ctx, seed)
    out.mkdir(parents=True, exist_ok=True)
    write_steer_record(out, record, resume=ctx.resume)
    train_ppo(env, ppo, run_dir=out, resume=ctx.resume, progress=ctx.progress, model=model)


def _steer_artifact(cfg: RunConfig) -> str:
    """The directory a finished steering run holds, its ``config.json`` written last:
    ``actor`` (a steering policy) or ``policy`` (``fine-tune`` / ``scratch``)."""
    from clae_sdk.steering.actor_critic import ActorCritic
    from clae_sdk.steering.method_specs import TRAINED_POLICIES
    from clae_sdk.steering.policy_actor_critic import PolicyActorCritic

    trained = trained_methods(cfg)[0]
    return (PolicyActorCritic if trained in TRAINED_POLICIES else ActorCritic).artifact


def _steer_marker(cfg: RunConfig) -> str:
    """The file whose presence says a steering run is done."""
    from clae_sdk.steering.checkpoint import CONFIG_FILE

    return f"{_steer_artifact(cfg)}/{CONFIG_FILE}"


def eval_spec(ctx: RunContext, method: str) -> MethodSpec:
    """The spec of ``method`` as the run's ``eval:<method>`` stage evaluates it."""
    from clae_sdk.linear_probe import ProbeTarget
    from clae_sdk.steering.method_specs import TRAINED_METHODS, MethodSpec, spec_from_run

    cfg, settings = ctx.cfg, ctx.cfg.eval
    spec = MethodSpec(method=method, policy=cfg.policy.name, alpha=settings.alpha,
                      eta=settings.eta, linear_probe=ctx.paths.linear_probe,
                      activations=ctx.activations, ridge=settings.ridge,
                      probe_target=ProbeTarget.parse(settings.probe_target))
    if method in TRAINED_METHODS:
        return spec_from_run(spec, ctx.steer_dir, ctx.behavior.name)
    if method == "sae":
        return replace(spec, sae=ctx.sae_dir)
    if method == "fixed-scalar":
        latents, option = ctx.latents()
        return replace(spec, sae=ctx.sae_dir, latents=latents, latents_option=option)
    return spec


def evaluate(method: str, blocks: int = 1, mapper: Mapper | None = None
             ) -> Callable[[RunContext], None]:
    """The stage evaluating ``method`` into ``eval/<method>.json``; with a ``mapper`` and
    ``blocks`` > 1, an evaluation of more than one simulator batch is split into at most
    ``blocks`` blocks run through ``mapper`` (:mod:`clae_sdk.runfile.shard`: the same
    JSON)."""

    def run(ctx: RunContext) -> None:
        from clae_sdk.atomic import atomic_write_text
        from clae_sdk.steering.method_specs import evaluate_spec

        settings = ctx.cfg.eval
        spec = eval_spec(ctx, method)
        if mapper is not None and blocks > 1 and settings.episodes > settings.batch:
            from clae_sdk.runfile.shard import EvalSettings, evaluate_spec_sharded

            shard = pick(EvalSettings, settings, device=ctx.device, threads=ctx.cfg.run.threads)
            result = evaluate_spec_sharded(spec, ctx.behavior, shard, settings.sweep_episodes,
                                           blocks, mapper, dict(ctx.cfg.steer.task_weights))
        else:
            result = evaluate_spec(spec, ctx.behavior, settings.episodes, settings.seed,
                                   settings.batch, settings.scenario, ctx.device,
                                   settings.episode_seconds, settings.num_drones,
                                   settings.sweep_episodes, progress=ctx.progress)
        if settings.label:
            result["label"] = settings.label
        atomic_write_text(ctx.paths.eval(method), json.dumps(result, indent=2) + "\n")

    return run


def sharded(stage: Stage, blocks: int, mapper: Mapper) -> Stage:
    """``stage`` with its evaluation split into at most ``blocks`` blocks run through
    ``mapper`` (:func:`evaluate`); a stage that is not an evaluation as it is."""
    if not stage.name.startswith("eval:"):
        return stage
    return replace(stage, run=evaluate(stage.name.removeprefix("eval:"), blocks, mapper))


def stage_plan(cfg: RunConfig) -> list[Stage]:
    """The stages of ``cfg`` in order: ``collect``, ``sae`` and ``probe`` unless every method
    does without an SAE (``base``, ``fine-tune``, ``scratch``), ``steer`` when a trained
    method is evaluated, then the evaluations."""
    from clae_sdk.steering.method_specs import TRAINED_POLICIES

    stages = []
    if any(m not in ("base", *TRAINED_POLICIES) for m in cfg.eval.methods):
        stages += [
            Stage("collect", "collect", lambda c: c.paths.activations, "", collect),
            Stage("sae", "sae", lambda c: c.paths.sae, "cfg.json", train_sae),
            Stage("probe", "probe", lambda c: c.paths.probe, "", select_latents),
        ]
    if trained_methods(cfg):
        stages.append(Stage("steer", "steer", lambda c: c.paths.steer, _steer_marker(cfg),
                            train_steering))
    for method in cfg.eval.methods:
        stages.append(Stage(f"eval:{method}", "", lambda c, m=method: c.paths.eval(m), "",
                            evaluate(method)))
    return stages
