"""The sections of a run file and their fields, built from the stage configs' field lists.

``[collect]`` is :class:`~clae_sdk.collect.CollectConfig`, ``[sae]`` is
:class:`~clae_sdk.sae.training.SAETrainConfig` plus the basis config of the chosen
``architecture``, ``[steer]`` is :class:`~clae_sdk.steering.env.SteeringEnvConfig` +
:class:`~clae_sdk.steering.ppo.PPOConfig` + :class:`~clae_sdk.rewards.RewardWeights` +
:class:`~clae_sdk.steering.candidates.CandidateConfig` plus the behavior's task weights,
``[eval]`` the arguments of :func:`~clae_sdk.steering.evaluate.evaluate_method` and the
baseline constants of :class:`~clae_sdk.steering.method_specs.MethodSpec`. The seed and
device of every stage come from ``[run]``, the policy from ``[policy]``; a new field of a
stage config becomes a run-file field by itself.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from clae_sdk.collect import CollectConfig
from clae_sdk.linear_probe import ProbeTarget
from clae_sdk.probe import DEFAULT_K, DEFAULT_SPLITS
from clae_sdk.rewards import RewardWeights
from clae_sdk.runfile.fields import FieldSpec, dataclass_fields, signature_fields, with_help
from clae_sdk.sae.fit import DEFAULT_ARCHITECTURE, DEFAULT_D_SAE
from clae_sdk.sae.training import SAETrainConfig
from clae_sdk.steering.build import build_steering_env
from clae_sdk.steering.candidates import CandidateConfig
from clae_sdk.steering.env import SteeringEnvConfig
from clae_sdk.steering.evaluate import evaluate_method
from clae_sdk.steering.method_specs import MethodSpec, SweepSettings
from clae_sdk.steering.ppo import PPOConfig

RUN_WIDE = ("seed", "device")  # set once in [run] for every stage
BASIS_COMMON = ("d_in", "d_sae", "metadata")  # SAEConfig fields a run file does not set


@dataclass(frozen=True)
class SectionSpec:
    """A section: its static fields and, for ``[sae]`` / ``[steer]``, the name of the
    dict holding the fields that depend on the chosen basis / behavior (printed after
    ``dynamic_after``)."""

    name: str
    help: str
    fields: tuple[FieldSpec, ...]
    dynamic: str = ""
    dynamic_after: str = ""

    def field(self, name: str) -> FieldSpec | None:
        return next((f for f in self.fields if f.name == name), None)


def _path(what: str) -> FieldSpec:
    return FieldSpec("path", str | None, None, f"use this existing {what} instead "
                     "(relative: from the run directory)")


def _renamed(spec: FieldSpec, name: str, kind: Any = None) -> FieldSpec:
    return dataclasses.replace(spec, name=name, kind=kind or spec.kind)


HELP = {
    "run": {"name": "run name (default: the file's stem)",
            "seed": "seed of collection, SAE training, the steering env and PPO",
            "device": "cpu, cuda or auto, for every stage",
            "threads": "torch CPU threads for every stage (0: torch's default, one per "
                       "core); the shipped artifacts were made with their run files' "
                       "count (velocity's 1, the others' 2), and another count sums "
                       "floats in another order and trains other weights",
            "out": "run directory (default: runs/NAME; clae run --out overrides it)"},
    "policy": {"name": "registered policy with an intervention point, or a checkpoint dir"},
    "collect": {"scenario": "registered scenario of the rollouts",
                "steps": "control steps per env (episodes restart together)",
                "envs": "envs simulated at once", "drones": "drones per env",
                "every": "keep every K-th step", "noise": "training noise in the simulator",
                "episode_seconds": "episode length (s)"},
    "sae": {"architecture": "registered SAE basis", "d_sae": "number of latents",
            "steps": "Adam steps", "batch_size": "activations per step",
            "lr": "Adam learning rate",
            "l1_warm_up_steps": "steps over which the sparsity penalty ramps up from 0",
            "dead_feature_window": "steps without firing after which a latent counts as dead",
            "init_b_dec_to_mean": "start b_dec at the activations' mean",
            "fold_decoder_norm": "make decoder rows unit-norm after training",
            "downstream_weight": "weight of the action-matching term ||G(x_hat) - G(x)||^2 "
                                 "(0: reconstruction only)"},
    "probe": {"metrics": "registered probe metrics (empty: the behavior's probe_metrics)",
              "k": "latents kept (TopK of the split-stable score)",
              "splits": "trajectory splits of the split-stable score",
              "combine": "how several metrics choose the k latents: mean (top k of the "
                         "averaged score) or per_metric (each metric's best in turn)"},
    "steer": {"behavior": "registered behavior", "edit": "registered edit form to train",
              "latents": "latent indices to edit (default: the probe's selection)",
              "num_envs": "envs simulated at once", "num_drones": "drones per env",
              "scenario": "registered scenario (default: the behavior's)",
              "noise": "training noise in the simulator", "episode_seconds": "episode length (s)",
              "splice": "reconstruction: x' = D(l'); error_preserving: x' = x + D(l') - D(l)",
              "action_repeat": "simulator steps each edit is held for (the steering policy "
                               "acts at 100 / K Hz)",
              "fade_near": "within this distance (m) of a cylinder's surface the edit is "
                           "off (see fade_far)",
              "fade_far": "from this distance (m) out the whole edit is flown; in between "
                          "it fades linearly (0 and 0: no fade)",
              "w_stab": "weight of r_stab = -1[C > 0]",
              "lambda_crash": "penalty per new collision"},
    "eval": {"methods": "methods to evaluate: base, sae (the SAE spliced in, no edit), "
                        "fixed-scalar, linear-probe, multiplicative, clae, fine-tune and "
                        "scratch (the base policy trained on the reward, from its weights "
                        "or from a fresh start)",
             "episodes": "deterministic evaluation episodes",
             "seed": "evaluation seed (sweeps use seed + 1)",
             "batch": "episodes simulated at once",
             "scenario": "registered scenario (default: the behavior's)",
             "num_drones": "drones per env", "episode_seconds": "episode length (s)",
             "alpha": "fixed-scalar step along the unit decoder direction (unset: swept)",
             "eta": "linear-probe perturbation norm limit (unset: swept)",
             "ridge": "ridge lambda of the linear-probe fit",
             "probe_target": "what the linear probe reads and its target column, COLUMN:TARGET",
             "sweep_episodes": "episodes per value when sweeping alpha or eta",
             "label": "row name of the results in a results table (unset: the method)"},
}
BASIS_HELP = {"apply_b_dec_to_input": "subtract b_dec from the input before encoding",
              "l1_coefficient": "weight of the decoder-norm-weighted L1 penalty",
              "k": "latents kept active per input"}
MINIMUM = {
    "run": {"threads": 0},
    "collect": {"steps": 1, "envs": 1, "drones": 1, "every": 1, "episode_seconds": 0.01},
    "sae": {"d_sae": 1, "steps": 1, "batch_size": 1, "lr": 0.0, "l1_warm_up_steps": 0,
            "dead_feature_window": 0, "downstream_weight": 0.0},
    "probe": {"k": 1, "splits": 2},
    "steer": {"num_envs": 1, "num_drones": 1, "episode_seconds": 0.01, "total_steps": 1,
              "num_steps": 1, "lr": 0.0, "num_minibatches": 1, "update_epochs": 1,
              "hidden": 1, "checkpoint_every": 1, "reward_scale": 0.0, "action_repeat": 1,
              "fade_near": 0.0, "fade_far": 0.0,
              "distill_episodes": 0, "distill_iters": 1, "distill_lr": 0.0,
              "distill_epochs": 1, "warm_start_episodes": 0, "warm_start_window": 1,
              "warm_start_lr": 0.0,
              "warm_start_clearance": 0.0, "warm_start_margin": 0.001,
              "warm_start_lookahead": 0.0, "candidates": 1, "select_episodes": 1},
    "eval": {"episodes": 1, "batch": 1, "num_drones": 1, "episode_seconds": 0.01,
             "ridge": 0.0, "sweep_episodes": 1},
}


def _section(name: str, specs: list[FieldSpec], help: str, dynamic: str = "",
             dynamic_after: str = "") -> SectionSpec:
    fields = tuple(with_help(specs, HELP[name], MINIMUM.get(name)))
    return SectionSpec(name, help, fields, dynamic, dynamic_after)


def _sections() -> dict[str, SectionSpec]:
    collect = dataclass_fields(CollectConfig)
    by_name = {s.name: s for s in collect}
    steer_names = signature_fields(build_steering_env, ["behavior", "edit"])
    target = ProbeTarget()
    sweep_episodes = _renamed(dataclass_fields(SweepSettings, only=["episodes"])[0],
                              "sweep_episodes")
    sections = [
        _section("run", [FieldSpec("name", str, ""), by_name["seed"], by_name["device"],
                         FieldSpec("threads", int, 2), FieldSpec("out", str, "")],
                 help="the run: name, seed, device, torch threads, output directory"),
        _section("policy", [_renamed(by_name["policy"], "name")],
                 help="the frozen base policy"),
        _section("collect", [s for s in collect if s.name in (
            "scenario", "steps", "envs", "drones", "every", "noise", "episode_seconds")]
            + [_path("activation dataset")],
            help="base-policy rollouts recorded at the intervention point"),
        _section("sae", [FieldSpec("architecture", str, DEFAULT_ARCHITECTURE, "",
                                   "clae_sdk.sae.fit.DEFAULT_ARCHITECTURE"),
                         FieldSpec("d_sae", int, DEFAULT_D_SAE, "",
                                   "clae_sdk.sae.fit.DEFAULT_D_SAE"),
                         *dataclass_fields(SAETrainConfig, exclude=RUN_WIDE),
                         _path("SAE directory")],
                 help="the SAE basis and its training", dynamic="basis",
                 dynamic_after="d_sae"),
        _section("probe", [FieldSpec("metrics", list[str], []),
                           FieldSpec("k", int, DEFAULT_K, "", "clae_sdk.probe.DEFAULT_K"),
                           FieldSpec("splits", int, DEFAULT_SPLITS, "",
                                     "clae_sdk.probe.DEFAULT_SPLITS"),
                           FieldSpec("combine", str, "mean"),
                           _path("probe result file")],
                 help="latent selection by the split-stable Pearson score"),
        _section("steer", [*(_renamed(s, s.name, str) for s in steer_names),
                           FieldSpec("latents", list[int] | None, None),
                           *dataclass_fields(SteeringEnvConfig, exclude=RUN_WIDE),
                           *dataclass_fields(PPOConfig, exclude=RUN_WIDE),
                           *dataclass_fields(RewardWeights),
                           *dataclass_fields(CandidateConfig),
                           _path("steering run directory (a 'clae steer train' output)")],
                 help="the steering policy (PPO in the steering env)",
                 dynamic="task_weights", dynamic_after="lambda_crash"),
        _section("eval", [FieldSpec("methods", list[str], ["clae"]),
                          *signature_fields(evaluate_method, [
                              "episodes", "seed", "batch", "scenario", "num_drones",
                              "episode_seconds"]),
                          *dataclass_fields(MethodSpec, only=["alpha", "eta", "ridge"]),
                          FieldSpec("probe_target", str, f"{target.column}:{target.target}",
                                    "", "ProbeTarget()"),
                          sweep_episodes, FieldSpec("label", str | None, None)],
                 help="deterministic evaluation of the methods (the results tables)"),
    ]
    return {s.name: s for s in sections}


SECTIONS: dict[str, SectionSpec] = _sections()


def _check_unique() -> None:
    for section in SECTIONS.values():
        names = [f.name for f in section.fields]
        if len(names) != len(set(names)):
            raise RuntimeError(f"[{section.name}] has a field twice: {names}")


_check_unique()


def basis_fields(architecture: str) -> list[FieldSpec]:
    """The config fields of registered SAE basis ``architecture`` a run file may set."""
    from clae_sdk.plugins import get_registry

    cls = get_registry().get("sae_bases", architecture)
    specs = dataclass_fields(cls.config_class, exclude=BASIS_COMMON)
    return [dataclasses.replace(s, help=s.help or BASIS_HELP.get(
        s.name, f"config field of the {architecture} basis")) for s in specs]
