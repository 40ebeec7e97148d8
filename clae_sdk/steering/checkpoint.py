"""Steering-policy files: ``actor.safetensors`` + ``config.json`` with a weights hash.

The whole :class:`ActorCritic` is saved (the critic is small and lets training be
warm-started); :func:`load_actor` returns it frozen, for deterministic evaluation with
``model.act(obs)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from clae_sdk.artifact_files import load_checked, read_artifact, require_field, write_model_artifact
from clae_sdk.errors import ClaeError
from clae_sdk.policies.base import freeze
from clae_sdk.steering.actor_critic import ActorCritic
from clae_sdk.steering.heads import HEADS

WEIGHTS_FILE = "actor.safetensors"
CONFIG_FILE = "config.json"
ARCHITECTURE = "steering_actor_critic"


def save_actor(model: ActorCritic, path: str | Path, extra: dict[str, Any] | None = None) -> Path:
    """Write the policy directory atomically (weights first, then the config)."""
    config = {"architecture": ARCHITECTURE, **model.config(), **(extra or {})}
    return write_model_artifact(Path(path), model, CONFIG_FILE, WEIGHTS_FILE, config)


def load_actor(path: str | Path, device: str | torch.device = "cpu") -> ActorCritic:
    """Load a policy directory, checking architecture, head, shapes and the weights hash."""
    path = Path(path)
    config, tensors = read_artifact(path, CONFIG_FILE, WEIGHTS_FILE, "a steering policy")
    cfg_path, weights_path = path / CONFIG_FILE, path / WEIGHTS_FILE
    require_field(config, cfg_path, "architecture", [ARCHITECTURE])
    require_field(config, cfg_path, "head", HEADS)
    try:
        model = ActorCritic(int(config["obs_dim"]), torch.tensor(config["action_low"]),
                            torch.tensor(config["action_high"]), config["head"],
                            int(config["hidden"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise ClaeError(f"{cfg_path}: bad or missing field ({exc!r})") from exc
    note = f"{cfg_path} (obs_dim={model.obs_dim}, hidden={model.hidden}, head={model.head_name})"
    load_checked(model, tensors, config, cfg_path, weights_path, note)
    return freeze(model.to(device))
