"""Building a :class:`SteeringEnv` from names: registered behavior, edit form and policy,
an SAE directory, and the selected latents (a list or a probe result)."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from clae_sdk.behavior import Behavior
from clae_sdk.errors import ClaeError
from clae_sdk.rewards import RewardWeights
from clae_sdk.steering.env import BehaviorEnv, SteeringEnv, SteeringEnvConfig
from clae_sdk.steering.fade import fade_record

STEER_CONFIG = "steer_config.json"  # what ``clae steer train`` records in its run directory


def parse_latents(text: str, option: str = "--latents") -> list[int]:
    """``"1,2,3"`` as ``[1, 2, 3]`` (no duplicates)."""
    try:
        latents = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise ClaeError(f"{option} {text!r}: expected comma-separated latent indices, "
                        "e.g. 3,17,42") from None
    if not latents:
        raise ClaeError(f"{option}: no latent indices given")
    if len(set(latents)) != len(latents):
        raise ClaeError(f"{option} {text!r}: a latent index is repeated")
    return latents


def probe_latents(path: str | Path) -> list[int]:
    """The latents a probe result file (``clae probe --out``) selected."""
    from clae_sdk.probe import ProbeResult

    return [int(j) for j in ProbeResult.load(path).selected]


def check_latents(latents: Sequence[int], d_sae: int, option: str = "--latents") -> None:
    """Every index must name one of the SAE's ``d_sae`` latents."""
    bad = [j for j in latents if not 0 <= j < d_sae]
    if bad:
        raise ClaeError(f"{option}: latent index {bad[0]} out of range; the SAE has "
                        f"d_sae={d_sae} latents (0..{d_sae - 1})")


def trainable_edit_forms() -> list[str]:
    """The registered edit forms with parameters for a steering policy to learn."""
    from clae_sdk.plugins import get_registry

    registry = get_registry()
    return [name for name in registry.names("edit_forms")
            if registry.get("edit_forms", name).num_params(1) > 0]


def build_steering_env(sae: str | Path, latents: Sequence[int],
                       behavior: str | Behavior = "velocity",
                       edit: str = "affine", policy: str = "base",
                       config: SteeringEnvConfig | None = None,
                       weights: RewardWeights | None = None,
                       latents_option: str = "--latents") -> SteeringEnv:
    """The steering env of ``behavior`` (a registered name or an instance) and registered
    ``edit`` form on ``policy`` (registered name or checkpoint dir) with the SAE saved in
    directory ``sae``."""
    from clae_sdk.device import resolve_device
    from clae_sdk.intervention import policy_intervention_point
    from clae_sdk.plugins import get_registry
    from clae_sdk.policies.loading import load_policy_spec
    from clae_sdk.sae.io import load_sae
    from clae_sdk.steering.evaluate import resolve_behavior

    config = config or SteeringEnvConfig()
    registry = get_registry()
    behavior_item = resolve_behavior(behavior)
    form = registry.get("edit_forms", edit)
    if config.scenario is not None:
        registry.get("scenarios", config.scenario)
    device = resolve_device(config.device)
    basis = load_sae(sae, device)
    check_latents(latents, basis.d_sae, latents_option)
    module = load_policy_spec(policy, device)
    _, point = policy_intervention_point(policy)
    return SteeringEnv(module, point, basis, form, list(latents), behavior_item, config, weights)


def env_record(env: BehaviorEnv) -> dict[str, Any]:
    """The env and reward settings every training run records in ``steer_config.json``."""
    cfg = env.config
    return {"behavior": env.behavior.name, "scenario": env.scenario,
            "action_repeat": cfg.action_repeat,
            "num_envs": cfg.num_envs, "num_drones": cfg.num_drones,
            "episode_seconds": cfg.episode_seconds, "noise": cfg.noise,
            "weights": dataclasses.asdict(env.weights), "obs_dim": env.obs_dim,
            "head_dim": env.behavior.head_dim, "device": cfg.device}


def steer_record(env: SteeringEnv, sae: str | Path, edit: str, policy: str) -> dict[str, Any]:
    """What a steering run records in ``steer_config.json`` (read back by ``clae eval
    --steer-run``): behavior, edit (registered name), SAE, latents, policy, point, env and
    reward settings."""
    return {**env_record(env), "edit": edit, "sae": str(Path(sae).resolve()),
            "latents": [int(j) for j in env.latents.tolist()], "policy": policy,
            "point": env.point.path, "splice": env.config.splice,
            "num_params": env.num_params, **fade_record(env.observation.fade)}


def record_sae(steer_dir: str | Path, record: dict[str, Any]) -> Path:
    """The SAE directory a ``steer_config.json`` names (a relative path, as in shipped runs,
    starts from the steer dir)."""
    sae = Path(record["sae"])
    return sae if sae.is_absolute() else Path(steer_dir) / sae


def write_steer_record(out: str | Path, record: dict[str, Any], resume: bool) -> Path:
    """Write ``out/steer_config.json``; on resume it must match the one written before
    (except the device)."""
    from clae_sdk.atomic import atomic_write_text

    path = Path(out) / STEER_CONFIG
    if resume and path.is_file():
        saved = json.loads(path.read_text())
        keys = sorted(set(saved) | set(record))
        changed = [k for k in keys if k != "device" and saved.get(k) != record.get(k)]
        if changed:
            diffs = ", ".join(f"{k}: {saved.get(k)!r} -> {record.get(k)!r}" for k in changed)
            raise ClaeError(f"{path}: cannot resume with different steering settings ({diffs})")
    return atomic_write_text(path, json.dumps(record, indent=2) + "\n")
